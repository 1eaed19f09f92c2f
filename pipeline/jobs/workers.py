"""Rendering frames in worker processes, each building its Mitsuba scene once.

Workers are forked where that is safe (Linux, and Mitsuba not loaded in this process: the CLI's
case), so they start with the plan, numpy and the rest already in memory and have imported
Mitsuba and built their scenes ~0.5 s later; otherwise they are spawned (Dr.Jit's thread pool
and LLVM state do not survive a fork, and macOS's system libraries are not fork-safe), import
everything afresh (1.1-1.4 s before they can begin that) and get the plan through a queue.
Either way they never take Ctrl-C (the parent handles it and stops them), set the variant the
parent chose, and render the frames they are handed, sending the pixels back; the parent writes
every file. One task may be the onion-skin still instead of a frame. With one worker, the parent
itself is the worker. The processes are a ``concurrent.futures`` pool, so a worker that dies
(killed, out of memory) ends the run with :class:`WorkerDied` rather than leaving it waiting
for a frame that never comes.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from pipeline.clock import Spent, now

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing.process import BaseProcess

RENDER_KEY_ATTR = "mocap:render_key"
ONION = -1  # the task number of the onion-skin still


def carries_key(path: Path, key: str) -> bool:
    """Whether the image file at ``path`` exists and was written with render key ``key`` (so it
    can be reused: writes are atomic, a file under its final name is complete)."""
    from pipeline.outputs.images import read_metadata

    return path.is_file() and read_metadata(path, RENDER_KEY_ATTR) == key


@dataclass(frozen=True)
class FrameFiles:
    """Where frame ``j`` goes."""

    folder: Path
    exr: bool

    def png(self, j: int) -> Path:
        return self.folder / f"frame_{j:05d}.png"

    def exr_path(self, j: int) -> Path:
        return self.folder / f"frame_{j:05d}.exr"

    def done(self, j: int, key: str) -> bool:
        """Frame ``j``'s files (PNG, and EXR when wanted) are there with ``key``."""
        return carries_key(self.png(j), key) and (not self.exr or carries_key(self.exr_path(j), key))


_worker: dict = {}  # this worker process's plan, renderer and targets (set once by init)


def start_method() -> str:
    """How worker processes start here: ``"fork"`` on Linux when this process has not loaded
    Dr.Jit (a fork then copies nothing that needs its threads), ``"spawn"`` otherwise."""
    if sys.platform.startswith("linux") and "drjit" not in sys.modules \
            and "fork" in multiprocessing.get_all_start_methods():
        return "fork"
    return "spawn"


def init(plan, choice, threads: int, want_linear: bool, ignore_sigint: bool = True) -> None:
    """Set up a worker (or the parent, for one worker): variant, threads, the plan."""
    mark = now()
    if ignore_sigint:
        # ignored, and kept blocked as the parent started us: the render threads inherit the
        # mask, so the handler Mitsuba installs while it renders never sees Ctrl-C either (it
        # would wind the render down and return a partial frame)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    from pipeline.render.variant import apply_variant

    apply_variant(choice)
    import drjit as dr

    if threads:
        dr.set_thread_count(int(threads))
    _worker.update(plan=plan, renderer=None, want_linear=want_linear)
    _worker["init"] = Spent.since(mark)


def _init_from_queue(plans, choice, threads: int, want_linear: bool) -> None:
    """:func:`init` with the plan taken from ``plans`` (a queue holding one pickled copy per
    worker; spawned workers only)."""
    init(pickle.loads(plans.get()), choice, threads, want_linear)


@dataclass
class Rendered:
    """What a worker sends back for one task: the frame (or onion-skin) pixels and what its
    parts took. ``setup`` is this worker's start-up (Mitsuba's import and variant, the scene
    build), sent with its first frame only; ``busy`` is the whole task."""

    task: int
    image: NDArray[np.uint8]  # (H, W, 3) sRGB
    linear: NDArray[np.float32] | None  # (H, W, 3), only when EXR frames are wanted
    render: Spent  # in mi.render
    update: Spent  # in params.update() (for the onion skin, its scene build too)
    busy: Spent
    setup: Spent = Spent()


def work(j: int) -> Rendered:
    """Render frame ``j`` (or the onion skin for :data:`ONION`)."""
    mark = now()
    plan = _worker["plan"]
    if j == ONION:
        from pipeline.jobs.plan import camera_spec
        from pipeline.render.onion import onion_skin

        o = plan.config.outputs.onion_skin
        still = onion_skin(plan, o.poses, tuple(o.resolution), o.spp, camera_spec(plan.loaded), o.fade)
        return Rendered(ONION, still.image, None, still.render, still.update, Spent.since(mark))
    from pipeline.render.views import FrameRenderer

    setup = Spent()
    if _worker["renderer"] is None:
        _worker["renderer"] = FrameRenderer(plan)
        setup = _worker.pop("init", Spent()) + _worker["renderer"].build
    frame = _worker["renderer"].frame(int(j))
    linear = frame.linear if _worker["want_linear"] else None
    return Rendered(int(j), frame.image, linear, frame.render, frame.update, Spent.since(mark), setup)


class WorkerDied(RuntimeError):
    """A render worker process ended in the middle of the run (killed, out of memory, crashed)."""


def _terminate(processes: Iterable[BaseProcess], timeout: float = 10.0) -> None:
    """SIGTERM each of ``processes`` still running, then wait for each (``timeout`` s at most)."""
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=timeout)


