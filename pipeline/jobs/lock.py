"""One run per output folder at a time.

Two runs rendering into one folder overwrite each other's frames and remove each other's
unfinished files. A run holds an exclusive ``flock`` on a lock file in its folder for as long as
it runs; the kernel lets go of it when the process ends, however it ends (``kill -9`` included),
so a stale lock never blocks a rerun. The file holds the PID of the run that has it, for the
message of the run that does not. It is opened without following links
(:func:`~pipeline.atomic.open_regular`): a lock that is a link, a pipe or a folder is refused,
never written through. Where there is no ``fcntl`` (Windows) runs are not locked.
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Iterator
from pathlib import Path

from pipeline import atomic

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

LOCK_NAME = ".mocap-run.lock"


class FolderInUse(OSError):
    """Another run holds the folder's lock."""


@contextlib.contextmanager
def run_lock(folder: Path) -> Iterator[None]:
    """Hold ``folder``'s lock while the block runs; :class:`FolderInUse` at once if another
    process holds it."""
    folder.mkdir(parents=True, exist_ok=True)
    if fcntl is None:
        yield
        return
    fd = atomic.open_regular(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise FolderInUse(errno.EBUSY, f"another run (PID {other}) is rendering into this folder: wait for it "
                                           "to finish, or choose another --out-dir or name", str(folder)) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)
