"""Write files so that a final name never holds a half-written file.

Everything goes to a temporary file in the target's folder first and is renamed over the final
name once complete (``os.replace`` is atomic on POSIX filesystems). An interrupted or failed
write leaves at most a ``.partial-*`` file, which :func:`remove_partials` clears.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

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
        raise _naming(exc, path) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o644)  # mkstemp makes it owner-only; outputs are ordinary files
        os.replace(tmp_path, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        if isinstance(exc, OSError) and exc.filename in (str(tmp_path), tmp_path):
            raise _naming(exc, path) from None
        raise


def _naming(exc: OSError, path: Path) -> OSError:
    """``exc`` about ``path``, the name the user gave, instead of a temporary file or a folder on
    the way to it (which the message then mentions)."""
    why = exc.strerror or str(exc)
    other = exc.filename
    if other is not None and str(other) != str(path) and not Path(other).name.startswith(PARTIAL_PREFIX):
        if isinstance(exc, FileExistsError) and not Path(other).is_dir():
            return NotADirectoryError(errno.ENOTDIR, f"{other} is a file, not a folder", str(path))
        why = f"{why} ({other})"
    return type(exc)(exc.errno, why, str(path))


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def remove_partials(folder: str | Path) -> int:
    """Delete leftover temporary files of interrupted writes under ``folder``; returns the count."""
    folder = Path(folder)
    if not folder.exists():
        return 0
    n = 0
    for p in folder.rglob(f"{PARTIAL_PREFIX}*"):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
            n += 1
    return n
