"""Writing a :class:`~pipeline.mocap.motion.Motion` as BVH: a warped BVH back in its own terms,
or an ASF/AMC motion converted.

- A motion read from BVH keeps its file's joints, OFFSETs, End Sites and each joint's channel
  order (:class:`~pipeline.mocap.bvh.BvhLayout`); only the frames are new.
- An ASF/AMC motion becomes one BVH joint per bone, placed at the bone's start, whose world
  rotation is the bone's: its OFFSET is the parent bone's rest vector, its rotation channels
  (``Zrotation Yrotation Xrotation``) the Euler angles of its rotation relative to its parent's,
  and a leaf bone's End Site its own rest vector. A joint whose place in its parent's frame
  changes over the clip (translation or length dofs, rare) gets position channels as well; the
  root always has them. Lengths are written in the ASF's unit.

Either way, FK of the written file equals FK of the motion to the printed precision: the round
trip is tested, not the text (Euler angles in BVH turn about each joint's own axes, in the
order listed, which is where AMC-to-BVH converters often go wrong).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline import atomic
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.bvh import BvhLayout
from pipeline.mocap.motion import Motion
from pipeline.rotations import quat_conjugate, quat_multiply, quat_rotate, quat_to_euler

NUMBER = "%.6f"
ROTATIONS = ("Zrotation", "Yrotation", "Xrotation")  # R = Rz Ry Rx: Acclaim's "rx ry rz"
POSITIONS = ("Xposition", "Yposition", "Zposition")
MOVING = 1e-9  # metres: a joint whose offset changes more than this over the clip gets position channels


def _hierarchy(layout: BvhLayout) -> list[str]:
    """The HIERARCHY lines, joints nested in file order (which is a depth-first order)."""
    lines, open_ = ["HIERARCHY"], []
    fmt = lambda v: " ".join(NUMBER % x for x in v)  # noqa: E731
    for k, name in enumerate(layout.joint_names):
        while open_ and open_[-1] != layout.parents[k]:
            lines.append("\t" * (len(open_) - 1) + "}")
            open_.pop()
        pad = "\t" * len(open_)
        lines.append(f"{pad}{'ROOT' if k == 0 else 'JOINT'} {name}")
        lines += [f"{pad}{{", f"{pad}\tOFFSET {fmt(layout.offsets[k])}"]
        lines.append(f"{pad}\tCHANNELS {len(layout.channels[k])}" + "".join(f" {c}" for c in layout.channels[k]))
        if layout.end_sites[k] is not None:
            lines += [f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {fmt(layout.end_sites[k])}", f"{pad}\t}}"]
        open_.append(k)
    while open_:
        lines.append("\t" * (len(open_) - 1) + "}")
        open_.pop()
    return lines


def format_bvh(layout: BvhLayout, values: NDArray[np.float64], fps: float) -> str:
    """BVH text of ``values`` ``(F, C)`` (file columns: degrees and file units) on ``layout``."""
    body = "\n".join(" ".join(NUMBER % v for v in row) for row in values)
    head = _hierarchy(layout) + ["MOTION", f"Frames: {len(values)}", f"Frame Time: {1.0 / fps:.9g}"]
    return "\n".join(head) + "\n" + body + "\n"


def bvh_of(motion: Motion) -> tuple[BvhLayout, NDArray[np.float64]]:
    """The layout and file columns that write ``motion`` as BVH (see the module docstring)."""
    layout = motion.skeleton.bvh
    if layout is not None:
        return layout, layout.file_values(motion.channels)
    return _from_acclaim(motion)


def _tree_order(parents: NDArray[np.int64]) -> list[int]:
    """Bones depth first from the root, children in bone order (BVH nests them so)."""
    children: dict[int, list[int]] = {}
    for b, p in enumerate(parents):
        children.setdefault(int(p), []).append(b)
    order, stack = [], [0]
    while stack:
        b = stack.pop()
        order.append(b)
        stack.extend(reversed(children.get(b, [])))
    return order


def _from_acclaim(motion: Motion) -> tuple[BvhLayout, NDArray[np.float64]]:
    """An ASF/AMC motion as BVH joints, one per bone, through FK (the rotations and positions
    each joint has in its parent's frame are what the BVH stores)."""
    skel = motion.skeleton
    poses = forward_kinematics(motion)
    order = _tree_order(skel.parents)
    at = {b: k for k, b in enumerate(order)}
    unit = skel.unit_m
    columns, layout_channels, offsets, ends = [], [], [], []
    for b in order:
        p = int(skel.parents[b])
        local_q = poses.orientation[:, b] if p < 0 else quat_multiply(quat_conjugate(poses.orientation[:, p]), poses.orientation[:, b])
        if p < 0:
            place = poses.start[:, b]
        else:
            place = quat_rotate(quat_conjugate(poses.orientation[:, p]), poses.start[:, b] - poses.start[:, p])
        rest = place[0] if p >= 0 else skel.root_position_m
        moves = p < 0 or np.ptp(place, axis=0).max() > MOVING
        turns = p < 0 or bool(skel.rotation_seqs[b])  # a bone without rotation dofs turns with its parent
        names = (POSITIONS if moves else ()) + (ROTATIONS if turns else ())
        cols = []
        if moves:
            cols.append(place / unit)
        if turns:
            xyz = np.unwrap(quat_to_euler(local_q, "xyz"), axis=0)  # R = Rz Ry Rx
            cols.append(np.degrees(xyz[:, ::-1]))  # listed Z Y X
        columns.extend(cols)
        layout_channels.append(names)
        offsets.append(rest / unit)
        leaf = not any(int(q) == b for q in skel.parents)
        ends.append(tuple(skel.rest_offsets_m[b] / unit) if leaf else None)
    values = np.concatenate(columns, axis=1) if columns else np.zeros((motion.n_frames, 0))
    names = tuple("root" if b == 0 else skel.bone_names[b] for b in order)
    parents = tuple(-1 if int(skel.parents[b]) < 0 else at[int(skel.parents[b])] for b in order)
    layout = BvhLayout(names, parents, tuple(range(len(order))), tuple(layout_channels), np.asarray(offsets),
                       tuple(ends), unit, "", np.arange(values.shape[1]), np.zeros(values.shape[1]))
    return layout, values


def write_bvh(motion: Motion, path: str | Path) -> Path:
    """Write ``motion`` as a BVH file, atomically."""
    layout, values = bvh_of(motion)
    atomic.write_text(Path(path), format_bvh(layout, values, motion.fps))
    return Path(path)
