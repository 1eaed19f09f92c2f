"""What a piece of work took: wall-clock and CPU seconds, measured together.

The render job splits a run's time between Mitsuba's render calls, its scene updates and
set-up, and everything else; wall time alone would charge a render call for the moments another
process had its core, so each measurement carries both. No Mitsuba here: the job's own process
receives these from its workers and must not load it.
"""

from __future__ import annotations

import resource
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Spent:
    """What a piece of work took, in seconds: ``wall`` clock and ``cpu`` time of this process
    (all its threads: less than the wall time while other processes have its cores, more when
    a library works on several threads)."""

    wall: float = 0.0
    cpu: float = 0.0

    def __add__(self, other: Spent) -> Spent:
        return Spent(self.wall + other.wall, self.cpu + other.cpu)

    def __sub__(self, other: Spent) -> Spent:
        return Spent(self.wall - other.wall, self.cpu - other.cpu)

    @classmethod
    def since(cls, mark: tuple[float, float]) -> Spent:
        """What passed since ``mark`` (from :func:`now`)."""
        wall, cpu = now()
        return cls(wall - mark[0], cpu - mark[1])


def now() -> tuple[float, float]:
    """The wall clock and this process's CPU time, in seconds (for :meth:`Spent.since`)."""
    return time.perf_counter(), time.process_time()


def cpu_seconds() -> tuple[float, float]:
    """CPU seconds (user + system) of this process, all its threads, and of its ended child
    processes (render workers, once joined)."""

    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def timed(fn: Callable[..., T], *args, **kwargs) -> tuple[T, Spent]:
    """``fn(*args, **kwargs)`` and what it took."""
    mark = now()
    out = fn(*args, **kwargs)
    return out, Spent.since(mark)
