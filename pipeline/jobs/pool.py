"""A pool of worker processes that never outlive the process that owns them.

``concurrent.futures.ProcessPoolExecutor`` was the pool here before, but stopping it at once,
reading why a worker died and making its workers exit with their parent each needed its private
attributes. This one is built on ``multiprocessing``'s public parts (``Process``, ``Pipe``,
``connection.wait``), so it owns every process and every pipe end it makes:

- Each worker has a duplex pipe: task numbers go out, results (or the exception a task raised)
  come back. At most ``depth`` tasks wait in a worker at a time; results come in the order they
  finish.
- A worker that ends before every result is in is noticed at once (its process sentinel is
  waited on with the pipes) and ends :meth:`WorkerPool.results` with :class:`WorkerDied`, which
  names its signal or exit status. This thread is the only one that reaps the workers, so that
  status is never lost to another.
- A worker ends with its parent, however the parent ends: on Linux the kernel sends it SIGKILL
  (``PR_SET_PDEATHSIG``); everywhere, a thread in it waits on a lifeline pipe whose only writing
  end the parent holds, and exits when that pipe closes. Blocked in a send to a parent that is
  gone, it is still ended by either.
- Workers ignore SIGINT and SIGTERM (a terminal's Ctrl-C and a service manager's stop reach the
  whole process group): the parent decides, and stops them with SIGKILL.

Forked workers (see :func:`start_method`) inherit the initializer's arguments as they are in
memory; spawned ones receive them pickled through their pipe, sent by a thread so that starting
several workers does not wait for each to import.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import weakref
from collections import deque
from collections.abc import Callable, Iterator
from multiprocessing.connection import Connection, wait

STOP = None  # the message that tells a worker to exit once its tasks are done
_BLOCKED = {signal.SIGINT, signal.SIGTERM}
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


class WorkerDied(RuntimeError):
    """A worker process ended in the middle of the run (killed, out of memory, crashed)."""


def start_method() -> str:
    """How worker processes start here: ``"fork"`` on Linux when this process has not loaded
    Dr.Jit (a fork then copies nothing that needs its threads), ``"spawn"`` otherwise (Dr.Jit's
    thread pool and LLVM state do not survive a fork, and macOS's system libraries are not
    fork-safe)."""
    if (
        sys.platform.startswith("linux")
        and "drjit" not in sys.modules
        and "fork" in multiprocessing.get_all_start_methods()
    ):
        return "fork"
    return "spawn"


def _die_with_parent(lifeline: Connection, parent: int) -> None:
    """Make this worker exit when process ``parent`` does (see the module docstring)."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # it ended before the line above took effect
        os._exit(1)

    def watch() -> None:
        with contextlib.suppress(EOFError, OSError):
            lifeline.recv_bytes()  # nothing is ever sent: this returns when the parent's end closes
        os._exit(1)

    threading.Thread(target=watch, name="lifeline", daemon=True).start()


def deaf_to_stop_signals() -> None:
    """Ignore SIGINT and SIGTERM in this worker. They are blocked as well from its start (the
    pool blocks them while it starts workers), and the threads a renderer starts inherit that
    mask: Mitsuba's own SIGINT handler, installed while it renders, would otherwise cut a render
    short and return a partial frame."""
    for s in _BLOCKED:
        signal.signal(s, signal.SIG_IGN)


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling, else a RuntimeError that says what it was."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001 - any failure to pickle
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _worker_main(
    conn: Connection,
    lifeline: Connection,
    parent: int,
    work: Callable,
    initializer: Callable | None,
    initargs: tuple | None,
    inherited: tuple[Connection, ...],
) -> None:
    """A worker: set up, then answer each task number from ``conn`` until :data:`STOP` or end of
    file. ``inherited``: the parent's pipe ends a fork copied here, closed so that only the parent
    holds them (the lifeline's writing end among them)."""
    deaf_to_stop_signals()
    for c in inherited:
        c.close()
    _die_with_parent(lifeline, parent)
    try:
        if initargs is None:  # spawned: they come through the pipe
            initargs = conn.recv()
        if initializer is not None:
            initializer(*initargs)
    except BaseException as exc:  # noqa: BLE001 - the parent raises it
        conn.send(("raised", _portable(exc)))
        return
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is STOP:
            return
        try:
            reply = ("done", work(task))
        except BaseException as exc:  # noqa: BLE001 - the parent raises it
            reply = ("raised", _portable(exc))
        conn.send(reply)


def _kill(workers: list) -> None:
    """SIGKILL and reap every worker still running."""
    for w in workers:
        if w.process.exitcode is None:
            w.process.kill()
    for w in workers:
        w.process.join(5)


class _Worker:
    """One worker process, its end of the pipe and the tasks it has been given."""

    def __init__(self, process, conn: Connection) -> None:
        self.process, self.conn = process, conn
        self.given: deque = deque()
        self.sender: threading.Thread | None = None  # spawned: sends the initializer's arguments

    def send(self, message) -> None:
        if self.sender is not None:  # the arguments go first
            self.sender.join()
            self.sender = None
        self.conn.send(message)


def exit_status(exitcode: int | None) -> str:
    """How a worker ended, for the user: ``killed by signal 9``, ``exit status 1``."""
    if exitcode is None:
        return "still running"
    return f"killed by signal {-exitcode}" if exitcode < 0 else f"exit status {exitcode}"


