"""Background plates kept on disk, so that a plate is rendered once per machine, not per process.

A plate (:mod:`pipeline.render.plate`) takes a few seconds, and every render worker of every run
would otherwise render its own: both workers of a clip, each clip of a sweep over warps of one
take (they share their framing), a resumed run, the next run after a change to the warp. The
store keeps plates under a digest of what decides their pixels: the scene's look, film, camera
and floor, and where the pixels were made (the variant, its libLLVM, Mitsuba and Dr.Jit, the
CPU; :mod:`pipeline.machine`), since another machine's kernels give other last bits and frames
must stay byte-identical to the ones this machine renders.

A plate is rendered and kept as horizontal strips, each claimed by one process through a lock
file (:meth:`PlateStore.claim`), so the workers that start a clip together share its plate's
work instead of each rendering all of it; a worker killed while it holds a claim releases it
(the kernel drops its ``flock``) and another renders that strip.

Files are ``.npy`` (float32, exact), written atomically; the least recently used are removed
once the folder holds more than :data:`BUDGET_BYTES`. A store that cannot be written (a
read-only home) only costs the next process another plate.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import logging
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline import atomic
from pipeline.machine import package_versions, pixel_identity
from pipeline.render.variant import cache_dir

try:
    import fcntl
except ImportError:  # Windows: no claims, each process renders the strips it does not find
    fcntl = None

log = logging.getLogger(__name__)

BUDGET_BYTES = 512 * 2**20  # about 180 plates of 640x360
SUFFIX = ".npy"
STALE_PARTIAL_S = 3600.0  # a half-written plate older than this is a killed write's


def where_made() -> str:
    """What decides a render's last bits besides the scene (:func:`~pipeline.machine.pixel_identity`
    of this process's variant: the CPU, Mitsuba, Dr.Jit), with the libLLVM it runs on."""
    import mitsuba as mi  # the variant is set by now (plates are rendered in render workers)

    llvm = os.environ.get("DRJIT_LIBLLVM_PATH")
    who = pixel_identity(mi.variant(), None, package_versions()) | {"libllvm": llvm and os.path.realpath(llvm)}
    return json.dumps(who, sort_keys=True)


def digest(scene_key: tuple) -> str:
    """The file name stem of a plate decided by ``scene_key`` (a tuple with a stable ``repr``)
    on this machine."""
    return hashlib.sha256(repr((scene_key, where_made())).encode()).hexdigest()[:32]


@dataclass(frozen=True)
class PlateStore:
    """Plates in ``folder`` (default: ``plates/`` in the cache folder, see
    :func:`~pipeline.render.variant.cache_dir`)."""

    folder: Path
    budget: int = BUDGET_BYTES

    @classmethod
    def default(cls) -> PlateStore:
        return cls(cache_dir() / "plates")

    def load(self, name: str) -> NDArray[np.float32] | None:
        """The plate ``name`` (a :func:`digest`), or None when it is not kept (or unreadable)."""
        path = self.folder / f"{name}{SUFFIX}"
        try:
            plate = np.load(path, allow_pickle=False)
            os.utime(path)  # recently used: pruned last
        except (OSError, ValueError) as exc:
            if path.exists():
                log.warning("ignoring the unreadable plate %s: %s", path, exc)
            return None
        if plate.dtype != np.float32 or plate.ndim != 3 or plate.shape[-1] != 3:
            log.warning("ignoring the plate %s: %s %s is not an (H, W, 3) float32 image", path, plate.dtype, plate.shape)
            return None
        return plate

    def save(self, name: str, plate: NDArray[np.float32]) -> None:
        """Keep ``plate`` ``(H, W, 3)`` float32 under ``name``, then prune to the budget."""
        buf = io.BytesIO()
        np.save(buf, np.ascontiguousarray(plate, dtype=np.float32), allow_pickle=False)
        try:
            atomic.write_bytes(self.folder / f"{name}{SUFFIX}", buf.getvalue())
            self.prune()
        except OSError as exc:
            log.debug("could not keep the plate in %s: %s", self.folder, exc)

    @contextlib.contextmanager
    def claim(self, name: str, wait: bool) -> Iterator[bool]:
        """Hold the lock of ``name`` (a strip about to be rendered): yields True once held, False
        when another process holds it and ``wait`` is False (or the lock file cannot be made:
        then the caller renders it alone, as without a store)."""
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.folder / f"{name}.lock", os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            log.debug("no lock for the plate in %s: %s", self.folder, exc)
            yield True
            return
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
                except BlockingIOError:
                    yield False
                    return
            yield True
        finally:
            os.close(fd)  # closing drops the flock

    def prune(self) -> None:
        """Remove the least recently used plates until the folder fits :attr:`budget`."""
        files, now = [], time.time()
        for p in self.folder.glob(f"*{SUFFIX}"):
            try:
                st = p.stat()
            except FileNotFoundError:  # another process pruned it
                continue
            if not p.name.startswith(atomic.PARTIAL_PREFIX):
                files.append((st.st_mtime, st.st_size, p))
            elif now - st.st_mtime > STALE_PARTIAL_S:  # a write that was killed, long ago
                p.unlink(missing_ok=True)
        total = sum(size for _, size, _ in files)
        for _, size, p in sorted(files):
            if total <= self.budget:
                break
            p.unlink(missing_ok=True)
            p.with_suffix(".lock").unlink(missing_ok=True)  # at worst two processes render it again
            total -= size
