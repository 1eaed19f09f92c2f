"""The worker pool on plain Python workers (no Mitsuba): results, errors, a worker's death, and
workers that end with their parent however it ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.jobs.pool import WorkerDied, WorkerPool

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="forks pools of plain Python workers")


def _square(x: int) -> int:
    return x * x


def _fails_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is bad input")
    return x


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_every_task_is_done_once_by_either_start_method(method):
    with WorkerPool(_square, range(30), 2, method=method) as pool:
        assert sorted(pool.results()) == [x * x for x in range(30)]


def test_what_a_task_raises_is_raised_here_and_stops_the_workers():
    pool = WorkerPool(_fails_on_three, range(10), 2, method="fork")
    with pytest.raises(ValueError, match="three is bad input"):
        list(pool.results())
    assert all(p.exitcode is not None for p in (w.process for w in pool.workers))


def _pid_after_a_moment(_: int) -> int:
    time.sleep(0.002)
    return os.getpid()


def _big_result(_: int) -> bytes:
    return bytes(20_000_000)  # 20 MB: sending it takes a while


def _plain_pool(fn, n_tasks: int):
    """Two forked workers running ``fn`` (plain Python, no Mitsuba) on ``range(n_tasks)``: the
    pool's own loop and stopping, without a render."""
    from pipeline.jobs.pool import WorkerPool

    return WorkerPool(fn, range(n_tasks), 2, method="fork", name="render worker")


@pytest.mark.skipif(sys.platform != "linux", reason="forks a pool of plain Python workers")
def test_a_killed_workers_signal_is_named_however_the_reaping_threads_race():
    """A worker's exit status reaches the message every time: when the pool was an executor
    whose own thread reaped the workers too, "killed by signal 9" was lost in about 1 run in 25
    (once in CI), so 100 runs of the pool's loop, a worker killed in each."""
    for _ in range(100):
        pool = _plain_pool(_pid_after_a_moment, 50)
        with pytest.raises(WorkerDied, match=r"\(killed by signal 9; out of memory\?\)"):
            for k, pid in enumerate(pool.results()):
                if k == 3:
                    os.kill(pid, signal.SIGKILL)
        pool.close()


STOPPED_WHILE_SENDING = """
import sys, threading
sys.path.insert(0, sys.argv[1])
from test_pool import _big_result, _plain_pool

for _ in range(3):
    pool = _plain_pool(_big_result, 40)
    next(pool.results())  # results are flowing: the workers are sending
    pool.close()
    print("thread left" if threading.active_count() > 1 else "no thread left", flush=True)
"""


@pytest.mark.skipif(sys.platform != "linux", reason="forks a pool of plain Python workers")
def test_workers_stopped_while_sending_a_frame_leave_no_thread_behind():
    """Ctrl-C (or a failed write) stops the workers at once, often in the middle of sending a
    frame; a thread left reading the rest of it once kept the interpreter from exiting (a run
    piped into ``head`` hung for minutes). After close no thread is left, and the process exits."""
    r = subprocess.run(
        [sys.executable, "-c", STOPPED_WHILE_SENDING, str(Path(__file__).parent)],
        capture_output=True,
        text=True,
        timeout=60,
    )  # a hang fails here
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[:3] == ["no thread left"] * 3


ORPHANED = """
import sys, time
sys.path.insert(0, sys.argv[1])
if sys.argv[2] == "portable":
    sys.platform = "elsewhere"  # no PR_SET_PDEATHSIG: the lifeline pipe alone
from pipeline.jobs.pool import WorkerPool
from test_pool import _big_result, _sleeps

pool = WorkerPool(_big_result if sys.argv[3] == "sending" else _sleeps, range(10), 2, method="fork")
print(*pool.pids, flush=True)
time.sleep(1.0)  # busy rendering, or blocked sending a result nobody reads
print("ready", flush=True)
time.sleep(600)
"""


def _sleeps(_: int) -> None:
    time.sleep(600)


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("how", ["pdeathsig", "portable"])
@pytest.mark.parametrize("doing", ["working", "sending"])
def test_workers_exit_within_2_s_of_their_parents_sigkill(how, doing):
    proc = subprocess.Popen(
        [sys.executable, "-c", ORPHANED, str(Path(__file__).parent), how, doing], stdout=subprocess.PIPE, text=True
    )
    pids: list[int] = []
    try:
        pids = [int(p) for p in proc.stdout.readline().split()]
        assert len(pids) == 2 and proc.stdout.readline().strip() == "ready"
        assert all(map(_running, pids))
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 2.0
        while any(map(_running, pids)) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not any(map(_running, pids))
    finally:
        for pid in pids:
            if _running(pid):
                os.kill(pid, signal.SIGKILL)


LEFT_OPEN = """
import sys
sys.path.insert(0, sys.argv[1])
from pipeline.jobs.pool import WorkerPool
from test_pool import _sleeps

pool = WorkerPool(_sleeps, range(4), 2, method="fork")
print(*pool.pids, flush=True)
raise SystemExit(0)  # an exception took the program out before it closed the pool
"""


def test_a_pool_left_open_does_not_hold_up_the_interpreters_exit():
    """multiprocessing's exit hook sends its children SIGTERM, which workers ignore, and then waits
    for them: a SIGTERM that came as the render finished left the command hanging there."""
    r = subprocess.run(
        [sys.executable, "-c", LEFT_OPEN, str(Path(__file__).parent)], capture_output=True, text=True, timeout=60
    )  # a hang fails here
    assert r.returncode == 0, r.stderr
    pids = [int(p) for p in r.stdout.split()]
    assert len(pids) == 2 and not any(map(_running, pids))