class WorkerPool:
    """``tasks`` handed to ``work(task)`` in ``n`` worker processes, each set up once by
    ``initializer(*initargs)``; ``work`` and ``initializer`` must be module-level functions.
    The processes start when the pool is made. :meth:`results` yields what ``work`` returned,
    in the order the tasks finish, and raises what a task raised; :meth:`close` (or leaving a
    ``with`` block) stops the workers."""

    def __init__(
        self,
        work: Callable,
        tasks,
        n: int,
        initializer: Callable | None = None,
        initargs: tuple = (),
        method: str | None = None,
        depth: int = 2,
        name: str = "worker",
    ) -> None:
        self.method = method or start_method()
        self.name = name  # what the processes are called, here and in messages
        self.todo = deque(tasks)
        self.depth = depth
        self.workers: list[_Worker] = []
        self.closed = False
        ctx = multiprocessing.get_context(self.method)
        fork = self.method == "fork"
        if fork:  # a child inherits what this process had buffered for its terminal, and would write it again
            sys.stdout.flush()
            sys.stderr.flush()
        blob = None if fork else pickle.dumps(initargs)
        lifeline_in, self._lifeline = ctx.Pipe(duplex=False)
        # at the latest when the interpreter exits: multiprocessing's own exit hook would send the
        # workers SIGTERM, which they ignore, and then wait for them for ever
        weakref.finalize(self, _kill, self.workers)
        try:
            self._start(ctx, n, lifeline_in, (work, initializer, initargs if fork else None))
            self._first_tasks(blob)
        except BaseException:  # a stop signal held back while they started comes in here too
            self.close()
            raise
        finally:
            lifeline_in.close()

    def _start(self, ctx, n: int, lifeline_in: Connection, code: tuple) -> None:
        """Start ``n`` workers running ``code`` (work, initializer, initargs or None)."""
        parent_ends: list[Connection] = [self._lifeline]
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, _BLOCKED)  # workers start, and stay, deaf to both
        try:
            for _ in range(n):
                mine, theirs = ctx.Pipe()
                inherited = tuple(parent_ends + [mine]) if self.method == "fork" else ()
                p = ctx.Process(
                    target=_worker_main,
                    args=(theirs, lifeline_in, os.getpid(), *code, inherited),
                    daemon=True,
                    name=self.name,
                )
                p.start()
                self.workers.append(_Worker(p, mine))
                theirs.close()
                parent_ends.append(mine)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)

    def _first_tasks(self, blob: bytes | None) -> None:
        """Give every worker its first ``depth`` tasks (after the pickled ``blob`` of the
        initializer's arguments, for spawned workers)."""
        for w in self.workers:
            first = [self.todo.popleft() for _ in range(min(self.depth, len(self.todo)))]
            w.given.extend(first)
            if blob is None:
                for task in first:
                    w.send(task)
            else:  # a spawned worker reads its pipe only once it has imported what it needs
                w.sender = threading.Thread(target=self._send_quietly, args=(w.conn, blob, first), daemon=True)
                w.sender.start()

    @staticmethod
    def _send_quietly(conn: Connection, blob: bytes, tasks: list) -> None:
        with contextlib.suppress(OSError):  # the worker is gone: the pool notices that itself
            conn.send_bytes(blob)
            for task in tasks:
                conn.send(task)

    def _top_up(self, w: _Worker) -> None:
        """Give ``w`` tasks until it holds ``depth`` of them."""
        while self.todo and len(w.given) < self.depth:
            task = self.todo.popleft()
            w.given.append(task)
            w.send(task)

    @property
    def pids(self) -> list[int]:
        return [w.process.pid for w in self.workers]

    def results(self) -> Iterator:
        """What ``work`` returned for each task, as each finishes."""
        while any(w.given for w in self.workers):
            busy = [w for w in self.workers if w.given]
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for w in busy:
                if w.conn in ready or (w.process.sentinel in ready and w.conn.poll()):
                    yield self._receive(w)
                elif w.process.sentinel in ready:
                    raise self._died(w)

    def _receive(self, w: _Worker):
        """The next message from ``w``: a result (``w`` gets another task), or what it raised."""
        try:
            kind, value = w.conn.recv()
        except (EOFError, OSError):  # it ended in the middle of sending
            raise self._died(w) from None
        if kind == "raised":
            self.close()
            raise value
        w.given.popleft()
        self._top_up(w)
        return value

    def _died(self, w: _Worker) -> WorkerDied:
        """Stop the pool because ``w`` ended; the error that says how."""
        w.process.join()
        why = exit_status(w.process.exitcode)
        self.close()
        return WorkerDied(f"a {self.name} process stopped unexpectedly ({why}; out of memory?)")

    def close(self, now: bool = True, wait: bool = True) -> None:
        """Stop the workers: ``now`` kills them, dropping what they were doing; otherwise each
        finishes what it was given and exits, and ``wait=False`` returns at once, leaving
        :meth:`join` to wait for them (their exit then overlaps other work)."""
        self.todo.clear()
        for w in self.workers:
            with contextlib.suppress(OSError):
                if now:
                    w.process.kill()
                elif not self.closed:
                    w.send(STOP)
        self.closed = True
        if now or wait:
            self.join()

    def join(self, timeout: float = 30.0) -> None:
        """Wait for the workers to have exited (after :meth:`close`), and let go of their pipes."""
        for w in self.workers:
            w.process.join(timeout)
            if w.process.exitcode is None:  # it did not stop when asked: it must now
                w.process.kill()
                w.process.join()
            w.conn.close()
        self._lifeline.close()  # nothing is left to end, but this makes sure

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
