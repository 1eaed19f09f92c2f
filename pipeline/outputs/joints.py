"""Joint positions to files users take into their own analysis: NumPy ``.npz`` and CSV.

Layout (both formats): one point per bone, the world position of the bone's **end** (for
``root``: its position), ``root`` first and then the bones in ASF order.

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

from pipeline import atomic
from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.motion import Motion

UNITS = ("file", "m")
_RESERVED = ("bone_names", "parents", "frame_ids", "fps", "units")
FRAMES_PER_PIECE = 4096  # FK holds start, end and rotation of every bone, several times the points kept


def end_points(motion: Motion, units: str = "file") -> Iterator[tuple[int, np.ndarray]]:
    """``(first frame, (f, J, 3) bone end points)`` piece by piece, in metres (``units="m"``) or
    in the ASF's length unit: a long clip's FK never holds more than a piece at a time."""
    if units not in UNITS:
        raise InputError(f"expected units 'file' or 'm', got {units!r}")
    scale = 1.0 if units == "m" else 1.0 / motion.skeleton.unit_m
    for a in range(0, motion.n_frames, FRAMES_PER_PIECE):
        b = min(a + FRAMES_PER_PIECE, motion.n_frames)
        piece = Motion(motion.skeleton, motion.channels[a:b], motion.frame_ids[a:b], motion.fps, motion.source)
        yield a, forward_kinematics(piece).end * scale


def _units_label(motion: Motion, units: str) -> str:
    return "m" if units == "m" else f"file (1 unit = {motion.skeleton.unit_m:.9g} m)"


def write_npz(motion: Motion, path: str | Path, units: str = "file") -> Path:
    """Write the ``.npz`` layout described in the module docstring, atomically."""
    skel = motion.skeleton
    clash = [n for n in skel.bone_names if n in _RESERVED]
    if clash:
        raise InputError(f"bone name {clash[0]!r} clashes with a metadata key of the .npz layout; use .csv", path)
    arrays = {name: np.empty((motion.n_frames, 3)) for name in skel.bone_names}
    for a, pos in end_points(motion, units):
        for j, name in enumerate(skel.bone_names):
            arrays[name][a:a + len(pos)] = pos[:, j]
    arrays.update(
        bone_names=np.array(skel.bone_names),
        parents=np.asarray(skel.parents, dtype=np.int64),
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
    skel = motion.skeleton
    header = ["frame"] + [f"{name}_{axis}" for name in skel.bone_names for axis in "xyz"]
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