def stop_pool(executor: ProcessPoolExecutor, processes: dict[int, BaseProcess]) -> None:
    """Stop ``executor`` and its worker ``processes`` (by pid) now, dropping what they were
    doing, and wait until the pool's own thread has ended too.

    A worker stopped while it sends a frame leaves that thread reading the rest of the message
    for ever (this process holds the pipe's writing end as well, so no end of file comes), and the
    interpreter waits for the thread when it exits: with every worker gone, closing that end
    gives the thread its end of file. The thread also reaps the workers, and of two threads
    waiting for one process only the first gets its exit status: read them after this.
    """
    manager = getattr(executor, "_executor_manager_thread", None)
    results = getattr(executor, "_result_queue", None)  # shutdown lets go of both
    executor.shutdown(wait=False, cancel_futures=True)  # it would wait for running tasks; we do not
    _terminate(processes.values())
    writer = getattr(results, "_writer", None)
    if writer is not None:
        writer.close()
    if manager is not None:
        manager.join(timeout=10)


def exit_statuses(processes: dict[int, BaseProcess]) -> str:
    """How stopped worker ``processes`` ended, for the user: "killed by signal 9", "exit status
    1", or "ended" if none says (ours, SIGTERM, are left out)."""
    codes = [p.exitcode for p in processes.values() if p.exitcode not in (None, 0, -signal.SIGTERM)]
    # a worker killed by a signal is the cause; another one's exit status may be the consequence
    # (the pool's pipes broke under it)
    codes = [c for c in codes if c < 0] or codes
    return "; ".join(f"killed by signal {-c}" if c < 0 else f"exit status {c}" for c in codes) or "ended"


class RenderPool:
    """``tasks`` of ``plan`` (frame numbers, or :data:`ONION`) rendered by ``n_workers``
    processes, which start when the pool is made (forked or spawned: :func:`start_method`) and
    set up while the caller does other work. With one worker (or one task) this process
    renders, lazily, as :meth:`results` is read. ``threads`` per worker defaults to the CPU
    cores shared out. A worker that dies ends :meth:`results` with :class:`WorkerDied` instead
    of a hang.
    :meth:`close` (or leaving a ``with`` block) stops the workers.
    """

    def __init__(self, plan, choice, n_workers: int, want_linear: bool, tasks: list[int],
                 threads: int | None = None) -> None:
        from concurrent.futures import ProcessPoolExecutor

        n = max(1, min(n_workers, len(tasks)))
        threads = threads or max(1, (os.cpu_count() or 1) // n)
        self.size, self.threads, self.tasks = n, threads, list(tasks)
        self.executor, self.futures, self._processes = None, [], {}
        self.start_method = "none"  # this process renders
        if n == 1:
            init(plan, choice, threads, want_linear, ignore_sigint=False)
            return
        self.start_method = start_method()
        ctx = multiprocessing.get_context(self.start_method)
        if self.start_method == "fork":
            # a child inherits the plan as it is in memory, and would write out again whatever
            # this process had buffered for its terminal
            sys.stdout.flush()
            sys.stderr.flush()
            initializer, initargs = init, (plan, choice, threads, want_linear)
        else:
            # the plan goes through a queue, not the initializer's arguments: spawn writes those
            # into a pipe that a child reads only once it has imported, so each start would block
            # this process for ~0.5 s
            plans = ctx.Queue()
            blob = pickle.dumps(plan)
            for _ in range(n):
                plans.put(blob)
            initializer, initargs = _init_from_queue, (plans, choice, threads, want_linear)
        # Ctrl-C is blocked while the workers start, and they keep it blocked (see init)
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            self.executor = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=initializer,
                                                initargs=initargs)
            self.futures = [self.executor.submit(work, t) for t in self.tasks]  # starts the processes
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        self._processes = dict(getattr(self.executor, "_processes", {}) or {})

    @property
    def in_process(self) -> bool:
        return self.executor is None

    def results(self) -> Iterator[Rendered]:
        """What :func:`work` returns for each task, in the order they finish. A dead worker ends
        it with :class:`WorkerDied` after the next result (the pool itself notices only once no
        result is waiting, which with a busy second worker can be dozens of frames later); one
        that dies once every result is in does not."""
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        if self.executor is None:
            yield from map(work, self.tasks)
            return
        try:
            left = len(self.futures)
            for f in as_completed(self.futures):
                left -= 1
                yield f.result()  # a frame that came in is kept, even if a worker has died since
                if left and any(p.exitcode is not None for p in self._processes.values()):
                    raise BrokenProcessPool
        except BrokenProcessPool:
            stop_pool(self.executor, self._processes)
            self.executor = None
            raise WorkerDied(f"a render worker process stopped unexpectedly ({exit_statuses(self._processes)}; "
                             "out of memory?)") from None

    def close(self, now: bool = True, wait: bool = True) -> None:
        """Stop the workers: ``now`` drops the frames being rendered; otherwise they finish
        what they were given (all of it, once :meth:`results` is exhausted) and exit, and
        ``wait=False`` returns at once, leaving :meth:`join` to wait for them (so their exit,
        ~0.1 s, overlaps other work)."""
        if self.executor is None:
            return
        if not now:
            self.executor.shutdown(wait=wait)
            self.executor = None
            return
        stop_pool(self.executor, self._processes)
        self.executor = None

    def join(self, timeout: float = 30.0) -> None:
        """Wait for the worker processes to have exited (after ``close(wait=False)``)."""
        if self.executor is not None:  # not closed yet: nothing to wait for
            return
        for p in self._processes.values():
            p.join(timeout=timeout)

    def __enter__(self) -> RenderPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
