"""Joint positions to files users take into their own analysis: NumPy ``.npz`` and CSV.

Layout (both formats): for ASF/AMC, one point per bone, the world position of the bone's
**end** (for ``root``: its position), ``root`` first and then the bones in ASF order; for BVH,
one point per ROOT and JOINT (not End Sites), the world position of the joint's origin, named
and ordered as in the file.

- ``.npz``: one key per bone name, each a float64 array ``(F, 3)``; plus ``bone_names``
  ``(J,)`` str, ``parents`` ``(J,)`` int64 (-1 for the root), ``frame_ids`` ``(F,)`` int64
  (the AMC's own frame numbers), ``fps`` (scalar) and ``units`` (``"m"`` or the file's unit,
  e.g. ``"file (1 unit = 0.056444 m)"``).
- ``.csv``: a header row, then one row per frame: ``frame`` (the AMC frame number) and
  ``BONE_x, BONE_y, BONE_z`` for every bone.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline import atomic
from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.motion import Motion
from pipeline.mocap.skeleton import Skeleton

UNITS = ("file", "m")
_RESERVED = ("bone_names", "parents", "frame_ids", "fps", "units")
FRAMES_PER_PIECE = 4096  # FK holds start, end and rotation of every bone, several times the points kept


def joint_layout(skel: Skeleton) -> tuple[tuple[str, ...], NDArray[np.int64], NDArray[np.int64], bool]:
    """The exported points: their names, parents (-1 for the root), the bone each is on, and
    whether it is that bone's start (BVH joints) or end (ASF bones)."""
    if skel.bvh is None:
        return skel.bone_names, np.asarray(skel.parents, dtype=np.int64), np.arange(skel.n_bones), False
    b = skel.bvh
    return b.joint_names, np.asarray(b.parents, dtype=np.int64), np.asarray(b.joint_bones, dtype=np.int64), True


def end_points(motion: Motion, units: str = "file") -> Iterator[tuple[int, np.ndarray]]:
    """``(first frame, (f, N, 3) points)`` of :func:`joint_layout`, piece by piece, in metres
    (``units="m"``) or in the file's length unit: a long clip's FK never holds more than a
    piece at a time."""
    if units not in UNITS:
        raise InputError(f"expected units 'file' or 'm', got {units!r}")
    scale = 1.0 if units == "m" else 1.0 / motion.skeleton.unit_m
    _, _, bones, at_start = joint_layout(motion.skeleton)
    for a in range(0, motion.n_frames, FRAMES_PER_PIECE):
        b = min(a + FRAMES_PER_PIECE, motion.n_frames)
        piece = Motion(motion.skeleton, motion.channels[a:b], motion.frame_ids[a:b], motion.fps, motion.source)
        poses = forward_kinematics(piece)
        yield a, (poses.start if at_start else poses.end)[:, bones] * scale


def _units_label(motion: Motion, units: str) -> str:
    return "m" if units == "m" else f"file (1 unit = {motion.skeleton.unit_m:.9g} m)"


def write_npz(motion: Motion, path: str | Path, units: str = "file") -> Path:
    """Write the ``.npz`` layout described in the module docstring, atomically."""
    names, parents, _, _ = joint_layout(motion.skeleton)
    clash = [n for n in names if n in _RESERVED]
    if clash:
        raise InputError(f"bone name {clash[0]!r} clashes with a metadata key of the .npz layout; use .csv", path)
    arrays = {name: np.empty((motion.n_frames, 3)) for name in names}
    for a, pos in end_points(motion, units):
        for j, name in enumerate(names):
            arrays[name][a:a + len(pos)] = pos[:, j]
    arrays.update(
        bone_names=np.array(names),
        parents=parents,
        frame_ids=np.asarray(motion.frame_ids, dtype=np.int64),
        fps=np.float64(motion.fps),
        units=np.array(_units_label(motion, units)),
    )
    path = Path(path)
    with atomic.atomic_path(path) as tmp:
        np.savez(tmp, **arrays)
    return path


def write_csv(motion: Motion, path: str | Path, units: str = "file") -> Path:
    """Write one row per frame: ``frame, BONE_x, BONE_y, BONE_z, ...``, atomically."""
    header = ["frame"] + [f"{name}_{axis}" for name in joint_layout(motion.skeleton)[0] for axis in "xyz"]
    path = Path(path)
    with atomic.atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(header) + "\n")
        for a, pos in end_points(motion, units):
            table = np.column_stack([motion.frame_ids[a:a + len(pos)].astype(np.float64), pos.reshape(len(pos), -1)])
            np.savetxt(f, table, delimiter=",", fmt=["%d"] + ["%.9g"] * (table.shape[1] - 1))
    return path


def write_joints(motion: Motion, path: str | Path, units: str = "file") -> Path:
    """Write ``.npz`` or ``.csv`` by the file's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        return write_npz(motion, path, units)
    if suffix == ".csv":
        return write_csv(motion, path, units)
    raise InputError(f"expected an output ending in .npz or .csv, got {str(path)!r}")
