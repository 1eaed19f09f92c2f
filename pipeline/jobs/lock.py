"""One run per output folder at a time.

Two runs rendering into one folder overwrite each other's frames and remove each other's
unfinished files. A run holds an exclusive ``flock`` on a lock file in its folder for as long as
it runs; the kernel lets go of it when the process ends, however it ends (``kill -9`` included),
so a stale lock never blocks a rerun. The file holds the PID of the run that has it, for the
message of the run that does not, and a token of that run: a :class:`Fence` lets a process
that writes for the run (a Ray task, on this machine or another that shares the folder) check
that the run still holds the lock before each write, so a task of a killed driver writes
nothing into a folder that a rerun may be using. It is opened without following links
(:func:`~pipeline.atomic.open_regular`): a lock that is a link, a pipe or a folder is refused,
never written through. Where there is no ``fcntl`` (Windows) runs are not locked.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pipeline import atomic

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

LOCK_NAME = ".mocap-run.lock"


class FolderInUse(OSError):
    """Another run holds the folder's lock."""


class DriverGone(RuntimeError):
    """The run a process writes for no longer holds its folder's lock."""


@dataclass(frozen=True)
class Fence:
    """The lock file of a run and the token it wrote there."""

    path: Path
    token: str

    def check(self) -> None:
        """:class:`DriverGone` unless the run that wrote :attr:`token` still holds the lock. Where
        the filesystem has no locks (some network mounts), a run is taken to be alive."""
        if fcntl is None:
            return
        try:
            fd = atomic.open_regular(self.path, os.O_RDONLY)
        except OSError:
            raise DriverGone(f"the run's lock {self.path} is gone: its driver has stopped") from None
        try:
            held = os.pread(fd, 128, 0).decode(errors="replace").split()
            if held[1:2] != [self.token]:
                raise DriverGone(f"another run holds {self.path} now: this one's driver has stopped")
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return  # held, by the run of this token
            except OSError as exc:
                if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                    return
                raise
            raise DriverGone(f"nobody holds {self.path}: the run's driver has stopped")
        finally:
            os.close(fd)


@contextlib.contextmanager
def run_lock(folder: Path) -> Iterator[Fence | None]:
    """Hold ``folder``'s lock while the block runs, yielding its :class:`Fence` (None without
    ``fcntl``); :class:`FolderInUse` at once if another process holds it."""
    folder.mkdir(parents=True, exist_ok=True)
    if fcntl is None:
        yield None
        return
    path = folder / LOCK_NAME
    fd = atomic.open_regular(path, os.O_RDWR | os.O_CREAT)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = (os.pread(fd, 128, 0).decode(errors="replace").split() or ["unknown"])[0]
            raise FolderInUse(
                errno.EBUSY,
                f"another run (PID {other}) is rendering into this folder: wait for it "
                "to finish, or choose another --out-dir or name",
                str(folder),
            ) from None
        token = secrets.token_hex(8)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {token}\n".encode(), 0)
        yield Fence(path, token)
    finally:
        os.close(fd)
