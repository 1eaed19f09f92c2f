"""The main job: a config in, ``outputs/<name>/`` out.

Order: plan (validates everything, writes nothing), choose the Mitsuba variant, skip frames
already rendered with the same key, start the workers and, while they set up, draw the plots;
then render the rest (in ``workers`` processes, or in this one; the onion skin is one more
task) while a writer thread here writes each frame as soon as it is rendered and streams the
frames, in order, into the MP4 encoder, the GIF (indexed once its palette is made) and the
contact-sheet buffer, so encoding overlaps rendering. The contact sheet is composed in a thread
as soon as its last frame is in; the GIF's encoding and the MP4's end follow the last frame,
then ``manifest.json``. Every file is written atomically, so an interrupted run (Ctrl-C, a
crash, a killed machine) leaves only complete frames (on Ctrl-C or a dead worker, every frame
that finished rendering), and the same command resumes it.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline import atomic
from pipeline.clock import cpu_seconds
from pipeline.config.load import LoadedConfig, config_hash
from pipeline.errors import os_error_line, stop_signal
from pipeline.jobs.lock import run_lock
from pipeline.jobs.plan import Plan, make_plan
from pipeline.jobs.progress import Progress
from pipeline.jobs.workers import ONION, RENDER_KEY_ATTR, FrameFiles, RenderPool, WorkerDied, carries_key
from pipeline.outputs.images import read_image, write_png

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


def run_folders(out_dir: Path) -> tuple[Path, ...]:
    """The folders a run writes its files in (and so the only ones it cleans up)."""
    return out_dir, out_dir / "frames", out_dir / "figures", out_dir / "warp"


def frame_key(plan: Plan, variant: str) -> str:
    """What a frame file must carry to be reused: the plan's render key and the variant."""
    return config_hash({"render": plan.render_key, "variant": variant})


def onion_key(plan: Plan, frame_key_: str) -> str:
    """What the onion-skin still must carry to be reused: the frames' key (motion, warp, view,
    camera, scene, render settings, variant), its own settings and the frame range it spans."""
    o = plan.config.outputs.onion_skin
    return config_hash({"frames": frame_key_, "onion": o.model_dump(mode="json", exclude={"enabled"}),
                        "range": [int(plan.frames[0]), int(plan.frames[-1])]})


def default_workers() -> int:
    """One worker per CPU core, each with one render thread (docs/performance.md has the measurements)."""
    return max(1, os.cpu_count() or 1)


def done_frames(plan: Plan, files: FrameFiles, key: str) -> set[int]:
    """Frames whose files exist and carry ``key`` (complete by construction: writes are atomic)."""
    return {j for j in map(int, plan.frames) if files.done(j, key)}


