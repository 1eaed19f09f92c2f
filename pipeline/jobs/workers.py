"""Rendering frames in worker processes, each building its Mitsuba scene once.

The workers are a :class:`~pipeline.jobs.pool.WorkerPool`: forked where that is safe (they
start with the plan, numpy and the rest already in memory), spawned otherwise (they import
everything afresh and get the plan pickled). They set the variant the parent chose and render
the frames they are handed, sending the pixels back; the parent writes every file. One task may
be the onion-skin still instead of a frame. With one worker, the parent itself is the worker.
A worker that dies (killed, out of memory) ends the run with :class:`WorkerDied`; the workers
end with the parent, however it ends.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.clock import Spent, now
from pipeline.jobs.plan import camera_spec
from pipeline.jobs.pool import WorkerDied, WorkerPool, start_method
from pipeline.jobs.render_process import RenderProcess
from pipeline.outputs.images import read_attributes
from pipeline.outputs.integrity import is_whole

__all__ = [
    "ONION",
    "PLATE_ATTR",
    "RENDER_KEY_ATTR",
    "FrameFiles",
    "RenderPool",
    "Rendered",
    "WorkerDied",
    "carries_key",
    "init",
    "start_method",
    "work",
]

RENDER_KEY_ATTR = "mocap:render_key"
PLATE_ATTR = "mocap:plate"  # the checksum of the background plates a frame was composited on
ONION = -1  # the task number of the onion-skin still


def carries_key(path: Path, key: str, plate: str | None = None) -> bool:
    """Whether the image file at ``path`` exists, was written with render key ``key`` (and, with
    ``plate``, composited on plates of that checksum) and is whole (its checksums hold), so that
    it can be reused; a damaged one is rendered again."""
    if not path.is_file():
        return False
    stated_key, stated_plate = read_attributes(path, (RENDER_KEY_ATTR, PLATE_ATTR))
    return stated_key == key and (plate is None or stated_plate == plate) and is_whole(path)


@dataclass(frozen=True)
class FrameFiles:
    """Where frame ``j`` goes."""

    folder: Path
    exr: bool

    def png(self, j: int) -> Path:
        return self.folder / f"frame_{j:05d}.png"

    def exr_path(self, j: int) -> Path:
        return self.folder / f"frame_{j:05d}.exr"

    def done(self, j: int, key: str, plate: str | None = None) -> bool:
        """Frame ``j``'s files (PNG, and EXR when wanted) are there with ``key`` (and made on
        plates of checksum ``plate``, when given)."""
        return carries_key(self.png(j), key, plate) and (not self.exr or carries_key(self.exr_path(j), key, plate))


_worker: dict = {}  # this worker process's clips and what it sends back (set once by init)


def init(plans, choice, threads: int, want_linear) -> None:
    """Set up a worker (or the parent, for one worker): its :class:`RenderProcess` (variant,
    threads, scenes, plates), the plans of the clips it may render (one plan, or a sequence of
    them for a batch) and, per clip, whether it sends the linear pixels too."""
    plans = tuple(plans) if isinstance(plans, (list, tuple)) else (plans,)
    linear = tuple(want_linear) if isinstance(want_linear, (list, tuple)) else (want_linear,) * len(plans)
    _worker.update(plans=plans, want_linear=linear, process=RenderProcess(choice, threads))


@dataclass
class Rendered:
    """What a worker sends back for one task: the frame (or onion-skin) pixels and what its
    parts took. ``setup`` is this worker's start-up (Mitsuba's import and variant, the scene
    build), sent with its first frame only; ``busy`` is the whole task."""

    task: int  # the frame, or ONION
    image: NDArray[np.uint8]  # (H, W, 3) sRGB
    linear: NDArray[np.float32] | None  # (H, W, 3), only when EXR frames are wanted
    render: Spent  # in mi.render
    update: Spent  # in params.update() (for the onion skin, its scene build too)
    busy: Spent
    setup: Spent = Spent()
    clip: int = 0  # which of a batch's clips
    built: bool = False  # this task built the clip's scene in its worker
    plate: Spent = Spent()  # background plates rendered or read from the store for this task
    strips_rendered: int = 0  # of the plates' strips, those this task rendered
    plate_checksum: str | None = None  # of the plates the frame was composited on (None: a full frame)


def work(task) -> Rendered:
    """Render a task: frame ``j`` (or the onion skin for :data:`ONION`) of the only clip, or
    ``(clip, j)`` of a batch."""
    mark = now()
    clip, j = task if isinstance(task, tuple) else (0, task)
    plan = _worker["plans"][clip]
    if j == ONION:
        from pipeline.rendering.onion import onion_skin  # Mitsuba loads in the worker, never in the forking parent

        o = plan.config.outputs.onion_skin
        still = onion_skin(plan.job, o.poses, tuple(o.resolution), o.spp, camera_spec(plan.loaded), o.fade)
        return Rendered(ONION, still.image, None, still.render, still.update, Spent.since(mark), clip=clip)
    renderer, setup, built = _worker["process"].renderer(clip, plan.job)
    frame = renderer.frame(int(j))
    linear = frame.linear if _worker["want_linear"][clip] else None
    return Rendered(
        int(j),
        frame.image,
        linear,
        frame.render,
        frame.update,
        Spent.since(mark),
        setup,
        clip,
        built,
        frame.plate,
        frame.strips_rendered,
        frame.plate_checksum,
    )


class RenderPool:
    """``tasks`` of ``plan`` (frame numbers, or :data:`ONION`; for a batch, ``plan`` is a
    sequence of plans and the tasks are ``(clip, frame)``) rendered by ``n_workers``
    processes, which start when the pool is made and set up while the caller does other work.
    With one worker (or one task) this process renders, lazily, as :meth:`results` is read.
    ``threads`` per worker defaults to the CPU cores shared out. :meth:`close` (or leaving a
    ``with`` block) stops the workers.
    """

    def __init__(
        self, plan, choice, n_workers: int, want_linear: bool, tasks: list[int], threads: int | None = None
    ) -> None:
        n = max(1, min(n_workers, len(tasks)))
        threads = threads or max(1, (os.cpu_count() or 1) // n)
        self.size, self.threads, self.tasks = n, threads, list(tasks)
        self.pool: WorkerPool | None = None
        if n == 1:
            init(plan, choice, threads, want_linear)
        else:
            self.pool = WorkerPool(
                work, self.tasks, n, init, (plan, choice, threads, want_linear), name="render worker"
            )

    @property
    def in_process(self) -> bool:
        return self.pool is None

    @property
    def start_method(self) -> str:
        """``fork`` or ``spawn``, or ``none`` when this process renders."""
        return "none" if self.pool is None else self.pool.method

    @property
    def pids(self) -> list[int]:
        return [] if self.pool is None else self.pool.pids

    def results(self) -> Iterator[Rendered]:
        """What :func:`work` returns for each task, in the order they finish; a worker that dies
        before the last one ends it with :class:`WorkerDied`."""
        if self.pool is None:
            yield from map(work, self.tasks)
        else:
            yield from self.pool.results()

    def close(self, now: bool = True, wait: bool = True) -> None:
        """Stop the workers (see :meth:`WorkerPool.close`)."""
        if self.pool is not None:
            self.pool.close(now, wait)

    def join(self, timeout: float = 30.0) -> None:
        """Wait for the worker processes to have exited (after ``close(wait=False)``)."""
        if self.pool is not None:
            self.pool.join(timeout)

    def __enter__(self) -> RenderPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
