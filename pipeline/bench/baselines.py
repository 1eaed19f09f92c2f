"""Straightforward implementations that the benchmarks measure ours against.

They are written the way a first version usually is: the AMC read line by line and value by
value in Python, forward kinematics frame by frame with 3x3 matrices. They follow the same
conventions, so the tests also use them as an independent check of the vectorised code.
"""

from __future__ import annotations

import numpy as np

from pipeline.mocap import bvh
from pipeline.mocap.amc import KNOWN_KEYWORDS, three_dof_layouts
from pipeline.mocap.motion import Motion
from pipeline.mocap.skeleton import Skeleton
from pipeline.mocap.text import decode, split_lines
from pipeline.rotations import euler_to_matrix


def parse_amc_per_line(data: bytes, skeleton: Skeleton, fps: float = 120.0) -> Motion:
    """Read an AMC one line and one value at a time (no validation beyond what it needs)."""
    lines = split_lines(decode(data)[0])
    keywords = []
    i = 0
    while i < len(lines) and (not lines[i].strip() or lines[i].lstrip()[:1] in ("#", ":")):
        s = lines[i].strip()
        if s.startswith(":"):
            keywords.append(s.split()[0].upper())
        i += 1
    file_skel = skeleton
    columns = None
    if ":FORCE-ALL-JOINTS-BE-3DOF" in keywords:
        file_skel, skeleton, columns = three_dof_layouts(skeleton, "")
    degrees = ":DEGREES" in keywords or (":RADIANS" not in keywords and skeleton.angle_unit == "deg")
    frames: list[np.ndarray] = []
    ids: list[int] = []
    current = None
    for line in lines[i:]:
        tokens = line.split()
        if not tokens or tokens[0].startswith("#") or tokens[0] in KNOWN_KEYWORDS:
            continue
        if len(tokens) == 1 and tokens[0].lstrip("+-").isdigit():
            current = frames[-1].copy() if frames else np.zeros(file_skel.n_channels)
            frames.append(current)
            ids.append(int(tokens[0]))
            continue
        j = file_skel.index[tokens[0]]
        sl = file_skel.channel_slice(j)
        for k, tok in enumerate(tokens[1 : 1 + (sl.stop - sl.start)]):
            current[sl.start + k] = float(tok)
    channels = np.array(frames).reshape(len(frames), file_skel.n_channels)
    if columns is not None:
        reordered = np.empty_like(channels)
        reordered[:, columns] = channels
        channels = reordered
    scale = np.where(skeleton.is_angle_channel, np.pi / 180.0 if degrees else 1.0, skeleton.unit_m)
    return Motion(skeleton, channels * scale, np.array(ids, dtype=np.int64), fps)


def fk_per_frame(motion: Motion, frames: np.ndarray | None = None) -> np.ndarray:
    """Bone end points ``(F, J, 3)``, one frame and one bone at a time with matrices."""
    skel = motion.skeleton
    frames = np.arange(motion.n_frames) if frames is None else np.asarray(frames)
    axis = [euler_to_matrix(a, s) for a, s in zip(skel.axis_angles, skel.axis_orders)]
    order = skel.topological_order
    out = np.zeros((len(frames), skel.n_bones, 3))
    trans = motion.root_translation_m()
    for n, f in enumerate(frames):
        row = motion.channels[f]
        g = [np.eye(3)] * skel.n_bones
        end = [np.zeros(3)] * skel.n_bones
        for j in order:
            seq = skel.rotation_seqs[j]
            m = euler_to_matrix(row[skel.rotation_channels[j]], seq) if seq else np.eye(3)
            if j == 0:
                g[0] = axis[0] @ m
                end[0] = skel.root_position_m + trans[f]
                continue
            p = skel.parents[j]
            g[j] = g[p] @ axis[j] @ m @ axis[j].T
            end[j] = end[p] + g[j] @ skel.rest_offsets_m[j]
        out[n] = np.array(end)
    return out


def parse_bvh_per_line(data: bytes) -> np.ndarray:
    """``(F, C)`` channel values of a BVH file read a line at a time with ``float()``: the
    straightforward reader the bulk parser is compared with (the hierarchy is shared)."""
    lines = data.splitlines()
    motion_at = next(i for i, line in enumerate(lines) if line.strip() == b"MOTION")
    joints = bvh.hierarchy(lines[:motion_at], "<bench>")
    n_frames, _, first = bvh.motion_header(lines, motion_at + 1, "<bench>")
    rows = [[float(w) for w in line.split()] for line in lines[first:] if line.strip()]
    values = np.array(rows, dtype=np.float64)
    if values.shape != (n_frames, sum(len(j.channels) for j in joints)):
        raise ValueError("frame lines do not match the hierarchy")
    return values
