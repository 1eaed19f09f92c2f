"""Timing helpers for the benchmarks: interleaved repeats, medians, and the machine's load."""

from __future__ import annotations

import multiprocessing
import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pipeline.clock import cpu_seconds


@dataclass
class Result:
    """One benchmark line: our figure, the baseline's, and the target."""

    case: str
    metric: str
    ours: float
    baseline: float | None = None
    unit: str = ""
    target: str = ""
    passed: bool | None = None
    note: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def ratio(self) -> float | None:
        """ours / baseline (for rates: how many times faster)."""
        if self.baseline in (None, 0):
            return None
        return self.ours / self.baseline


def interleaved(fns: dict[str, Callable[[], object]], repeat: int, warmup: int = 1) -> dict[str, list[float]]:
    """Run each function ``repeat`` times, one of each per round, so all see the same load.

    Returns the wall-clock seconds of every run. ``warmup`` rounds run first and are dropped.
    """
    times: dict[str, list[float]] = {k: [] for k in fns}
    for r in range(warmup + repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            dt = time.perf_counter() - t0
            if r >= warmup:
                times[name].append(dt)
    return times


def median(xs: list[float]) -> float:
    return statistics.median(xs)


class CpuLoad:
    """Share of the machine's CPU time used by *other* processes while a block runs.

    Reads ``/proc/stat`` (all CPUs) and the CPU time of this process and its children (the
    render workers); 0.0 means nothing else ran.
    Returns ``None`` where ``/proc/stat`` is unavailable.
    """

    @staticmethod
    def _own() -> float:
        """CPU seconds of this process and of its finished children (render workers)."""
        return sum(cpu_seconds())

    def __enter__(self) -> CpuLoad:
        self._t0 = self._read()
        self._own0 = self._own()
        self.other = None
        return self

    def __exit__(self, *exc) -> None:
        t1 = self._read()
        if self._t0 is None or t1 is None:
            return
        busy = (t1[0] - self._t0[0]) / os.sysconf("SC_CLK_TCK")
        total = (t1[1] - self._t0[1]) / os.sysconf("SC_CLK_TCK")
        own = self._own() - self._own0
        self.other = max(0.0, busy - own) / total if total > 0 else None

    @staticmethod
    def _read() -> tuple[int, int] | None:
        try:
            with open("/proc/stat") as f:
                vals = [int(v) for v in f.readline().split()[1:]]
        except (OSError, ValueError):
            return None
        idle = vals[3] + (vals[4] if len(vals) > 4 else 0)
        return sum(vals) - idle, sum(vals)


def _spin(n: int) -> float:
    """A fixed amount of pure-Python arithmetic; its own wall seconds."""
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def parallel_ceiling(processes: int = 2, n: int = 6_000_000, rounds: int = 3) -> float:
    """How many times the work of one process ``processes`` processes get done in the same time
    on this machine (``processes`` when the CPUs are truly independent; less where they share a
    physical core or the host throttles). The yardstick for the render workers' speed-up.
    Alternating rounds, the fastest of each kind."""

    ones, boths = [], []
    with multiprocessing.get_context("spawn").Pool(processes) as pool:
        pool.map(_spin, [1000] * processes)  # the processes are up before timing
        for _ in range(rounds):
            ones.append(_spin(n))
            t0 = time.perf_counter()
            pool.map(_spin, [n] * processes, chunksize=1)
            boths.append(time.perf_counter() - t0)
    return processes * min(ones) / min(boths)
