"""``--backend ray``: a batch's frames rendered as Ray tasks, on this machine or a cluster.

Imported only for that backend (Ray is an optional extra: ``pip install 'mocap-pipeline[ray]'``).
Plain tasks, no actors:

- a **segment** (consecutive frames of one clip) renders in a Ray worker process, which keeps its
  Mitsuba variant and the scenes of the clips it rendered last (keyed by the clip's frame key),
  and writes each frame atomically into the output root, which on a farm is shared storage at
  the same path on every node. Only paths and counts come back: frames never pass through the
  driver. A frame already on disk with its key is skipped, so a retried segment (a worker or a
  node lost) redoes only what is missing;
- a clip's **encode** task runs after its segments (their results are its arguments, so Ray
  orders it), reads the frames from the output root and writes the video, GIF, contact sheet,
  figures, warp files and manifest.

A task takes one CPU and renders with one Dr.Jit thread, so a node runs one task per core, the
local backend's layout (one worker process per core): each frame's Python work (posing, sRGB,
labels) would leave the other cores of a many-thread task idle (docs/performance.md). Dr.Jit is
told its thread count from the CPUs Ray assigned, since Ray sets ``OMP_NUM_THREADS`` but not
Dr.Jit's pool. Segments are sized so that each task slot gets at least four, of at least
:data:`SEGMENT_MIN` frames.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import as_completed

import numpy as np
import ray

from pipeline import atomic
from pipeline.jobs import finish, render_process
from pipeline.jobs.prepare import Prepared, run_folders
from pipeline.jobs.render_job import RunResult
from pipeline.jobs.render_process import RenderProcess
from pipeline.jobs.sink import FrameSink
from pipeline.jobs.workers import RENDER_KEY_ATTR
from pipeline.jobs.writer import FrameWriter
from pipeline.outputs.images import read_image, write_png
from pipeline.rendering.variant import VariantChoice

SEGMENT_MIN = 48  # frames: a segment pays for a task's scheduling and, at worst, a scene build
SEGMENTS_PER_SLOT = 4  # so that the last segments even out across the task slots
_driver: dict = {}  # the driver: its reaper, when it started a cluster of its own


def connect(address: str | None) -> None:
    """Join the cluster at ``address`` (``auto``, or ``HOST:PORT``), or start one on this machine
    bound to the loopback interface only (with ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` set before
    Ray was imported, which the batch does), its session files in a folder of this run's own that
    :mod:`~pipeline.jobs.ray_reaper` removes, with every process of the cluster, once this
    process has ended, however it ends. A driver that already called ``ray.init`` keeps its own."""
    if ray.is_initialized():
        return
    if address is not None:
        ray.init(address=address, log_to_driver=False)
        return
    # short, under /tmp: Ray's socket paths must fit in 107 bytes
    folder = tempfile.mkdtemp(prefix=f"mocap-ray-{os.getpid()}-", dir="/tmp" if os.path.isdir("/tmp") else None)
    reaper = subprocess.Popen(
        [sys.executable, "-m", "pipeline.jobs.ray_reaper", folder],
        stdin=subprocess.PIPE,
        env={k: v for k, v in os.environ.items() if k != "RAY_TMPDIR"},
        start_new_session=True,
    )
    _driver["reaper"] = reaper  # its pipe stays open as long as this process lives
    os.environ["RAY_TMPDIR"] = folder  # Ray's public setting for its temp folder; every cluster process inherits it
    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)


CPUS_PER_TASK = 1


def segments(frames: list[int], slots: int, size: int | None = None) -> list[list[int]]:
    """``frames`` cut into consecutive segments: of ``size`` frames, or by default at least
    :data:`SEGMENTS_PER_SLOT` per task slot and at least :data:`SEGMENT_MIN` frames each."""
    if not frames:
        return []
    size = size or max(SEGMENT_MIN, math.ceil(len(frames) / (SEGMENTS_PER_SLOT * max(slots, 1))))
    return [frames[i : i + size] for i in range(0, len(frames), size)]


def _process(choice: VariantChoice) -> RenderProcess:
    """This Ray worker process's render state (:mod:`pipeline.jobs.render_process`), Dr.Jit's
    threads on the CPUs Ray gave the task."""
    cpus = ray.get_runtime_context().get_assigned_resources().get("CPU", 1)
    return render_process.set_up(choice, max(1, int(cpus)))


@ray.remote(max_retries=3)
def render_segment(prep: Prepared, frames: list[int]) -> dict:
    """Render and write the frames of a segment that are not on disk yet (safe to retry)."""
    t0 = time.perf_counter()
    process = _process(prep.choice)
    rendered, built = [], False
    guard = prep.fence.check if prep.fence is not None else None  # a task of a driver that died writes nothing
    writer = FrameWriter(prep.files, prep.key, sink=None, guard=guard)  # a frame is written while the next renders
    try:
        for j in frames:
            if guard is not None:
                guard()
            if prep.reusable(j):
                continue
            renderer, _, new = process.renderer(prep.key, prep.plan.job)
            built |= new
            frame = renderer.frame(int(j))
            writer.save(j, frame.image, frame.linear if prep.files.exr else None, frame.plate_checksum)
            rendered.append(j)
    finally:
        writer.close()
    return {
        "frames": list(frames),
        "rendered": rendered,
        "built": built,
        "pid": os.getpid(),
        "seconds": time.perf_counter() - t0,
    }


@ray.remote(max_retries=3)
def render_onion(prep: Prepared) -> dict:
    """The clip's onion-skin still, written with its key."""
    from pipeline.jobs.plan import camera_spec
    from pipeline.rendering.onion import onion_skin  # Mitsuba loads in the task, after the variant

    _process(prep.choice)
    o = prep.plan.config.outputs.onion_skin
    still = onion_skin(prep.plan.job, o.poses, tuple(o.resolution), o.spp, camera_spec(prep.plan.loaded), o.fade)
    if prep.fence is not None:
        prep.fence.check()
    write_png(prep.onion_path, still.image, {RENDER_KEY_ATTR: prep.onion_key})
    return {"frames": [], "rendered": [], "built": False, "pid": os.getpid(), "seconds": 0.0}


@ray.remote(max_retries=1)
def encode_clip(prep: Prepared, *done: dict) -> dict:
    """After the clip's segments (``done``): its video, GIF, contact sheet, figures, warp files
    and manifest, from the frames in the output root."""
    t0 = time.perf_counter()
    if prep.fence is not None:
        prep.fence.check()
    # every segment is in, retries too: what a killed task was writing is litter now
    atomic.remove_partials(*run_folders(prep.out_dir))
    sink = FrameSink(prep.plan, prep.out_dir)
    try:
        for k, j in enumerate(prep.order):
            sink.add(k, j, read_image(prep.files.png(j), np.uint8)[..., :3])
    except BaseException:
        sink.abort()
        raise
    onion = prep.onion_path if prep.plan.config.outputs.onion_skin.enabled else None  # a task of its own wrote it
    made = finish.after_frames_with_plots(prep.plan, prep.out_dir, sink, onion)
    pids = {d["pid"] for d in done}
    result = RunResult(
        prep.out_dir,
        len(prep.order),
        len(prep.todo),
        len(prep.done),
        workers=len(pids),
        outputs=made,
        variant=prep.choice.variant,
        worker_start="ray",
    )
    result.timings = {
        "frames_s": sum(d["seconds"] for d in done),
        "finish_s": time.perf_counter() - t0,
        "total_s": time.perf_counter() - t0 + sum(d["seconds"] for d in done),
    }
    finish.write_run_manifest(prep.plan, prep.out_dir, prep.choice, prep.key, result)
    return {"outputs": [str(p) for p in made], "timings": result.timings}


def submit(preps: list[Prepared], segment_frames: int | None = None):
    """Every clip's segment tasks and its encode task after them: ``[(segment refs, encode ref)]``."""
    per_task = CPUS_PER_TASK
    slots = max(1, int(ray.cluster_resources().get("CPU", 1)) // per_task)
    plans = []
    for prep in preps:
        shared = ray.put(prep)
        parts = [
            render_segment.options(num_cpus=per_task).remote(shared, seg)
            for seg in segments(prep.todo, slots, segment_frames)
        ]
        if prep.render_onion:
            parts.append(render_onion.options(num_cpus=per_task).remote(shared))
        # no CPU reserved: the encode overlaps the next clip's segments, as the local backend's does
        plans.append((parts, encode_clip.options(num_cpus=0).remote(shared, *parts)))
    return plans


def wait_all(plans, on_segment, on_clip) -> None:
    """Call ``on_segment(clip, result)`` as each segment ends and ``on_clip(clip, result or
    exception)`` as each clip's encode does; as ``concurrent.futures`` futures, so a driver of
    another engine would look the same."""
    segment_of = {ref.future(): c for c, (parts, _) in enumerate(plans) for ref in parts}
    encode_of = {enc.future(): c for c, (_, enc) in enumerate(plans)}
    for fut in as_completed(segment_of):
        if fut.exception() is None:
            on_segment(segment_of[fut], fut.result())
    for fut in as_completed(encode_of):
        on_clip(encode_of[fut], fut.exception() or fut.result())


def cancel(plans) -> None:
    for parts, enc in plans:
        for ref in (*parts, enc):
            ray.cancel(ref, force=True)
