"""Where a scene's background plate comes from: this process's last few, the store on disk, or
a render, strip by strip; and the checksum a frame composited on it records.

A plate is decided by :func:`plate_key` (look, film at the plate's spp, camera, floor, meshes,
how plates are made) and, for its last bits, by where it is rendered
(:func:`~pipeline.rendering.plate_store.where_made`). Scenes seen from one camera (side by side),
the next clips a process renders and, with a store, every process on this machine (the other
workers, a sweep over warps of one take, a resumed run) share one. Frames record
:attr:`Plate.checksum`, so a resumed run reuses a frame only while the plate it was made on is
the plate it would use now (:func:`stored_checksum`).
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.clock import Spent, now
from pipeline.rendering.job import RenderJob
from pipeline.rendering.plate import PLATE_SEED, PLATE_STRIPS, level_slope, plate_strips
from pipeline.rendering.plate_store import PlateStore, checksum, digest, where_made

PLATE_VERSION = 3  # (2: rendered in strips; 3: checksummed files) raise when what a plate is changes
KEPT_PLATES = 4  # per process: a few cameras' worth (each 640x360 plate is 2.8 MB)
RenderStrip = Callable[[int, tuple[int, int], int], NDArray[np.float32]]  # (scene, (y0, h), strip) -> pixels


@dataclass(frozen=True)
class Plate:
    """A scene's plate: ``image`` ``(H, W, 3)`` linear, its
    :func:`~pipeline.rendering.plate.level_slope` ``(H, W)``, and ``checksum``, which covers every
    strip's pixels."""

    image: NDArray[np.float32]
    slope: NDArray[np.float32]
    checksum: str


def plate_key(job: RenderJob, k: int) -> tuple:
    """What decides scene ``k``'s plate: its look, film (at the plate's spp: the frames' does
    not decide it), camera, floor and meshes, and how plates are made."""
    cam = job.cameras[k]
    film = dataclasses.replace(job.settings, spp=job.plate.spp)
    return (
        PLATE_VERSION,
        PLATE_SEED,
        PLATE_STRIPS,
        repr(job.look),
        film,
        cam.origin[0].tobytes(),
        cam.target[0].tobytes(),
        cam.up.tobytes(),
        cam.fov,
        job.ground,
        len(job.scenes[k]),
        job.rig.n_vertices,
    )


def plate_checksum(strip_sums: list[str]) -> str:
    """A plate's checksum from its strips' (:func:`~pipeline.rendering.plate_store.checksum`)."""
    return hashlib.sha256(",".join(strip_sums).encode()).hexdigest()[:32]


def frame_plate_checksum(plate_sums: list[str]) -> str:
    """What a frame composited on plates of these checksums (one per scene) records."""
    return hashlib.sha256(";".join(plate_sums).encode()).hexdigest()[:32]


def stored_checksum(job: RenderJob, store: PlateStore, variant: str, llvm_path: str | None) -> str | None:
    """The :func:`frame_plate_checksum` of the plates ``job``'s frames would be composited on,
    as far as the store on this machine proves them; None when a strip is not there (pruned, bad,
    or made on another machine): frames made on a plate cannot then be shown to match."""
    where, plates, whole = where_made(variant, llvm_path), [], True
    for k in range(len(job.scenes)):
        name, sums = digest(plate_key(job, k), where), []
        for i, (_, rows) in enumerate(plate_strips(job.settings.height)):
            strip = store.load(f"{name}-{i}")  # every strip, so that each bad one is removed (and said) here
            if strip is None or strip[0].shape != (rows, job.settings.width, 3):
                whole = False
            else:
                sums.append(strip[1])
        plates.append(plate_checksum(sums))
    return frame_plate_checksum(plates) if whole else None


class PlateSource:
    """Plates for the frame renderers of one process: the :data:`KEPT_PLATES` used last, then
    ``store`` (None: none kept between processes), then rendered by ``render_strip``. Counts
    the strips ``rendered`` and ``loaded`` and the time spent (``spent``)."""

    def __init__(self, store: PlateStore | None, where: str, kept: int = KEPT_PLATES) -> None:
        self.store, self.where, self.kept = store, where, kept
        self.cache: OrderedDict[tuple, Plate] = OrderedDict()
        self.spent = Spent()
        self.made = {"rendered": 0, "loaded": 0}

    def plate(self, key: tuple, height: int, width: int, render_strip: RenderStrip, k: int) -> Plate:
        """The plate of ``key`` (scene ``k`` of a ``width`` x ``height`` film), fetched once."""
        if key not in self.cache:
            mark = now()
            name = digest(key, self.where) if self.store is not None else None
            strips = self._fetch(name, height, width, render_strip, k)
            image = np.concatenate([s for s, _ in strips], axis=0)
            self.cache[key] = Plate(image, level_slope(image), plate_checksum([c for _, c in strips]))
            while len(self.cache) > self.kept:
                self.cache.popitem(last=False)
            self.spent += Spent.since(mark)
        self.cache.move_to_end(key)
        return self.cache[key]

    def _fetch(
        self, name: str | None, height: int, width: int, render_strip: RenderStrip, k: int
    ) -> list[tuple[NDArray[np.float32], str]]:
        """Every strip (:func:`plate_strips`) with its checksum: from the store where another
        process has rendered it, else rendered here. A first pass takes the strips nobody is
        rendering; a second waits for the others (or renders them, if their process died)."""
        strips = plate_strips(height)
        parts: list[tuple[NDArray[np.float32], str] | None] = [None] * len(strips)
        for wait in (False, True):
            for i, strip in enumerate(strips):
                if parts[i] is None:
                    parts[i] = self._strip(
                        name and f"{name}-{i}", (strip[1], width), wait, lambda s=strip, i=i: render_strip(k, s, i)
                    )
        return parts

    def _strip(
        self, name: str | None, shape: tuple[int, int], wait: bool, render: Callable[[], NDArray[np.float32]]
    ) -> tuple[NDArray[np.float32], str] | None:
        """A strip of ``shape`` ``(rows, width)`` kept as ``name``; None when another process is
        rendering it and ``wait`` is False."""
        if name is None:
            return self._render(render)
        part = self._stored(name, shape)
        if part is None:
            with self.store.claim(name, wait) as mine:
                if not mine:
                    return None
                part = self._stored(name, shape)  # rendered while this process waited for it
                if part is None:
                    part = self._render(render)
                    self.store.save(name, part[0])
                    return part
        self.made["loaded"] += 1
        return part

    def _stored(self, name: str, shape: tuple[int, int]) -> tuple[NDArray[np.float32], str] | None:
        part = self.store.load(name)
        return part if part is not None and part[0].shape == (*shape, 3) else None

    def _render(self, render: Callable[[], NDArray[np.float32]]) -> tuple[NDArray[np.float32], str]:
        pixels = render()
        self.made["rendered"] += 1
        return pixels, checksum(pixels)
