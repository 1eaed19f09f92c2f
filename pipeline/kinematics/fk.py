"""Forward kinematics for every frame at once.

Conventions (the Acclaim ones; docs/conventions.md says the same):

- A bone's ``axis ax ay az ORDER`` gives its rest frame C, composed about fixed axes in ORDER
  (``XYZ``: C = Rz(az) Ry(ay) Rx(ax)).
- Its AMC values fill its ``dof`` tokens in the order listed; the motion rotation M composes the
  rotational ones in that order about fixed axes (``rx ry rz``: M = Rz Ry Rx), absent axes being
  the identity.
- World rotation G = G_parent C M C^-1. A bone starts where its parent ends (children of the
  root at the root position) and ends at ``start + length * G direction``.
- Root: G_root = O M_root, where O is the ``orientation`` composed in the root's ``axis`` order
  and M_root composes the root's R tokens in the order its ``order`` line gives them; its
  position is ``position + (TX, TY, TZ)``.
- Translation dofs of a non-root bone (``tx ty tz``, rare) offset its start by
  ``G_parent C t``; an ``l`` dof adds to its length.

C R_a(angle) C^-1 is the rotation by that angle about C's column a, so each bone's local
rotation C M C^-1 is built directly from rotations about its own axes. The loop runs over tree
depth, never over frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from pipeline.mocap.motion import Motion
from pipeline.mocap.skeleton import Skeleton
from pipeline.rotations import (
    euler_to_quat_components,
    quat_multiply_components,
    quat_rotate_components,
    quat_to_matrix,
    sin_cos,
)

_AXES = "xyz"


@dataclass(frozen=True, eq=False)
class Poses:
    """World-space bones of every frame.

    Attributes
    ----------
    skeleton : Skeleton
    start, end : (F, J, 3) float64
        Where each bone starts and ends, world axes, metres (root: both its position).
    orientation : (F, J, 4) float64
        World rotation G of each bone as unit quaternions (x, y, z, w).
    fps : float
    frame_ids : (F,) int64
    """

    skeleton: Skeleton
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    orientation: NDArray[np.float64]
    fps: float
    frame_ids: NDArray[np.int64]

    @property
    def n_frames(self) -> int:
        return len(self.start)

    @cached_property
    def rotation(self) -> NDArray[np.float64]:
        """``(F, J, 3, 3)`` world rotation matrices G."""
        return quat_to_matrix(self.orientation)

    @property
    def root_position(self) -> NDArray[np.float64]:
        """``(F, 3)`` root trajectory, metres."""
        return self.start[:, 0]

    def __getitem__(self, frames) -> Poses:
        """The poses of some frames (an index array or a slice)."""
        sel = np.atleast_1d(np.arange(self.n_frames)[frames])
        return Poses(
            self.skeleton, self.start[sel], self.end[sel], self.orientation[sel], self.fps, self.frame_ids[sel]
        )


def compose_groups(groups, channels_t: NDArray[np.float64], axes: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(4, R, F)`` rotation channels composed as turns about ``axes[j]``'s columns.

    ``groups`` are ``(seq, bones, chans)`` as in ``Skeleton.rotation_groups``; ``R`` is the sum
    of their bone counts, in that order. ``channels_t`` is ``(C, F)`` (channels first) and
    ``axes`` ``(J, 3, 3)``. The result is component-major quaternions (x, y, z, w).
    """
    parts = []
    for seq, bones, chans in groups:
        acc = None
        for k, letter in enumerate(seq):
            sin, cos = sin_cos(0.5 * channels_t[chans[:, k]])  # (n, F) of the half angles
            u = axes[bones, :, _AXES.index(letter)]  # (n, 3)
            f = (u[:, 0, None] * sin, u[:, 1, None] * sin, u[:, 2, None] * sin, cos)
            acc = f if acc is None else quat_multiply_components(f, acc)
        parts.append(np.stack(acc))
    if not parts:
        return np.zeros((4, 0, channels_t.shape[1]))
    return np.concatenate(parts, axis=1)


