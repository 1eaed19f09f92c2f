"""Many clips in one run: a batch of configs and sweep points rendered by one pool of workers.

Every clip is planned (and so validated) before anything renders; a clip whose config is bad
fails alone and the others go on (``fail_fast`` stops before rendering instead). The frames of
all clips are handed to the workers clip after clip, so no core waits while one clip finishes;
each worker keeps the scenes of the clips it rendered last. A clip's encoders start with its
first frame, and its figures, warp files and manifest are written as soon as its last frame is
in, while the workers render the next clips. At the end ``index.json`` in the output root lists
every clip: its status (done, reused, failed and why), its outputs with their sizes, timings;
``index.html`` every run under the root, for a browser.

Resuming works per clip as for one config: frames already rendered with the same key are kept.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from pipeline import atomic
from pipeline.config.sweep import Clip, ClipError
from pipeline.errors import InputError, os_error_line, stop_signal
from pipeline.jobs import finish
from pipeline.jobs.frame_loop import ClipFeed, WorkerTime
from pipeline.jobs.lock import run_lock
from pipeline.jobs.plan import choose_variant_of, make_plan
from pipeline.jobs.prepare import Prepared, prepare, run_folders
from pipeline.jobs.progress import Progress
from pipeline.jobs.render_job import Interrupted, RunFailed, RunResult, default_workers
from pipeline.jobs.sink import FrameSink
from pipeline.jobs.workers import RenderPool, WorkerDied
from pipeline.jobs.writer import FrameWriter
from pipeline.outputs import pages
from pipeline.outputs.manifest import BATCH_INDEX, MANIFEST
from pipeline.rendering.variant import VariantChoice

log = logging.getLogger(__name__)
INDEX = BATCH_INDEX


@dataclass
class ClipOutcome:
    name: str  # as listed: "<folder>/<name>" for a sweep point
    status: str  # "done", "reused" (nothing to render) or "failed"
    error: str | None = None
    out_dir: Path | None = None
    config_hash: str | None = None
    source: str = ""  # the config it comes from, in words
    frames: dict[str, int] = field(default_factory=dict)  # total, rendered, reused
    outputs: list[Path] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)


@dataclass
class BatchResult:
    clips: list[ClipOutcome]
    index: Path
    variant: str
    workers: int
    seconds: float

    @property
    def failed(self) -> list[ClipOutcome]:
        return [c for c in self.clips if c.status == "failed"]


@dataclass
class _Active:
    """A clip of the batch that renders: its run state in its output folder."""

    outcome: ClipOutcome
    prep: Prepared
    left: int  # tasks whose results are not in yet
    spent: WorkerTime = field(default_factory=WorkerTime)
    feed: ClipFeed | None = None
    started: float = 0.0

    def start(self, progress: Progress) -> ClipFeed:
        sink = FrameSink(self.prep.plan, self.prep.out_dir)
        self.feed = ClipFeed(self.prep, FrameWriter(self.prep.files, self.prep.key, sink), sink, progress, self.spent)
        self.started = time.perf_counter()
        return self.feed

    def abort(self) -> None:
        if self.feed is not None:
            self.feed.writer.abort()
            self.feed.sink.abort()
        atomic.remove_partials(*run_folders(self.prep.out_dir))


def run_batch(
    items: list[Clip | ClipError],
    out_root: Path,
    n_workers: int | None = None,
    force: bool = False,
    show_progress: bool = True,
    threads: int | None = None,
    fail_fast: bool = False,
    backend: str = "local",
    ray_address: str | None = None,
    segment_frames: int | None = None,
) -> BatchResult:
    """Render every clip of ``items`` into ``out_root`` (see the module docstring), with this
    machine's worker processes or, with ``backend="ray"``, as Ray tasks (:mod:`pipeline.jobs.ray_backend`)."""
    t0, out_root = time.perf_counter(), Path(out_root)
    outcomes, planned = _plan_all(items, out_root, fail_fast)
    choice = planned[0][1][1] if planned else None
    if fail_fast and any(o.status == "failed" for o in outcomes):
        planned = []
    n_workers = default_workers() if n_workers is None else n_workers
    with contextlib.ExitStack() as locks:
        active = _prepare_all(planned, choice, force, locks)
        if active and backend == "ray":
            _render_on_ray(active, ray_address, segment_frames, show_progress, force)
        elif active:
            _render_all(active, choice, n_workers, threads, show_progress)
    result = BatchResult(
        outcomes, out_root / INDEX, choice.variant if choice else "", n_workers, time.perf_counter() - t0
    )
    write_index(result, out_root)
    pages.write_index(out_root)
    return result


