"""Resampling a motion at fractional input times, for every output frame at once.

With ``t = map(j)``, ``i0 = floor(t)``, ``i1 = min(i0 + 1, last)`` and ``a = t - i0``:

- translations (root TX TY TZ, and any bone ``tx ty tz l``) are interpolated linearly;
- every rotation (the root's and each bone's motion rotation M) is interpolated by slerp of
  unit quaternions along the shorter arc, never on Euler angles;
- the result is written back as each bone's own dof angles (the AMC layout). Three-axis and
  one-axis bones are exact. A two-axis bone can only reach rotations of its two axes, and the
  slerp between two of them may leave that family by a hair (second order in the step, about
  0.002 degrees at 120 Hz on the clips here); the nearest reachable rotation is kept. Angles stay
  on the same turn as the input (an unwrapped root at 1251 degrees stays near 1251).
- an integer ``t`` copies input frame ``t`` exactly; the last frame is reached and never read past.

``interpolation="cubic"`` uses Catmull-Rom for translations and squad for rotations instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError
from pipeline.mocap.motion import Motion
from pipeline.rotations import (
    continuous_quats,
    euler_to_quat_components,
    quat_to_euler_components,
    slerp_components,
    squad,
    squad_controls,
)
from pipeline.timewarp.timemap import TimeMap

INTERPOLATIONS = ("linear", "cubic")


def _catmull_rom(p0, p1, p2, p3, a):
    a2, a3 = a * a, a * a * a
    return 0.5 * ((2 * p1) + (-p0 + p2) * a + (2 * p0 - 5 * p1 + 4 * p2 - p3) * a2 + (-p0 + 3 * p1 - 3 * p2 + p3) * a3)


def _one_axis(theta, t0, t1, j0, j1, w, interpolation):
    """Interpolate angles about one fixed axis each -> (M', n).

    ``theta`` (N, n) is the whole series, ``t0``/``t1`` (M', n) its values at ``j0``/``j1``.
    About a fixed axis slerp is the lerp of the angle the shorter way round, and it stays on the
    turn of the earlier frame. Squad is the same construction on angles (control angles
    ``s_i = u_i - (u_{i+1} - 2 u_i + u_{i-1}) / 4`` on the unwrapped series ``u``), moved to
    the earlier frame's turn.
    """
    wc = w[:, None]
    if interpolation == "linear":
        d = t1 - t0
        return t0 + wc * (d - 2.0 * np.pi * np.round(d / (2.0 * np.pi)))
    u = np.unwrap(theta, axis=0)  # neighbours within half a turn: differences are shortest arcs
    prev = np.concatenate([u[:1], u[:-1]])
    nxt = np.concatenate([u[1:], u[-1:]])
    s = u - 0.25 * (nxt - 2.0 * u + prev)
    line = u[j0] + wc * (u[j1] - u[j0])
    ctrl = s[j0] + wc * (s[j1] - s[j0])
    out = line + 2.0 * wc * (1.0 - wc) * (ctrl - line)
    return out + 2.0 * np.pi * np.round((t0 - u[j0]) / (2.0 * np.pi))


def sample_indices(
    times: NDArray[np.float64], n_input: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """``i0, i1, a`` for each time: the two input frames around it and the blend weight."""
    i0 = np.clip(np.floor(times).astype(np.int64), 0, n_input - 1)
    i1 = np.minimum(i0 + 1, n_input - 1)
    a = np.clip(times - i0, 0.0, 1.0)
    return i0, i1, a


def resample(motion: Motion, timemap: TimeMap, interpolation: str = "linear") -> Motion:
    """The motion as ``timemap`` shows it: ``M`` frames at ``timemap.fps_out``.

    Parameters
    ----------
    motion : Motion
        ``N`` input frames; ``timemap.n_input`` must be ``N``.
    timemap : TimeMap
    interpolation : {"linear", "cubic"}

    Returns
    -------
    Motion
        On the same skeleton; frame numbers continue from the input's first one.
    """
    if interpolation not in INTERPOLATIONS:
        raise InputError(f"expected interpolation 'linear' or 'cubic', got {interpolation!r}")
    n = motion.n_frames
    if timemap.n_input != n:
        raise InputError(f"the time map is for a motion of {timemap.n_input} frames, this one has {n}")
    skel = motion.skeleton
    ch = motion.channels  # (N, C): frame rows, so gathering frames copies contiguous rows
    i0, i1, a = sample_indices(timemap.times, n)
    between = np.flatnonzero(a > 0.0)
    every = len(between) == len(a)  # the usual case: no output frame is an exact copy
    # exact copies where a == 0; every other frame is written below
    out = np.empty((len(a), skel.n_channels)) if every else ch[i0]
    j0, j1, w = i0[between], i1[between], a[between]

    def put(columns, values):
        if every:
            out[:, columns] = values
        else:
            out[np.ix_(between, columns)] = values

    if len(between):
        _interpolate(skel, ch, j0, j1, w, interpolation, put)
    first = int(motion.frame_ids[0]) if n else 1
    return Motion(skel, out, first + np.arange(len(a)), timemap.fps_out, f"{motion.source} (warped)")


def _interpolate(skel, ch: NDArray[np.float64], j0, j1, w, interpolation: str, put) -> None:
    """Every channel between input frames ``j0`` and ``j1`` at weights ``w`` (M',), handed to
    ``put(columns, (M', k) values)``."""
    n = len(ch)
    wc = w[:, None]
    rows0, rows1 = ch[j0], ch[j1]  # (M', C) the input frames on either side

    lin = np.flatnonzero(~skel.is_angle_channel)
    if len(lin):
        c0, c1 = rows0[:, lin], rows1[:, lin]
        if interpolation == "linear":
            put(lin, c0 * (1.0 - wc) + c1 * wc)
        else:
            cm, cp = ch[np.maximum(j0 - 1, 0)][:, lin], ch[np.minimum(j1 + 1, n - 1)][:, lin]
            put(lin, _catmull_rom(cm, c0, c1, cp, wc))

    single = [g for g in skel.rotation_groups if len(g[0]) == 1]
    if single:
        cols = np.concatenate([chans.ravel() for _, _, chans in single])
        put(cols, _one_axis(ch[:, cols], rows0[:, cols], rows1[:, cols], j0, j1, w, interpolation))

    multi = [g for g in skel.rotation_groups if len(g[0]) > 1]
    if multi:
        # (4, N, R) quaternions, frames first so that gathering frames copies contiguous rows
        q = np.concatenate(
            [euler_to_quat_components(np.moveaxis(ch[:, chans.T], 1, 0), seq) for seq, _, chans in multi], axis=2
        )
        if interpolation == "linear":
            qi = slerp_components(q[:, j0], q[:, j1], wc)  # (4, M', R)
        else:
            qc = continuous_quats(np.moveaxis(q, 0, -1), axis=0)  # (N, R, 4)
            s = squad_controls(qc, axis=0)
            qi = np.moveaxis(squad(qc[j0], qc[j1], s[j0], s[j1], wc), -1, 0)
        bone_at = 0
        for seq, bones, chans in multi:
            nb, k = chans.shape
            # stay on the turn of the earlier input frame's angles (unwrapped data stays unwrapped)
            ref = np.moveaxis(rows0[:, chans], -1, 0)  # (k, M', nb)
            ang = quat_to_euler_components(qi[:, :, bone_at : bone_at + nb], seq, reference=ref)
            put(chans.ravel(), np.moveaxis(ang, 0, -1).reshape(-1, nb * k))
            bone_at += nb