def _every_bone(skeleton: Skeleton, grouped: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(4, J, F)``: ``grouped`` ``(4, R, F)`` (the bones of ``skeleton.rotation_groups``, in
    order) put at their bones, the identity at bones without rotation channels."""
    q = np.zeros((4, skeleton.n_bones, grouped.shape[2]))
    q[3] = 1.0
    if skeleton.rotation_groups:
        q[:, np.concatenate([b for _, b, _ in skeleton.rotation_groups])] = grouped
    return q


def motion_quats_components(skeleton: Skeleton, channels_t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(4, J, F)`` component-major motion rotations M from channels-first ``(C, F)`` data
    (identity where a bone has no rotation channels)."""
    parts = [euler_to_quat_components(channels_t[chans.T], seq) for seq, _, chans in skeleton.rotation_groups]
    return _every_bone(skeleton, np.concatenate(parts, axis=1) if parts else np.zeros((4, 0, channels_t.shape[1])))


def motion_quats(motion: Motion) -> NDArray[np.float64]:
    """``(F, J, 4)`` each bone's motion rotation M (root: M_root), from its rotation channels."""
    q = motion_quats_components(motion.skeleton, np.ascontiguousarray(motion.channels.T))
    return np.ascontiguousarray(q.transpose(2, 1, 0))


def forward_kinematics(motion: Motion) -> Poses:
    """World positions and rotations of every bone in every frame.

    Parameters
    ----------
    motion : Motion
        ``F`` frames on a skeleton of ``J`` bones.

    Returns
    -------
    Poses
        ``start``, ``end`` ``(F, J, 3)`` in metres and ``orientation`` ``(F, J, 4)``.
    """
    skel = motion.skeleton
    n_frames, n_bones = motion.n_frames, skel.n_bones
    ch_t = np.ascontiguousarray(motion.channels.T)  # (C, F): every array below is bone-major

    # local rotations: C M C^-1 = turns about the columns of C; the root's M about world axes
    axes = quat_to_matrix(skel.axis_quats)
    axes[0] = np.eye(3)
    loc = _every_bone(skel, compose_groups(skel.rotation_groups, ch_t, axes))
    loc[:, 0] = np.stack(quat_multiply_components(skel.axis_quats[0][:, None], loc[:, 0]))

    # bone vectors, with an ``l`` dof stretching them
    offset = np.broadcast_to(skel.rest_offsets_m.T[:, :, None], (3, n_bones, n_frames))
    lchan = skel.length_channels
    if np.any(lchan >= 0):
        length = np.broadcast_to(skel.lengths_m[:, None], (n_bones, n_frames)).copy()
        have = np.flatnonzero(lchan >= 0)
        length[have] += ch_t[lchan[have]]
        offset = skel.directions.T[:, :, None] * length[None]

    # translation dofs of non-root bones, already in world rest axes: C t
    shift = None
    tchan = skel.translation_channels
    if np.any(tchan[1:] >= 0):
        t = np.zeros((3, n_bones, n_frames))
        for j, k in zip(*np.nonzero(tchan >= 0)):
            if j > 0:
                t[k, j] = ch_t[tchan[j, k]]
        shift = np.einsum("jab,bjf->ajf", axes, t)

    g = np.empty((4, n_bones, n_frames))
    start = np.empty((3, n_bones, n_frames))
    end = np.empty((3, n_bones, n_frames))
    g[:, 0] = loc[:, 0]
    root = skel.root_position_m[:, None] + motion.root_translation_m().T
    start[:, 0] = root
    end[:, 0] = root
    for level in skel.levels:
        par = skel.parents[level]
        gp = g[:, par]
        gq = quat_multiply_components(gp, loc[:, level])
        for c in range(4):
            g[c, level] = gq[c]
        s = end[:, par]
        if shift is not None:
            s = s + np.stack(quat_rotate_components(gp, shift[:, level]))
        start[:, level] = s
        end[:, level] = s + np.stack(quat_rotate_components(gq, offset[:, level]))
    return Poses(
        skel,
        np.ascontiguousarray(start.transpose(2, 1, 0)),
        np.ascontiguousarray(end.transpose(2, 1, 0)),
        np.ascontiguousarray(g.transpose(2, 1, 0)),
        motion.fps,
        motion.frame_ids,
    )