def _plan_all(items, out_root: Path, fail_fast: bool) -> tuple[list[ClipOutcome], list]:
    """An outcome per item (failed where its config is), and the clips to render with their plan
    and variant, all on the first one's variant (the workers set one for all)."""
    outcomes, planned, first = [], [], None
    for item in items:
        if isinstance(item, ClipError):
            outcomes.append(ClipOutcome(item.name, "failed", item.message))
        else:
            outcome = ClipOutcome(f"{item.folder}/{item.loaded.name}" if item.folder else item.loaded.name, "failed")
            outcomes.append(outcome)
            try:
                plan, choice = make_plan(item.loaded), choose_variant_of(item.loaded)
            except InputError as exc:
                outcome.error = str(exc)
            else:
                first = first or choice
                if choice.variant != first.variant:
                    outcome.error = (
                        f"it renders with {choice.variant}, the batch with {first.variant}: render it on its own"
                    )
                else:
                    out_dir = out_root / item.folder / plan.name
                    clash = next((o for o, _ in planned if o.out_dir == out_dir), None)
                    if clash is not None:
                        outcome.error = (
                            f"{_source(item)} renders into {out_dir} as {clash.name} does "
                            f"({clash.source}): give one of them another name"
                        )
                    else:
                        outcome.out_dir, outcome.source = out_dir, _source(item)
                        outcome.config_hash = item.loaded.hash()
                        planned.append((outcome, (plan, choice)))
        if fail_fast and outcomes[-1].error:
            break
    for o in outcomes:
        if o.error:
            log.error("%s: %s", o.name, o.error)
    return outcomes, planned


def _source(item: Clip) -> str:
    """Which config a clip comes from, in words."""
    path = item.loaded.path
    return f"the config {path}" if path is not None else "the built-in demo config"


def _prepare_all(planned, choice: VariantChoice | None, force: bool, locks: contextlib.ExitStack) -> list[_Active]:
    """Lock and prepare each clip's folder; a folder another run holds fails that clip."""
    active = []
    for outcome, (plan, _) in planned:
        atomic.inside(outcome.out_dir.parent, outcome.out_dir)
        try:
            fence = locks.enter_context(run_lock(outcome.out_dir))
        except OSError as exc:  # another run has it (FolderInUse), or the lock is a link or no file
            outcome.error = os_error_line(exc)
            log.error("%s: %s", outcome.name, exc)
            continue
        for note in plan.motion_notes:
            (log.warning if " guessed: " in note else log.info)("%s: %s", outcome.name, note)
        prep = prepare(plan, choice, outcome.out_dir, force, fence)
        outcome.frames = {"total": len(prep.order), "rendered": len(prep.todo), "reused": len(prep.done)}
        active.append(_Active(outcome, prep, len(prep.tasks)))
    return active


def _render_all(
    active: list[_Active], choice: VariantChoice, n_workers: int, threads: int | None, show_progress: bool
) -> None:
    """One pool for every clip's tasks; each clip finishes in a thread as its last result is in."""
    tasks = [(c, t) for c, a in enumerate(active) for t in a.prep.tasks]
    todo = sum(len(a.prep.todo) for a in active)
    progress = Progress(todo, f"rendering {len(active)} clips", enabled=show_progress and bool(todo))
    pool = None
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="finish") as finisher:
        finishing: list[Future] = []
        try:
            if tasks:
                pool = RenderPool(
                    [a.prep.plan for a in active], choice, n_workers, [a.prep.files.exr for a in active], tasks, threads
                )
            for a in active:  # clips with nothing to render finish at once
                if not a.left:
                    finishing.append(finisher.submit(_finish_clip, a.start(progress), a, 0))
            with progress:
                for r in pool.results() if pool else ():
                    a = active[r.clip]
                    (a.feed or a.start(progress)).take(r)
                    a.left -= 1
                    if not a.left:
                        finishing.append(finisher.submit(_finish_clip, a.feed, a, pool.size))
            for f in finishing:
                f.result()
        except BaseException as exc:
            _stop(pool, active, finishing, exc)
        finally:
            if pool is not None:
                pool.close(now=False)


def _render_on_ray(
    active: list[_Active], address: str | None, segment_frames: int | None, show_progress: bool, force: bool
) -> None:
    """The batch as Ray tasks: segments write their frames, each clip's encode follows them. A
    segment skips frames on disk with its key (that is what makes a retry safe), so ``force``
    removes them first."""
    if address is None:  # a cluster of this machine only: Ray reads this as it is imported, and then binds to 127.0.0.1
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    from pipeline.jobs import ray_backend  # Ray is an optional extra and seconds to import: only this backend loads it

    ray_backend.connect(address)
    todo = sum(len(a.prep.todo) for a in active)
    progress = Progress(todo, f"rendering {len(active)} clips on Ray", enabled=show_progress and bool(todo))

    def on_segment(c: int, done: dict) -> None:
        progress.advance(len(done["rendered"]))
        active[c].spent.builds += done["built"]

    def on_clip(c: int, done) -> None:
        _clip_done_on_ray(active[c], done, progress)

    if force:
        _remove_frames(active)
    plans = ray_backend.submit([a.prep for a in active], segment_frames)
    try:
        with progress:
            ray_backend.wait_all(plans, on_segment, on_clip)
    except BaseException as exc:
        ray_backend.cancel(plans)
        _stop(None, active, [], exc)


