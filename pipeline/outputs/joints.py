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

import io
from pathlib import Path

import numpy as np

from pipeline import atomic
from pipeline.errors import InputError
from pipeline.kinematics.fk import Poses

UNITS = ("file", "m")
_RESERVED = ("bone_names", "parents", "frame_ids", "fps", "units")


def joint_positions(poses: Poses, units: str = "file") -> np.ndarray:
    """``(F, J, 3)`` bone end points in metres (``units="m"``) or in the ASF's length unit."""
    if units not in UNITS:
        raise InputError(f"expected units 'file' or 'm', got {units!r}")
    return poses.end if units == "m" else poses.end / poses.skeleton.unit_m


def _units_label(poses: Poses, units: str) -> str:
    return "m" if units == "m" else f"file (1 unit = {poses.skeleton.unit_m:.9g} m)"


def write_npz(poses: Poses, path: str | Path, units: str = "file") -> Path:
    """Write the ``.npz`` layout described in the module docstring, atomically."""
    skel = poses.skeleton
    clash = [n for n in skel.bone_names if n in _RESERVED]
    if clash:
        raise InputError(f"bone name {clash[0]!r} clashes with a metadata key of the .npz layout; use .csv", path)
    pos = joint_positions(poses, units)
    arrays = {name: np.ascontiguousarray(pos[:, j]) for j, name in enumerate(skel.bone_names)}
    arrays.update(
        bone_names=np.array(skel.bone_names),
        parents=np.asarray(skel.parents, dtype=np.int64),
        frame_ids=np.asarray(poses.frame_ids, dtype=np.int64),
        fps=np.float64(poses.fps),
        units=np.array(_units_label(poses, units)),
    )
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path = Path(path)
    atomic.write_bytes(path, buf.getvalue())
    return path


def write_csv(poses: Poses, path: str | Path, units: str = "file") -> Path:
    """Write one row per frame: ``frame, BONE_x, BONE_y, BONE_z, ...``, atomically."""
    skel = poses.skeleton
    pos = joint_positions(poses, units).reshape(poses.n_frames, -1)
    header = ["frame"] + [f"{name}_{axis}" for name in skel.bone_names for axis in "xyz"]
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    table = np.column_stack([poses.frame_ids.astype(np.float64), pos])
    np.savetxt(buf, table, delimiter=",", fmt=["%d"] + ["%.9g"] * pos.shape[1])
    path = Path(path)
    atomic.write_text(path, buf.getvalue())
    return path


def write_joints(poses: Poses, path: str | Path, units: str = "file") -> Path:
    """Write ``.npz`` or ``.csv`` by the file's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        return write_npz(poses, path, units)
    if suffix == ".csv":
        return write_csv(poses, path, units)
    raise InputError(f"expected an output ending in .npz or .csv, got {str(path)!r}")
