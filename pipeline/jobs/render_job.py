"""The main job: a config in, ``outputs/<name>/`` out, in three phases.

1. :mod:`~pipeline.jobs.prepare`: plan (validates everything, writes nothing), choose the
   Mitsuba variant, clear unfinished files, find the frames already rendered with the same key.
2. :mod:`~pipeline.jobs.frame_loop`: start the workers and, while they set up, draw the plots;
   render the rest, while a writer thread writes each frame the moment it is rendered and feeds
   the frames in order to the MP4 encoder, the GIF and the contact sheet (:mod:`~pipeline.jobs.sink`).
3. :mod:`~pipeline.jobs.finish`: close the encoders, write the warp's files and the manifest.

Every file is written atomically, so an interrupted run (Ctrl-C, SIGTERM, a crash, a killed
machine) leaves only complete files, every frame that finished rendering among them, and the
same command resumes it.
"""

from __future__ import annotations

import logging
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

from pipeline import atomic
from pipeline.clock import cpu_seconds
from pipeline.config.load import LoadedConfig
from pipeline.errors import os_error_line, stop_signal
from pipeline.jobs import finish
from pipeline.jobs.frame_loop import WorkerTime, render_frames
from pipeline.jobs.lock import run_lock
from pipeline.jobs.plan import choose_variant_of, make_plan
from pipeline.jobs.prepare import Prepared, prepare, run_folders
from pipeline.jobs.progress import Progress
from pipeline.jobs.sink import FrameSink
from pipeline.jobs.workers import RenderPool, WorkerDied
from pipeline.jobs.writer import FrameWriter
from pipeline.outputs import pages
from pipeline.outputs.manifest import MANIFEST

log = logging.getLogger(__name__)


@dataclass
class RunResult:
    out_dir: Path
    frames_total: int
    frames_rendered: int
    frames_skipped: int
    workers: int = 1
    outputs: list[Path] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    variant: str = ""
    worker_start: str = "none"  # how worker processes started: fork, spawn, or none (this process rendered)
    strips_rendered: int | None = (
        None  # plate strips this run rendered (others: read from the store); None: not counted (Ray)
    )

    @property
    def manifest(self) -> Path:
        """The run's ``manifest.json`` (written last: a run with one is finished)."""
        return self.out_dir / MANIFEST


class Interrupted(Exception):
    """Ctrl-C (or SIGTERM, ``signum``) during a run: how far it got (frames complete on disk)."""

    def __init__(self, done: int, total: int, out_dir: Path, signum: int = signal.SIGINT) -> None:
        self.done, self.total, self.out_dir, self.signum = done, total, out_dir, signum
        super().__init__(f"interrupted after {done} of {total} frames")


class RunFailed(Exception):
    """A run that could not go on (a render worker died, a file could not be written): why, and
    how far it got."""

    def __init__(self, why: str, done: int, total: int, out_dir: Path) -> None:
        self.why, self.done, self.total, self.out_dir = why, done, total, out_dir
        super().__init__(f"{why}; {done} of {total} frames are done")


def default_workers() -> int:
    """One worker per CPU core, each with one render thread (docs/performance.md has the measurements)."""
    return max(1, os.cpu_count() or 1)


@dataclass
class _Run:
    """A run in progress: what it started, so that a stop can end all of it."""

    prep: Prepared
    t_start: float
    cpu_start: tuple[float, float]
    result: RunResult
    timings: dict[str, float] = field(default_factory=dict)
    made: list[Path] = field(default_factory=list)
    spent: WorkerTime = field(default_factory=WorkerTime)
    pool: RenderPool | None = None
    writer: FrameWriter | None = None
    sink: FrameSink | None = None

    def stop(self) -> None:
        """Stop the workers, the writer thread and the MP4, dropping what is not written, and
        remove the run's unfinished files."""
        if self.pool is not None:
            self.pool.close()
        if self.writer is not None:
            self.writer.abort()
        if self.sink is not None:
            self.sink.abort()
        atomic.remove_partials(*run_folders(self.prep.out_dir))


