"""Results of reading a file, kept while the file stays the same.

A batch or a sweep plans many clips of one take: each would parse the same motion file, hash
it and read the same scene template again. :func:`per_file` keeps the last few results of a
reader under the file's identity (real path, size, modification time) and its other arguments,
so a changed file is read again. Only for readers whose results are never modified.
"""

from __future__ import annotations

import functools
import os
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")
KEPT = 8  # results per reader: a batch's few takes and templates


def identity(path: str | Path) -> tuple:
    """What a file's content is taken to follow: its real path, size and modification time (ns)."""
    real = os.path.realpath(path)
    st = os.stat(real)
    return real, st.st_size, st.st_mtime_ns, st.st_ino


def per_file(reader: Callable[..., T]) -> Callable[..., T]:
    """``reader(path, *args)`` remembered for the last :data:`KEPT` calls with the same files
    (``path`` and every other :class:`~pathlib.Path` argument, by :func:`identity`) and
    arguments; a file that cannot be looked at is handed to the reader as it is (which says why)."""
    kept: OrderedDict[tuple, T] = OrderedDict()

    @functools.wraps(reader)
    def read(path, *args, **kwargs):
        try:
            key = (
                identity(path),
                tuple(identity(a) if isinstance(a, Path) else a for a in args),
                tuple(sorted(kwargs.items())),
            )
            hash(key)
        except (OSError, TypeError):
            return reader(path, *args, **kwargs)
        if key in kept:
            kept.move_to_end(key)
            return kept[key]
        value = reader(path, *args, **kwargs)
        kept[key] = value
        while len(kept) > KEPT:
            kept.popitem(last=False)
        return value

    read.cache_clear = kept.clear  # type: ignore[attr-defined]
    return read