def _clip_done_on_ray(a: _Active, done, progress: Progress) -> None:
    """Record a clip whose encode task ended: its outputs and timings (``done``), or why it failed."""
    if isinstance(done, BaseException):
        a.outcome.status, a.outcome.error = "failed", str(done).strip().splitlines()[-1]
        log.error("%s: %s", a.outcome.name, a.outcome.error)
        return
    a.outcome.status = "done" if a.prep.todo else "reused"
    a.outcome.outputs = [Path(p) for p in done["outputs"]] + [a.prep.out_dir / MANIFEST]
    a.outcome.timings, a.outcome.frames["scene_builds"] = done["timings"], a.spent.builds
    progress.note(
        f"{a.outcome.name}: done, {len(a.prep.order)} frames ({len(a.prep.todo)} rendered, "
        f"{len(a.prep.done)} reused) in {a.prep.out_dir}"
    )


def _remove_frames(active: list[_Active]) -> None:
    """The frame files a forced run renders again (a Ray segment keeps any it finds)."""
    for a in active:
        for j in a.prep.todo:
            a.prep.files.png(j).unlink(missing_ok=True)
            a.prep.files.exr_path(j).unlink(missing_ok=True)


def _finish_clip(feed: ClipFeed, a: _Active, workers: int) -> None:
    """A clip whose frames are all in: its plots, encoders, warp files and manifest. A failure
    here fails this clip only."""
    plan, out_dir, t1 = a.prep.plan, a.prep.out_dir, time.perf_counter()
    try:
        feed.close()  # the reused frames after the last new one reach the sink; every frame is on disk
        reused = not a.prep.render_onion and plan.config.outputs.onion_skin.enabled
        made = finish.after_frames_with_plots(plan, out_dir, feed.sink, a.prep.onion_path if reused else None)
        result = RunResult(
            out_dir,
            len(a.prep.order),
            len(a.prep.todo),
            len(a.prep.done),
            workers=workers,
            outputs=made,
            variant=a.prep.choice.variant,
            worker_start="batch",
            strips_rendered=a.spent.strips_rendered,
        )
        now = time.perf_counter()
        result.timings = {
            "frames_s": t1 - a.started,
            "finish_s": now - t1,
            "total_s": now - a.started,
            **a.spent.seconds,
        }
        finish.write_run_manifest(plan, out_dir, a.prep.choice, a.prep.key, result)
    except (OSError, InputError) as exc:
        a.outcome.status, a.outcome.error = "failed", str(exc)
        log.error("%s: %s", a.outcome.name, exc)
        return
    a.outcome.status = "done" if a.prep.todo else "reused"
    a.outcome.frames["scene_builds"] = a.spent.builds
    a.outcome.outputs, a.outcome.timings = [*made, out_dir / MANIFEST], result.timings
    feed.progress.note(
        f"{a.outcome.name}: done, {len(a.prep.order)} frames ({len(a.prep.todo)} rendered, "
        f"{len(a.prep.done)} reused) in {out_dir}"
    )


def _stop(pool, active: list[_Active], finishing: list[Future], exc: BaseException) -> None:
    """End every part of the batch and say how far it got."""
    if pool is not None:
        pool.close()
    for f in finishing:
        f.cancel()
    for a in active:
        a.abort()
    done = sum(a.prep.frames_on_disk() for a in active)
    total = sum(len(a.prep.order) for a in active)
    where = active[0].prep.out_dir.parent if active else Path(".")
    if isinstance(exc, KeyboardInterrupt):
        raise Interrupted(done, total, where, stop_signal(exc)) from None
    if isinstance(exc, (WorkerDied, OSError)):
        raise RunFailed(str(exc), done, total, where) from None
    raise exc


def write_index(result: BatchResult, out_root: Path) -> Path:
    """``index.json``: every clip of the batch, its status, outputs (sizes) and timings."""

    def entry(c: ClipOutcome) -> dict:
        return {
            "name": c.name,
            "status": c.status,
            "error": c.error,
            "out_dir": None if c.out_dir is None else os.path.relpath(c.out_dir, out_root),
            "config_hash": c.config_hash,
            "frames": c.frames,
            "outputs": [
                {"path": os.path.relpath(p, out_root), "bytes": p.stat().st_size} for p in c.outputs if p.is_file()
            ],
            "timings_s": {k: round(v, 4) for k, v in c.timings.items()},
        }

    data = {
        "clips": [entry(c) for c in result.clips],
        "variant": result.variant,
        "workers": result.workers,
        "seconds": round(result.seconds, 3),
    }
    out_root.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out_root / INDEX, json.dumps(data, indent=1) + "\n")
    return out_root / INDEX