def run(
    loaded: LoadedConfig,
    out_root: Path,
    n_workers: int | None = None,
    force: bool = False,
    show_progress: bool = True,
    threads: int | None = None,
) -> RunResult:
    """Render ``loaded`` into ``out_root/<name>/``; see the module docstring."""
    t_start, cpu_start = time.perf_counter(), cpu_seconds()
    plan = make_plan(loaded)
    choice = choose_variant_of(loaded)
    out_dir = Path(out_root) / plan.name
    atomic.inside(out_root, out_dir)
    with run_lock(out_dir) as fence:
        for note in plan.motion_notes:  # a guess is worth a line the user sees
            (log.warning if " guessed: " in note else log.info)("%s: %s", plan.name, note)
        prep = prepare(plan, choice, out_dir, force, fence)
        n_workers = default_workers() if n_workers is None else n_workers
        log.info("%s: %d frames, %d already rendered, %d to render with %d worker(s), %s", plan.name,
                 len(prep.order), len(prep.done), len(prep.todo), n_workers, choice.variant)  # fmt: skip
        result = RunResult(out_dir, len(prep.order), len(prep.todo), len(prep.done), workers=0, variant=choice.variant)
        state = _Run(prep, t_start, cpu_start, result)
        state.timings["startup_s"] = time.perf_counter() - t_start
        if not prep.render_onion and plan.config.outputs.onion_skin.enabled:
            state.made.append(prep.onion_path)  # the same still as last time
        _stopping_on_error(state, _render, state, n_workers, threads, show_progress)
        _stopping_on_error(state, _finish, state, done=len(prep.order))
    pages.write_index(Path(out_root))
    return state.result


def _render(state: _Run, n_workers: int, threads: int | None, show_progress: bool) -> None:
    """Phase 2: the frames, and the plots while the workers start up (or after the last frame,
    when this process renders them)."""
    prep, t0 = state.prep, time.perf_counter()
    figures = prep.out_dir / "figures"
    tasks = prep.tasks
    # the workers first: forked, they must not inherit the threads the writer and sink start
    state.pool = pool = RenderPool(prep.plan, prep.choice, n_workers, prep.files.exr, tasks, threads) if tasks else None
    state.result.workers = pool.size if pool else 0  # processes that rendered (fewer than asked for a few frames)
    state.result.worker_start = pool.start_method if pool else "none"
    state.sink = FrameSink(prep.plan, prep.out_dir)
    state.writer = FrameWriter(prep.files, prep.key, state.sink)
    plots_first = pool is None or not pool.in_process
    progress = Progress(len(prep.todo), f"rendering {prep.plan.name}", enabled=show_progress and bool(prep.todo))
    with progress:
        if plots_first:
            state.made += finish.plots(prep.plan, figures)
        render_frames(prep, pool.results() if pool else (), state.writer, state.sink, progress, state.spent)
        if not plots_first:
            state.made += finish.plots(prep.plan, figures)
    state.timings["frames_s"] = time.perf_counter() - t0


def _finish(state: _Run) -> None:
    """Phase 3: let the workers exit while the encoders finish, then the warp files and the manifest."""
    prep, pool, t1 = state.prep, state.pool, time.perf_counter()
    state.writer = None  # closed: every frame is on disk
    if pool is not None:
        pool.close(now=False, wait=False)
    made = finish.after_frames(prep.plan, prep.out_dir, state.sink, state.made)
    if pool is not None:
        pool.join()
    t = state.timings
    t["finish_s"] = time.perf_counter() - t1
    t.update(state.spent.seconds)
    own, kids = (b - a for a, b in zip(state.cpu_start, cpu_seconds()))
    t.update(cpu_this_process_s=own, cpu_workers_s=kids, total_s=time.perf_counter() - state.t_start)
    state.result.outputs, state.result.timings = made, t
    state.result.strips_rendered = state.spent.strips_rendered
    finish.write_run_manifest(prep.plan, prep.out_dir, prep.choice, prep.key, state.result)


def _stopping_on_error(state: _Run, phase, *args, done: int | None = None) -> None:
    """Run ``phase(*args)``; on a stop or a failure, end every part of the run first and say how
    far it got (``done`` frames, or those on disk now)."""
    try:
        phase(*args)
    except KeyboardInterrupt as exc:
        state.stop()
        raise Interrupted(_done(state, done), len(state.prep.order), state.prep.out_dir, stop_signal(exc)) from None
    except (WorkerDied, OSError) as exc:  # a dead worker; a full disk, a path that cannot be written
        state.stop()
        raise RunFailed(_why(exc), _done(state, done), len(state.prep.order), state.prep.out_dir) from None
    except BaseException:
        state.stop()
        raise


def _done(state: _Run, done: int | None) -> int:
    return state.prep.frames_on_disk() if done is None else done


def _why(exc: BaseException) -> str:
    """One line for the user: ``file: what went wrong`` for a file, the message otherwise."""
    return os_error_line(exc) if isinstance(exc, OSError) and exc.strerror else str(exc)
