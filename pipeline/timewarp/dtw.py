"""Dynamic time warping: the time map that best aligns a motion to a reference motion.

Pose feature: every bone's end point relative to the root, in metres (optionally turned into the
root's heading, and weighted per bone), one vector per frame. Local cost: the Euclidean distance
between a reference frame's and a motion frame's features.

Path: from (0, 0) to (M-1, N-1) (reference frame i, motion frame j) by steps (1, 1), (1, k)
and (k, 1) for k = 2 .. ``max_slope``, so the aligned motion plays between 1/max_slope and
max_slope times its own speed and never stands still or runs backwards. Weights are symmetric
(Sakoe and Chiba): a step's first cell counts twice and each further cell it crosses once, so
every path weighs the same in total and none is favoured for its shape (without this, the
diagonal wins whenever two motions differ everywhere). A Sakoe-Chiba band keeps
``|j - i (N-1)/(M-1)| <= band``.

The dynamic programme runs row by row (one numpy pass over the band per reference frame); the
time map is the path as a polyline sampled at each reference frame, so it is strictly increasing.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError
from pipeline.kinematics.fk import Poses, forward_kinematics
from pipeline.mocap.motion import Motion
from pipeline.mocap.skeleton import Skeleton
from pipeline.rotations import quat_to_matrix
from pipeline.timewarp.timemap import TimeMap

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Alignment:
    """A DTW result.

    Attributes
    ----------
    timemap : TimeMap
        Reference frame -> motion time (``n_output`` = reference frames, ``n_input`` = motion frames).
    path : (P, 2) int64
        The step end points ``(i, j)`` of the optimal path, from (0, 0) to (M-1, N-1).
    cost : float
        Mean weighted pose distance along the path, metres.
    """

    timemap: TimeMap
    path: NDArray[np.int64]
    cost: float


def pose_features(
    poses: Poses,
    weights: dict[str, float] | None = None,
    heading_invariant: bool = False,
    up_axis: int = 1,
    forward_axis: int | None = None,
) -> NDArray[np.float64]:
    """``(F, 3 J)`` root-relative bone end points in metres, one row per frame.

    Parameters
    ----------
    poses : Poses
    weights : dict, optional
        Bone name -> weight (default 1 for every bone); a bone's coordinates are scaled by the
        square root, so its squared distance counts ``weight`` times.
    heading_invariant : bool
        Turn each frame about the up axis so the root faces the same way (compares a walk to
        the same walk in another direction).
    up_axis : int
        0, 1 or 2; CMU data is Y-up (1).
    forward_axis : int, optional
        The root's local axis whose direction on the ground is its heading (default:
        :func:`heading_axis` of the skeleton). Two motions compared must use the same one.
    """
    rel = poses.end - poses.root_position[:, None]
    if heading_invariant:
        # heading: the root's local forward projected on the ground
        fwd_axis = heading_axis(poses.skeleton, up_axis) if forward_axis is None else forward_axis
        fwd = poses.rotation[:, 0, :, fwd_axis]
        a, b = [ax for ax in range(3) if ax != up_axis]
        yaw = np.arctan2(fwd[:, a], fwd[:, b])
        c, s = np.cos(-yaw), np.sin(-yaw)
        ra, rb = rel[..., a].copy(), rel[..., b].copy()
        rel = rel.copy()
        rel[..., a] = c[:, None] * ra + s[:, None] * rb
        rel[..., b] = -s[:, None] * ra + c[:, None] * rb
    if weights:
        unknown = sorted(set(weights) - set(poses.skeleton.bone_names))
        if unknown:
            raise InputError(f"unknown bone {unknown[0]!r} in DTW weights")
        w = np.array([np.sqrt(max(weights.get(n, 1.0), 0.0)) for n in poses.skeleton.bone_names])
        rel = rel * w[None, :, None]
    return rel.reshape(len(rel), -1)


def heading_axis(skeleton: Skeleton, up_axis: int) -> int:
    """The root's local axis (1: y, 2: z) that gives its heading: of the two that are not the
    figure's side (x, in the Acclaim and BioVision conventions alike), the one more horizontal in
    the rest pose. A Y-up CMU root faces +z, a Z-up BVH root +y; a copy of either turned to
    another up axis keeps its own local axes, and so its heading."""
    rest = quat_to_matrix(skeleton.axis_quats[0])  # (3, 3): its columns are the root's local axes
    return 1 if abs(rest[up_axis, 1]) < abs(rest[up_axis, 2]) else 2


def default_band(m: int, n: int, max_slope: int) -> int:
    """The starting Sakoe-Chiba radius: 10 % of the longer motion, plus the slope limit."""
    return int(np.ceil(0.1 * max(m, n))) + int(max_slope)


def band_window(rows: NDArray[np.int64], m: int, n: int, band: int) -> tuple[NDArray[np.int64], int]:
    """First motion frame ``lo`` (per reference row in ``rows``) and ``width`` of the band: the
    ``2 band + 1`` frames around the diagonal, shifted to stay inside the motion."""
    width = min(2 * band + 1, n)
    centre = np.round(np.asarray(rows) * (n - 1) / (m - 1)).astype(np.int64)
    return np.clip(centre - band, 0, n - width), width


def _band_costs(ref: NDArray, mot: NDArray, lo: NDArray[np.int64], width: int, block: int = 256) -> NDArray:
    """``(M, width)`` Euclidean distances between ``ref[i]`` and ``mot[lo[i] + w]``."""
    m = len(ref)
    out = np.empty((m, width))
    rr = np.einsum("ij,ij->i", ref, ref)
    mm = np.einsum("ij,ij->i", mot, mot)
    for b0 in range(0, m, block):
        b1 = min(b0 + block, m)
        c0, c1 = int(lo[b0]), int(lo[b1 - 1]) + width
        dot = ref[b0:b1] @ mot[c0:c1].T  # (rows, cols)
        idx = (lo[b0:b1] - c0)[:, None] + np.arange(width)
        d2 = rr[b0:b1, None] + mm[c0:c1][idx] - 2.0 * np.take_along_axis(dot, idx, axis=1)
        out[b0:b1] = np.sqrt(np.maximum(d2, 0.0))
    return out


def dtw_path(
    ref: NDArray, mot: NDArray, band: int | None = None, max_slope: int = 2
) -> tuple[NDArray[np.int64], float]:
    """The optimal path between feature sequences ``ref`` (M, D) and ``mot`` (N, D).

    Returns ``(path, mean_cost)`` with ``path`` the ``(P, 2)`` step end points. Raises
    :class:`InputError` when no path fits the band and slope limit.
    """
    m, n = len(ref), len(mot)
    s = int(max_slope)
    if s < 2:
        raise InputError(f"expected a DTW slope limit of at least 2, got {max_slope}")
    if m < 2 or n < 2:
        raise InputError(f"expected motions of at least 2 frames to align, got {m} and {n}")
    if not (n - 1 <= s * (m - 1) and m - 1 <= s * (n - 1)):
        raise InputError(
            f"cannot align {n} frames to {m} with a slope limit of {s}: the lengths differ "
            f"more than {s} times; raise the slope limit (max_slope)"
        )
    band = default_band(m, n, s) if band is None else int(band)
    if band < 1:
        raise InputError(f"expected a DTW band of at least 1 frame, got {band}")
    lo, width = band_window(np.arange(m), m, n, band)
    cost = _band_costs(ref, mot, lo, width)

    inf = np.inf
    pad = s  # columns of padding on the left so j - k never goes below index 0
    full = n + pad
    d_rows = np.full((s + 1, full), inf)  # ring of accumulated-cost rows i, i-1, ..., i-s
    c_rows = np.full((s + 1, full), inf)  # the matching local-cost rows
    choice = np.zeros((m, width), dtype=np.int8)  # 0: (1,1); k-1 >= 1: (1,k); s-1+k-1: (k,1)
    c_rows[0, pad + lo[0] : pad + lo[0] + width] = cost[0]
    d_rows[0, pad] = cost[0, 0] if lo[0] == 0 else inf
    for i in range(1, m):
        d_rows = np.roll(d_rows, 1, axis=0)
        c_rows = np.roll(c_rows, 1, axis=0)
        d_rows[0] = inf
        c_rows[0] = inf
        a, b = pad + lo[i], pad + lo[i] + width
        c_rows[0, a:b] = cost[i]
        c = cost[i]
        best = d_rows[1, a - 1 : b - 1] + 2.0 * c  # (1, 1)
        pick = np.zeros(width, dtype=np.int8)
        cum = np.concatenate([[0.0], np.cumsum(c)])  # along the band of row i
        for k in range(2, s + 1):
            # (1, k): from (i-1, j-k) diagonally to (i, j-k+1) (weight 2), then along row i to j
            run = np.full(width, inf)
            run[k - 1 :] = 2.0 * c[: width + 1 - k] + (cum[k:] - cum[1 : width + 2 - k])
            cand = d_rows[1, a - k : b - k] + run
            better = cand < best
            best = np.where(better, cand, best)
            pick[better] = k - 1
            if k <= i:
                # (k, 1): from (i-k, j-1) diagonally to (i-k+1, j) (weight 2), then up column j to i
                col = c_rows[: k - 1, a:b].sum(axis=0) + 2.0 * c_rows[k - 1, a:b]
                cand = d_rows[k, a - 1 : b - 1] + col
                better = cand < best
                best = np.where(better, cand, best)
                pick[better] = s - 1 + k - 1
        d_rows[0, a:b] = best
        choice[i] = pick
    total = d_rows[0, pad + n - 1]
    if not np.isfinite(total) or n - 1 < lo[-1] or n - 1 >= lo[-1] + width:
        raise InputError(f"no alignment fits a band of {band} frames with slope limit {s}; widen the band")

    # backtrack from (m-1, n-1)
    path = [(m - 1, n - 1)]
    i, j = m - 1, n - 1
    while (i, j) != (0, 0):
        k = int(choice[i, j - lo[i]])
        if k == 0:
            i, j = i - 1, j - 1
        elif k < s:
            i, j = i - 1, j - (k + 1)
        else:
            i, j = i - (k - s + 2), j - 1
        if i < 0 or j < 0:
            raise AssertionError("DTW backtrack left the grid")  # a bug
        path.append((i, j))
    path = np.array(path[::-1], dtype=np.int64)
    return path, float(total) / (m + n - 1)  # every path weighs (m - 1) + (n - 1) + 1 cells


def touches_band(path: NDArray[np.int64], m: int, n: int, band: int) -> bool:
    """Whether the path runs along the edge of its band (a wider band might find a better one)."""
    lo, width = band_window(path[:, 0], m, n, band)
    if width >= n:
        return False
    return bool(np.any((path[:, 1] == lo) & (lo > 0)) or np.any((path[:, 1] == lo + width - 1) & (lo + width < n)))


def align(
    motion: Motion,
    reference: Motion,
    band: int | None = None,
    max_slope: int = 2,
    weights: dict[str, float] | None = None,
    heading_invariant: bool = False,
    up_axis: int = 1,
) -> Alignment:
    """The time map that plays ``motion`` in step with ``reference``.

    Output frame ``i`` of the map is reference frame ``i``; its time is where in ``motion`` the
    same moment is. Resampling ``motion`` with it gives a motion of ``reference.n_frames`` frames
    at the reference's frame rate that matches it pose for pose.

    Parameters
    ----------
    motion, reference : Motion
        Both must name the same bones (usually: the same skeleton).
    band : int, optional
        Sakoe-Chiba radius in frames. By default it starts at 10 % of the longer motion (plus
        the slope limit) and doubles while the best path runs along its edge.
    max_slope : int
        Largest local speed ratio either way (2 means half to double speed).
    weights : dict, optional
        Per-bone weights of the pose feature.
    heading_invariant : bool
        Compare poses in the root's heading frame.
    up_axis : int
        The motions' up axis, 1 (Y) or 2 (Z): the heading is a turn about it.
    """
    if set(motion.skeleton.bone_names) != set(reference.skeleton.bone_names):
        raise InputError("cannot align motions whose skeletons name different bones")
    order = [motion.skeleton.index[n] for n in reference.skeleton.bone_names]
    mot_poses = forward_kinematics(motion)
    ref_poses = forward_kinematics(reference)
    forward = heading_axis(reference.skeleton, up_axis)
    f_ref = pose_features(ref_poses, weights, heading_invariant, up_axis, forward)
    f_mot = (
        pose_features(mot_poses, weights, heading_invariant, up_axis, forward)
        .reshape(motion.n_frames, -1, 3)[:, order]
        .reshape(motion.n_frames, -1)
    )
    m, n = len(f_ref), len(f_mot)
    if band is not None:
        path, mean_cost = dtw_path(f_ref, f_mot, band, max_slope)
        if touches_band(path, m, n, band):
            log.warning("the DTW path runs along the edge of its %d-frame band; a wider band may align better", band)
    else:
        # automatic band: start at 10 % and double while the path presses against its edge
        band = default_band(m, n, max_slope)
        while True:
            path, mean_cost = dtw_path(f_ref, f_mot, band, max_slope)
            if not touches_band(path, m, n, band) or 2 * band + 1 >= n:
                break
            band *= 2
    times = np.interp(np.arange(reference.n_frames), path[:, 0], path[:, 1]).astype(np.float64)
    tm = TimeMap(times, motion.n_frames, motion.fps, reference.fps, np.zeros((0, 2)), "dtw")
    return Alignment(tm, path, mean_cost)