def subject_box(plan: Plan, frames, margin: float = 0.12) -> tuple[int, int, int, int]:
    """The part of a panel the figures occupy in ``frames`` (projected joints, with a margin)."""
    from pipeline.render.camera import project

    w, h = plan.settings.width, plan.settings.height
    pts = []
    for scene, cam in zip(plan.scenes, plan.cameras):
        for p in scene:
            for j in frames:
                pts.append(project(cam, int(j), np.concatenate([p.poses.start[j], p.poses.end[j]]), w, h))
    pts = np.concatenate(pts)
    pts = pts[np.isfinite(pts).all(axis=1)]
    (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
    pad = margin * max(x1 - x0, y1 - y0) + 0.08 * h
    x0, x1 = int(max(0, x0 - pad)), int(min(w, x1 + pad))
    y0, y1 = int(max(0.1 * h, y0 - pad)), int(min(0.92 * h, y1 + pad))  # clear of the title and counter
    return (x0, x1, y0, y1) if x1 - x0 > 8 and y1 - y0 > 8 else (0, w, 0, h)


GIF_MEMORY_WARNING = 1 << 30  # bytes of GIF frames held until the end that earn a warning


def gif_step(plan: Plan) -> int:
    """The GIF takes every ``gif_step``-th frame (its fps from the video's)."""
    return max(1, round(plan.video_fps / plan.config.outputs.gif.fps))


GIF_PALETTE_SHARE = 0.75  # the GIF's palette comes from frames spread over this share of it ...
GIF_PALETTE_MAX = 240  # ... or over its first 240 frames (16 s at 15 fps), whichever is fewer


def gif_frame_count(plan: Plan) -> int:
    """How many frames the GIF takes (0 without a GIF)."""
    return math.ceil(len(plan.frames) / gif_step(plan)) if plan.config.outputs.gif.enabled else 0


def gif_palette_frames(plan: Plan) -> int:
    """How many of the GIF's first frames its palette is made from: enough of the clip for its
    colours, early enough that the frames after it are indexed while the rest render."""
    n = gif_frame_count(plan)
    return max(1, min(GIF_PALETTE_MAX, math.ceil(GIF_PALETTE_SHARE * n)))


def gif_frames_bytes(plan: Plan) -> tuple[int, int]:
    """How many frames the GIF takes and, at most, the bytes they occupy until it is written at
    the end (Pillow's GIF writer needs them all at once): every frame's palette indices (one byte
    a pixel) and the full-colour frames that wait for the palette (three)."""
    from pipeline.outputs.video import gif_size

    n = gif_frame_count(plan)
    if not n:
        return 0, 0
    w, h = gif_size(*plan.resolution, plan.config.outputs.gif.width)
    return n, w * h * (n + 3 * gif_palette_frames(plan))


class FrameSink:
    """Everything made from the frames, fed in output order: the MP4 (encoded as frames come),
    the contact sheet (composed in a thread once its last frame is in, while the last frames
    render) and the GIF (indexed as frames come once its palette is made, written at
    :meth:`finish` beside the MP4's end)."""

    def __init__(self, plan: Plan, out_dir: Path) -> None:
        from concurrent.futures import ThreadPoolExecutor

        from pipeline.outputs.video import GifWriter, Mp4Writer

        out = plan.config.outputs
        self.plan, self.out_dir = plan, out_dir
        self.mp4 = Mp4Writer(out_dir / f"{plan.name}.mp4", plan.video_fps, out.video.crf, out.video.preset) \
            if out.video.enabled else None
        self.gif_step = gif_step(plan)
        self.gif = GifWriter(out_dir / f"{plan.name}.gif", plan.video_fps / self.gif_step, out.gif.width, out.gif.hold,
                             gif_palette_frames(plan)) if out.gif.enabled else None
        cs = out.contact_sheet
        n = len(plan.frames)
        self.every = cs.every or max(1, math.ceil(n / cs.columns))
        self.last_sheet_frame = (n - 1) // self.every * self.every
        self.sheet = [] if cs.enabled else None
        self.jobs = ThreadPoolExecutor(max_workers=2, thread_name_prefix="figures")
        self.made = []  # futures of paths

    def add(self, k: int, j: int, image: np.ndarray) -> None:
        """Frame ``j``, the ``k``-th of the run."""
        if self.mp4 is not None:
            self.mp4.add(image)
        if self.gif is not None and k % self.gif_step == 0:
            self.gif.add(image)
        if self.sheet is not None and k % self.every == 0:
            self.sheet.append((j, image))
            if k == self.last_sheet_frame:
                self.made.append(self.jobs.submit(self._write_sheet, self.sheet))
                self.sheet = None

    def _write_sheet(self, frames: list[tuple[int, np.ndarray]]) -> Path:
        from pipeline.outputs.images import write_png
        from pipeline.outputs.sheets import contact_sheet

        cs = self.plan.config.outputs.contact_sheet
        panels = len(self.plan.scenes)
        titles = [scene[0].title for scene in self.plan.scenes] if panels > 1 else []
        box = subject_box(self.plan, [j for j, _ in frames])
        img = contact_sheet(frames, panels, titles, cs.columns, cs.width, box)
        return write_png(self.out_dir / "figures" / "contact_sheet.png", img, fast=True)

    def submit(self, fn, *args) -> None:
        """Run ``fn(*args)`` (which returns the path it wrote) in the sink's threads."""
        self.made.append(self.jobs.submit(fn, *args))

    def finish(self) -> list[Path]:
        """Close the MP4, write the GIF, wait for the sheet; the paths made."""
        if self.mp4 is not None:
            self.made.insert(0, self.jobs.submit(self.mp4.close))
            self.mp4 = None
        if self.gif is not None:
            self.made.append(self.jobs.submit(self.gif.close))
            self.gif = None
        try:
            return [f.result() for f in self.made]
        finally:
            self.jobs.shutdown()

    def abort(self) -> None:
        self.jobs.shutdown(wait=True, cancel_futures=True)
        if self.mp4 is not None:
            self.mp4.abort()
            self.mp4 = None


def _plots(plan: Plan, fig_dir: Path) -> list[Path]:
    """The warp curve and the joint-speed plot (this process does them while workers render)."""
    from pipeline.kinematics.fk import forward_kinematics
    from pipeline.outputs import figures
    from pipeline.timewarp.resample import resample
    from pipeline.timewarp.spec import build_timemap

    out, cfg = plan.config.outputs, plan.config
    formats = list(dict.fromkeys(out.figure_formats))
    made = []
    if out.warp_curve.enabled:
        made += figures.write_figure(figures.warp_curve_figure(plan.timemap, f"{plan.name}: time warp"),
                                     fig_dir / "warp_curve", formats)
    if out.joint_speed.enabled:
        # the warped motion at the input's rate, so the speed curve is as smooth as the original's
        fine = plan.warped
        if plan.timemap.fps_out < plan.original.fps:
            spec = dataclasses.replace(plan.warp_spec, fps=None)
            fine = resample(plan.original, build_timemap(spec, plan.original) if spec.align_to is None
                            else _fine_dtw(plan), spec.interpolation)
        po, pw = forward_kinematics(plan.original), forward_kinematics(fine)
        bone = out.joint_speed.joint or figures.fastest_hand(po)
        tm = plan.timemap
        made += figures.write_figure(
            figures.joint_speed_figure(po, pw, bone, tm, (cfg.view.labels.original, cfg.view.labels.warped)),
            fig_dir / "joint_speed", formats)
    return made


def _fine_dtw(plan: Plan):
    from pipeline.timewarp.spec import retime

    return retime(plan.timemap, 1.0, plan.original.fps)


class FrameWriter:
    """A thread that writes each frame's files as soon as it is rendered (:meth:`save`, in any
    order) and feeds the sink in output order (:meth:`feed`), so encoding overlaps rendering and
    a stopped run keeps every frame that finished. The calls block when the thread is a few
    frames behind; errors surface in them and in :meth:`close`. Without a ``sink`` only
    :meth:`save` is for use (the benchmarks time frames with it)."""

    def __init__(self, files: FrameFiles, key: str, sink: FrameSink | None, depth: int = 8) -> None:
        import queue
        import threading

        self.files, self.key, self.sink = files, key, sink
        self.queue: queue.Queue = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self.stopping = False  # abort(): write what is queued, feed nothing more
        self.thread = threading.Thread(target=self._run, name="frame-writer", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        from pipeline.outputs.images import write_exr, write_png

        meta = {RENDER_KEY_ATTR: self.key}
        while True:
            item = self.queue.get()
            if item is None:
                return
            if self.error is not None:
                continue
            try:
                if item[0] == "save":
                    _, j, image, linear = item
                    if self.files.exr and linear is not None:
                        write_exr(self.files.exr_path(j), linear, meta)
                    write_png(self.files.png(j), image, meta, fast=True)
                elif not self.stopping:
                    _, k, j, image = item
                    if image is None:
                        image = read_image(self.files.png(j), np.uint8)[..., :3]
                    self.sink.add(k, j, image)
            except BaseException as exc:  # noqa: BLE001 - handed to the main thread
                self.error = exc

    def _put(self, item) -> None:
        if self.error is not None:
            raise self.error
        self.queue.put(item)

    def save(self, j: int, image, linear) -> None:
        """Write frame ``j``'s PNG (and EXR, with ``linear``)."""
        self._put(("save", j, image, linear))

    def feed(self, k: int, j: int, image) -> None:
        """Hand frame ``j``, the ``k``-th of the run, to the sink (``image`` None: read it back)."""
        self._put(("feed", k, j, image))

    def close(self) -> None:
        """Write and feed what is queued, then stop; raises the thread's error, if any."""
        self.queue.put(None)
        self.thread.join()
        if self.error is not None:
            raise self.error

    def abort(self) -> None:
        """Stop soon: the few frames queued for saving are still written, the sink gets nothing
        more; a write that fails now is dropped with the rest."""
        import queue

        self.stopping = True
        try:
            self.queue.put(None, timeout=30)
        except queue.Full:  # the thread is stuck: give up on it
            return
        self.thread.join(timeout=30)


def run(loaded: LoadedConfig, out_root: Path, n_workers: int | None = None, force: bool = False,
        show_progress: bool = True, threads: int | None = None) -> RunResult:
    """Render ``loaded`` into ``out_root/<name>/``; see the module docstring."""
    from pipeline.render.variant import choose_variant

    t_start, cpu_start = time.perf_counter(), cpu_seconds()
    plan = make_plan(loaded)
    choice = choose_variant(loaded.config.render.variant)
    out_dir = Path(out_root) / plan.name
    atomic.inside(out_root, out_dir)
    with run_lock(out_dir):
        return _run(plan, choice, out_dir, n_workers, force, show_progress, threads, t_start, cpu_start)


def _run(plan: Plan, choice, out_dir: Path, n_workers: int | None, force: bool, show_progress: bool,
         threads: int | None, t_start: float, cpu_start: tuple[float, float]) -> RunResult:
    """:func:`run` in ``out_dir``, whose lock this process holds."""
    cfg = plan.config
    files = FrameFiles(out_dir / "frames", cfg.outputs.frames.exr)
    files.folder.mkdir(parents=True, exist_ok=True)
    if atomic.remove_partials(*run_folders(out_dir)):
        log.info("removed unfinished files of an interrupted run")
    key = frame_key(plan, choice.variant)
    _forget_other_run(plan, out_dir)
    done = set() if force else done_frames(plan, files, key)
    order = [int(j) for j in plan.frames]
    todo = [j for j in order if j not in done]
    n_workers = default_workers() if n_workers is None else n_workers
    log.info("%s: %d frames, %d already rendered, %d to render with %d worker(s), %s", plan.name, len(order),
             len(done), len(todo), n_workers, choice.variant)
    timings = {"startup_s": time.perf_counter() - t_start}

    n_gif, gif_bytes = gif_frames_bytes(plan)
    if gif_bytes > GIF_MEMORY_WARNING:
        log.warning("the GIF keeps its %d frames in memory until the end (up to %.1f GB); lower outputs.gif.fps or "
                    "outputs.gif.width, render fewer frames, or set outputs.gif: false", n_gif, gif_bytes / 1e9)

    result = RunResult(out_dir, len(order), len(todo), len(done), workers=0, variant=choice.variant)
    made: list[Path] = []
    onion_path, onion_meta = out_dir / "figures" / "onion_skin.png", {RENDER_KEY_ATTR: onion_key(plan, key)}
    onion = cfg.outputs.onion_skin.enabled
    if onion and not force and carries_key(onion_path, onion_meta[RENDER_KEY_ATTR]):
        onion = False  # the same still as last time
        made.append(onion_path)
    tasks = ([ONION] if onion else []) + todo
    stats = dict.fromkeys(("mitsuba_render_s", "mitsuba_render_cpu_s", "mitsuba_update_s", "mitsuba_update_cpu_s",
                           "worker_setup_s", "worker_setup_cpu_s", "worker_busy_s"), 0.0)
    progress = Progress(len(todo), f"rendering {plan.name}", enabled=show_progress and bool(todo))
    t0 = time.perf_counter()
    pending: dict[int, np.ndarray] = {}  # rendered, written, not yet fed to the sink (waiting for an earlier frame)
    k = 0
    pool = sink = writer = None
    try:
        # the workers first: forked, they must not inherit the threads the writer and sink start
        pool = RenderPool(plan, choice, n_workers, cfg.outputs.frames.exr, tasks, threads) if tasks else None
        result.workers = pool.size if pool else 0  # processes that rendered (fewer than asked for a few frames)
        result.worker_start = pool.start_method if pool else "none"
        sink = FrameSink(plan, out_dir)
        writer = FrameWriter(files, key, sink)
        plots_first = pool is None or not pool.in_process  # while the workers start up
        with progress:
            if plots_first:
                made += _plots(plan, out_dir / "figures")
            for r in pool.results() if pool else ():
                for name, spent in (("mitsuba_render", r.render), ("mitsuba_update", r.update), ("worker_setup", r.setup)):
                    stats[f"{name}_s"] += spent.wall
                    stats[f"{name}_cpu_s"] += spent.cpu
                stats["worker_busy_s"] += r.busy.wall
                if r.task == ONION:
                    sink.submit(write_png, onion_path, r.image, onion_meta)
                    continue
                writer.save(r.task, r.image, r.linear)  # on disk now, whatever comes before it
                pending[r.task] = r.image
                progress.advance()
                while k < len(order) and (order[k] in pending or order[k] in done):
                    jj = order[k]
                    writer.feed(k, jj, pending.pop(jj, None))  # None: reused, the writer reads it back
                    k += 1
            for kk in range(k, len(order)):  # frames reused from an earlier run, after the last new one
                writer.feed(kk, order[kk], None)
            writer.close()
            if not plots_first:  # this process rendered: now it is free
                made += _plots(plan, out_dir / "figures")
    except KeyboardInterrupt as exc:
        _stop(pool, writer, sink, out_dir)
        raise Interrupted(len(done_frames(plan, files, key)), len(order), out_dir, stop_signal(exc)) from None
    except (WorkerDied, OSError) as exc:  # a dead worker; a full disk, a path that cannot be written
        _stop(pool, writer, sink, out_dir)
        raise RunFailed(_why(exc), len(done_frames(plan, files, key)), len(order), out_dir) from None
    except BaseException:
        _stop(pool, writer, sink, out_dir)
        raise
    timings["frames_s"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    try:
        if pool is not None:
            pool.close(now=False, wait=False)  # the workers exit while the finishing files are written
        made = sink.finish() + made
        made += _warp_files(plan, out_dir)
        if pool is not None:
            pool.join()
        timings["finish_s"] = time.perf_counter() - t1
        timings.update(stats)
        own, kids = (b - a for a, b in zip(cpu_start, cpu_seconds()))
        timings.update(cpu_this_process_s=own, cpu_workers_s=kids)
        timings["total_s"] = time.perf_counter() - t_start
        result.outputs = made
        result.timings = timings
        _manifest(plan, out_dir, choice, key, result)
    except KeyboardInterrupt as exc:  # every frame is in: only the files made from them are lost
        _stop(pool, None, sink, out_dir)
        raise Interrupted(len(order), len(order), out_dir, stop_signal(exc)) from None
    except OSError as exc:
        _stop(pool, None, sink, out_dir)
        raise RunFailed(_why(exc), len(order), len(order), out_dir) from None
    return result


def _forget_other_run(plan: Plan, out_dir: Path) -> None:
    """Remove the manifest, MP4 and GIF of an earlier run with another config: until this run
    writes its own, they would describe pictures that are no longer there."""
    manifest = out_dir / "manifest.json"
    try:
        same = json.loads(manifest.read_text()).get("config_hash") == plan.loaded.hash()
    except (OSError, ValueError):  # none yet, or unreadable: nothing to trust either way
        same = not manifest.exists()
    if not same:
        for p in (manifest, out_dir / f"{plan.name}.mp4", out_dir / f"{plan.name}.gif"):
            p.unlink(missing_ok=True)
        log.info("removed the manifest, video and GIF of an earlier run with another config")


def _why(exc: BaseException) -> str:
    """One line for the user: ``file: what went wrong`` for a file, the message otherwise."""
    return os_error_line(exc) if isinstance(exc, OSError) and exc.strerror else str(exc)


def _stop(pool: RenderPool | None, writer: FrameWriter | None, sink: FrameSink | None, out_dir: Path) -> None:
    """Stop the workers, the writer thread and the MP4, dropping what is not written, and remove
    the run's unfinished files."""
    if pool is not None:
        pool.close()
    if writer is not None:
        writer.abort()
    if sink is not None:
        sink.abort()
    atomic.remove_partials(*run_folders(out_dir))


def _warp_files(plan: Plan, out_dir: Path) -> list[Path]:
    from pipeline.mocap.amc_writer import write_amc

    warp_dir = out_dir / "warp"
    atomic.write_text(warp_dir / "timemap.csv", plan.timemap.to_csv())
    amc = write_amc(plan.warped, warp_dir / "warped.amc", comment=f"{plan.name}: the warped motion (mocap-pipeline)")
    return [warp_dir / "timemap.csv", amc]


def outside_render_share(result: RunResult, with_updates: bool = False) -> float:
    """Share of the run's wall time not spent inside Mitsuba's render calls, per worker (with
    ``with_updates``, nor in its scene updates: the per-frame rebuild of the acceleration
    structure for the moved meshes)."""
    t = result.timings
    inside = t.get("mitsuba_render_s", 0.0) + (t.get("mitsuba_update_s", 0.0) if with_updates else 0.0)
    inside /= max(result.workers, 1)
    return max(0.0, 1.0 - inside / t["total_s"]) if t.get("total_s") else float("nan")


def cpu_split(result: RunResult) -> dict[str, float]:
    """The machine's CPU time during the run (all its cores over the whole wall time), in shares
    that add up to 1:

    - ``render``: Mitsuba's render calls;
    - ``mitsuba_other``: Mitsuba's other work, its scene updates (the acceleration structure
      rebuilt for the moved meshes) and each worker's set-up (import, variant, scene build);
    - ``pipeline``: everything else the job's processes did (parse, FK, warp, capsule geometry,
      sRGB and labels, PNG, H.264 and GIF encoding, figures, files, Python itself), and the cores
      it left idle while it ran alone (before the workers start, after the last frame);
    - ``idle``: the cores idle the rest of the time (the last frames' imbalance, hand-overs).

    Counting CPU rather than wall time charges this process's encoders and plots even while they
    overlap the renders: they take the renders' cores.
    """
    t = result.timings
    cores = os.cpu_count() or 1
    capacity = cores * t.get("total_s", 0.0)
    if not capacity:
        return {"render": float("nan"), "mitsuba_other": float("nan"), "pipeline": float("nan"), "idle": float("nan")}
    render = t.get("mitsuba_render_cpu_s", 0.0)
    other = t.get("mitsuba_update_cpu_s", 0.0) + t.get("worker_setup_cpu_s", 0.0)
    used = t.get("cpu_this_process_s", 0.0) + t.get("cpu_workers_s", 0.0)
    alone = (cores - 1) * (t.get("startup_s", 0.0) + t.get("finish_s", 0.0))
    pipeline = max(0.0, used - render - other) + alone
    idle = max(0.0, capacity - render - other - pipeline)
    total = render + other + pipeline + idle  # = capacity unless the CPU counts overshoot a little
    return {"render": render / total, "mitsuba_other": other / total, "pipeline": pipeline / total, "idle": idle / total}


def _manifest(plan: Plan, out_dir: Path, choice, key: str, result: RunResult) -> Path:
    from pipeline.machine import package_versions
    from pipeline.outputs.manifest import file_entry, write_manifest

    t = result.timings
    data = {
        "name": plan.name,
        "config": plan.loaded.resolved(),
        "config_file": None if plan.loaded.path is None else str(plan.loaded.path),
        "config_hash": plan.loaded.hash(),
        "render_key": key,
        "inputs": [{"path": p, "sha256": h} for p, h in plan.inputs.items()],
        "versions": package_versions(),
        "variant": choice.as_dict(),
        "workers": result.workers,
        "worker_start": result.worker_start,
        "frames": {"count": len(plan.frames), "rendered": result.frames_rendered, "reused": result.frames_skipped,
                   "output_length": plan.n_output, "fps": plan.fps, "video_fps": plan.video_fps,
                   "resolution": list(plan.resolution), "spp": plan.settings.spp,
                   "files": [file_entry(out_dir / "frames" / f"frame_{int(j):05d}.png", out_dir) for j in plan.frames]},
        "timemap": {"n_input": plan.timemap.n_input, "n_output": plan.timemap.n_output, "curve": plan.timemap.curve,
                    "keys": plan.timemap.keys.tolist()},
        "timings_s": {k: round(v, 4) for k, v in t.items()},
        "seconds_per_frame": round(t["frames_s"] / result.frames_rendered, 4) if result.frames_rendered else None,
        "outside_render_share": round(outside_render_share(result), 4),
        "outside_mitsuba_share": round(outside_render_share(result, with_updates=True), 4),
        "cpu_split": {k: round(v, 4) for k, v in cpu_split(result).items()},
        "outputs": [file_entry(p, out_dir) for p in result.outputs],
    }
    return write_manifest(out_dir / "manifest.json", data)
