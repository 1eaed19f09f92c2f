"""Write files so that a final name never holds a half-written file.

Everything goes to a temporary file in the target's folder first, is flushed to the disk, and is
renamed over the final name once complete (``os.replace`` is atomic on POSIX filesystems). An interrupted or failed
write leaves at most a ``.partial-*`` file, which :func:`remove_partials` clears.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from pipeline.errors import InputError

PARTIAL_PREFIX = ".partial-"


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it becomes ``path``.

    The temporary name keeps ``path``'s suffix, so writers that choose a format by extension
    (OpenImageIO, matplotlib, PyAV) work on it. On an exception it is deleted.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f"{PARTIAL_PREFIX}{path.stem}-", suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        raise naming_final(exc, path) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o644)  # mkstemp makes it owner-only; outputs are ordinary files
        _sync(tmp_path)  # on the disk before it has the final name: a power cut leaves no torn file
        os.replace(tmp_path, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        if isinstance(exc, OSError) and exc.filename in (None, str(tmp_path), tmp_path):  # a write names no file
            raise naming_final(exc, path) from None
        raise


def _sync(path: Path) -> None:
    """Flush ``path``'s data to the disk (the writer may have closed it without)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def naming_final(exc: OSError, path: Path) -> OSError:
    """``exc`` about ``path``, the name the user gave, instead of a temporary file or a folder on
    the way to it (which the message then mentions). For writers that raise outside an
    :func:`atomic_path` block (an encoder fed frame by frame)."""
    why = exc.strerror or str(exc)
    other = exc.filename
    if other is not None and str(other) != str(path) and not Path(other).name.startswith(PARTIAL_PREFIX):
        if isinstance(exc, FileExistsError) and not Path(other).is_dir():
            return NotADirectoryError(errno.ENOTDIR, f"{other} is a file, not a folder", str(path))
        why = f"{why} ({other})"
    return OSError(exc.errno, why, str(path))  # OSError picks the subclass by errno


NO_FOLLOW = getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)


def open_regular(path: str | Path, flags: int = os.O_RDONLY, mode: int = 0o644) -> int:
    """A descriptor of the regular file at ``path``, opened without following a link at its
    last step and without blocking (a named pipe or a device would hang a plain ``open``);
    anything that is not a regular file is an :class:`OSError` and is not touched. Every lock
    and cache file the tool opens goes through here, so none writes through a link."""
    try:
        fd = os.open(path, flags | NO_FOLLOW, mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OSError(errno.ELOOP, "is a symbolic link: refused", str(path)) from None
        raise
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise OSError(errno.EINVAL, "is not a regular file: refused", str(path))
    if getattr(os, "O_NONBLOCK", 0):
        os.set_blocking(fd, True)  # regular files never block; later reads need no retry loop
    return fd


def read_regular(path: str | Path, limit: int) -> bytes:
    """The bytes of the regular file at ``path`` (see :func:`open_regular`), at most ``limit``
    of them (:class:`OSError` if it holds more)."""
    fd = open_regular(path)
    try:
        size = os.fstat(fd).st_size
        if size > limit:
            raise OSError(errno.EFBIG, f"holds {size} bytes, more than {limit}", str(path))
        with os.fdopen(os.dup(fd), "rb") as f:
            return f.read(limit + 1)[:limit]
    finally:
        os.close(fd)


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def remove_partials(*folders: str | Path) -> int:
    """Delete leftover temporary files of interrupted writes (:data:`PARTIAL_PREFIX`) directly in
    each of ``folders``, not below them: only where the caller's own files go. Returns the count."""
    n = 0
    for folder in map(Path, folders):
        for p in folder.glob(f"{PARTIAL_PREFIX}*") if folder.is_dir() else ():
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                n += 1
    return n


def inside(root: str | Path, path: str | Path) -> Path:
    """``path`` with every link followed, if that lies strictly inside ``root`` (itself resolved);
    an :class:`InputError` otherwise. Every folder the tool writes or deletes in is checked so."""
    real_root, real = Path(root).resolve(), Path(path).resolve()
    if real_root not in real.parents:
        raise InputError(f"{path} is {real}, outside {root}: expected a folder inside it (a link pointing out?)")
    return real
