"""Background plates kept on disk, so that a plate is rendered once per machine, not per process.

A plate (:mod:`pipeline.rendering.plate`) takes a few seconds, and every render worker of every run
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

A stored strip proves itself before it is used (:func:`decode`): its file starts with the
SHA-256 of its pixels, which must match, and the pixels must be a finite, non-negative
``(h, w, 3)`` float32 image. A file that fails is removed with one warning and the strip is
rendered again, so a torn, corrupted or hand-made file never reaches a frame. Files are opened
only if they are regular files (no link is followed, no pipe blocks:
:func:`~pipeline.atomic.open_regular`), written atomically; the least recently used are removed
once the folder holds more than :data:`BUDGET_BYTES`. A store that cannot be written (a
read-only home) only costs the next process another plate; one that cannot be touched (a
read-only cache filled before) is still read.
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
from pipeline.rendering.variant import cache_dir

try:
    import fcntl
except ImportError:  # Windows: no claims, each process renders the strips it does not find
    fcntl = None

log = logging.getLogger(__name__)

BUDGET_BYTES = 512 * 2**20  # about 180 plates of 640x360
SUFFIX = ".plate"
OLD_SUFFIXES = (".npy",)  # plates of before the checksums: never read, pruned as any other
MAGIC = b"mocap-plate 1 sha256 "  # then 64 hex digits of the pixels' SHA-256, a newline and the .npy bytes
MAX_STRIP_BYTES = 16384 * 4096 * 12 + 4096  # a strip of the largest film (pipeline.limits) and its header
STALE_PARTIAL_S = 3600.0  # a half-written plate older than this is a killed write's
_warned: set[Path] = set()  # bad files this process has warned about (a read-only store keeps them)


def where_made(variant: str, llvm_path: str | None) -> str:
    """What decides a render's last bits besides the scene (:func:`~pipeline.machine.pixel_identity`
    of ``variant``: the CPU, Mitsuba, Dr.Jit), with the libLLVM it runs on (``llvm_path``, as the
    variant choice names it). The parent process computes it as the workers do, without Mitsuba."""
    who = pixel_identity(variant, None, package_versions()) | {"libllvm": llvm_path and os.path.realpath(llvm_path)}
    return json.dumps(who, sort_keys=True)


def digest(scene_key: tuple, where: str) -> str:
    """The file name stem of a plate decided by ``scene_key`` (a tuple with a stable ``repr``)
    made ``where`` (:func:`where_made`)."""
    return hashlib.sha256(repr((scene_key, where)).encode()).hexdigest()[:32]


def checksum(pixels: NDArray[np.float32]) -> str:
    """The SHA-256 (hex) of a strip's float32 pixels, C order: what its file states and what a
    frame made on it records."""
    return hashlib.sha256(np.ascontiguousarray(pixels, dtype=np.float32).data).hexdigest()


def encode(pixels: NDArray[np.float32]) -> bytes:
    """A strip's file: :data:`MAGIC`, the pixels' :func:`checksum`, a newline, the ``.npy``."""
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(pixels, dtype=np.float32), allow_pickle=False)
    return MAGIC + checksum(pixels).encode() + b"\n" + buf.getvalue()


def decode(data: bytes) -> tuple[NDArray[np.float32], str]:
    """A strip's pixels ``(h, w, 3)`` and checksum from its file's bytes; :class:`ValueError`
    saying what is wrong unless the header, the checksum, the shape, the type and every value
    (finite, not negative: light) hold."""
    head, sep, body = data.partition(b"\n")
    if not sep or not head.startswith(MAGIC) or len(head) != len(MAGIC) + 64:
        raise ValueError("no plate header")
    stated = head[len(MAGIC) :].decode("ascii", errors="replace")
    try:
        pixels = np.load(io.BytesIO(body), allow_pickle=False)
    except Exception as exc:  # noqa: BLE001 - numpy's header parser raises SyntaxError, TokenError, ...
        raise ValueError(f"not a .npy array ({type(exc).__name__}: {exc})") from None
    if pixels.dtype != np.float32 or pixels.ndim != 3 or pixels.shape[-1] != 3:
        raise ValueError(f"{pixels.dtype} {pixels.shape} is not an (H, W, 3) float32 image")
    if checksum(pixels) != stated:
        raise ValueError("its pixels do not match their checksum")
    if not np.isfinite(pixels).all() or (pixels < 0).any():
        raise ValueError("it holds values that are not light (NaN, infinite or negative)")
    return pixels, stated


@dataclass(frozen=True)
class PlateStore:
    """Plates in ``folder`` (default: ``plates/`` in the cache folder, see
    :func:`~pipeline.rendering.variant.cache_dir`)."""

    folder: Path
    budget: int = BUDGET_BYTES

    @classmethod
    def default(cls) -> PlateStore:
        return cls(cache_dir() / "plates")

    def path(self, name: str) -> Path:
        return self.folder / f"{name}{SUFFIX}"

    def load(self, name: str) -> tuple[NDArray[np.float32], str] | None:
        """The strip ``name`` and its checksum, or None when it is not kept or fails to prove
        itself (then its file is removed, with a warning, and the caller renders it again)."""
        path = self.path(name)
        try:
            data = atomic.read_regular(path, MAX_STRIP_BYTES)
        except FileNotFoundError:
            return None
        except OSError as exc:
            self._discard(path, exc.strerror or str(exc))
            return None
        try:
            strip = decode(data)
        except ValueError as exc:
            self._discard(path, str(exc))
            return None
        with contextlib.suppress(OSError):  # a read-only store is read all the same
            os.utime(path, follow_symlinks=False)  # recently used: pruned last
        return strip

    def _discard(self, path: Path, why: str) -> None:
        if path not in _warned:
            _warned.add(path)
            log.warning("the stored plate %s cannot be used (%s): rendering it again", path, why)
        with contextlib.suppress(OSError):
            path.unlink()  # a link itself, never what it points to

    def save(self, name: str, pixels: NDArray[np.float32]) -> None:
        """Keep ``pixels`` ``(h, w, 3)`` float32 under ``name``, then prune to the budget."""
        try:
            atomic.write_bytes(self.path(name), encode(pixels))
            self.prune()
        except OSError as exc:
            log.debug("could not keep the plate in %s: %s", self.folder, exc)

    @contextlib.contextmanager
    def claim(self, name: str, wait: bool) -> Iterator[bool]:
        """Hold the lock of ``name`` (a strip about to be rendered): yields True once held, False
        when another process holds it and ``wait`` is False (or the lock file cannot be made,
        or is not a regular file: then the caller renders it alone, as without a store)."""
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd = atomic.open_regular(self.folder / f"{name}.lock", os.O_RDWR | os.O_CREAT)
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
        for suffix in (SUFFIX, *OLD_SUFFIXES):
            for p in self.folder.glob(f"*{suffix}"):
                try:
                    st = p.lstat()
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
