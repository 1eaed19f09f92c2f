"""Rotation helpers over numpy arrays, batched over any leading dimensions.

Conventions (the Acclaim ones, used everywhere in the package):

- Matrices act on column vectors, ``v' = R @ v``; shape ``(..., 3, 3)``.
- Quaternions are unit, scalar-last ``(x, y, z, w)`` like :mod:`scipy.spatial.transform`;
  shape ``(..., 4)``. ``q`` and ``-q`` are the same rotation.
- An axis sequence such as ``"xyz"`` lists rotations about **fixed** (world) axes in the order
  they are applied, so ``"xyz"`` means ``R = Rz @ Ry @ Rx`` and ``"xz"`` means ``R = Rz @ Rx``.
  This is how an ASF ``axis ... XYZ`` token and a bone's ``dof rx ry rz`` line compose.
- Angles are in radians.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

AXES = "xyz"
_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _check_seq(seq: str) -> str:
    seq = seq.lower()
    if any(c not in _AXIS_INDEX for c in seq) or len(set(seq)) != len(seq) or len(seq) > 3:
        raise ValueError(f"expected an axis sequence of distinct letters from 'xyz', got {seq!r}")
    return seq


def identity_quat(shape: tuple[int, ...] = ()) -> NDArray[np.float64]:
    """Identity quaternions of shape ``shape + (4,)``."""
    q = np.zeros(shape + (4,))
    q[..., 3] = 1.0
    return q


def axis_quat(axis: str, angle: ArrayLike) -> NDArray[np.float64]:
    """Quaternion of a rotation by ``angle`` (radians, shape ``S``) about a world axis; ``S + (4,)``."""
    angle = np.asarray(angle, dtype=np.float64)
    q = np.zeros(angle.shape + (4,))
    half = 0.5 * angle
    q[..., _AXIS_INDEX[axis]] = np.sin(half)
    q[..., 3] = np.cos(half)
    return q


def axis_angle_quat(axis: ArrayLike, angle: ArrayLike) -> NDArray[np.float64]:
    """Quaternions of rotations by ``angle`` (radians, ``(...)``) about unit ``axis`` ``(..., 3)``."""
    half = 0.5 * np.asarray(angle, dtype=np.float64)
    axis = np.asarray(axis, dtype=np.float64)
    s = np.sin(half)[..., None]
    q = np.empty(np.broadcast_shapes(axis.shape[:-1], half.shape) + (4,))
    q[..., :3] = s * axis
    q[..., 3] = np.cos(half)
    return q


def quat_multiply_components(p, q) -> tuple[NDArray[np.float64], ...]:
    """Hamilton product ``p * q`` on quaternions given as four component arrays.

    ``p`` and ``q`` are sequences ``(x, y, z, w)`` of broadcastable arrays; returns the same.
    This component-major form is what the batched FK uses: each component is one contiguous
    array, which numpy processes faster than interleaved ``(..., 4)`` data.
    """
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return (
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
        pw * qw - px * qx - py * qy - pz * qz,
    )


def quat_rotate_components(q, v) -> tuple[NDArray[np.float64], ...]:
    """Rotate vectors ``v = (vx, vy, vz)`` by unit quaternions ``q = (x, y, z, w)`` (component arrays)."""
    x, y, z, w = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def quat_multiply(p: ArrayLike, q: ArrayLike) -> NDArray[np.float64]:
    """Hamilton product ``p * q`` (apply ``q`` first, then ``p``); broadcasts, ``(..., 4)``."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    return np.stack(quat_multiply_components(np.moveaxis(p, -1, 0), np.moveaxis(q, -1, 0)), axis=-1)


def quat_conjugate(q: ArrayLike) -> NDArray[np.float64]:
    """Inverse of unit quaternions, ``(..., 4)``."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., :3] *= -1.0
    return out


def quat_normalize(q: ArrayLike) -> NDArray[np.float64]:
    """Scale quaternions to unit length, ``(..., 4)``."""
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_rotate(q: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Rotate vectors ``v`` ``(..., 3)`` by unit quaternions ``q`` ``(..., 4)``; broadcasts."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    return np.stack(quat_rotate_components(np.moveaxis(q, -1, 0), np.moveaxis(v, -1, 0)), axis=-1)


def quat_to_matrix(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    m[..., 0, 1] = 2.0 * (xy - wz)
    m[..., 0, 2] = 2.0 * (xz + wy)
    m[..., 1, 0] = 2.0 * (xy + wz)
    m[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    m[..., 1, 2] = 2.0 * (yz - wx)
    m[..., 2, 0] = 2.0 * (xz - wy)
    m[..., 2, 1] = 2.0 * (yz + wx)
    m[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return m


def matrix_to_quat(m: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternions ``(..., 4)`` with ``w >= 0`` of rotation matrices ``(..., 3, 3)``.

    Uses the largest of the four diagonal combinations (Shepperd's method), so it is accurate
    for every rotation, including half turns.
    """
    m = np.asarray(m, dtype=np.float64)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    cand = np.stack([1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22], -1)
    k = np.argmax(cand, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    # x largest
    s = np.sqrt(np.maximum(cand[..., 0], 1e-300)) * 2
    qx = np.stack([0.25 * s, (m[..., 0, 1] + m[..., 1, 0]) / s, (m[..., 0, 2] + m[..., 2, 0]) / s,
                   (m[..., 2, 1] - m[..., 1, 2]) / s], -1)
    s = np.sqrt(np.maximum(cand[..., 1], 1e-300)) * 2
    qy = np.stack([(m[..., 0, 1] + m[..., 1, 0]) / s, 0.25 * s, (m[..., 1, 2] + m[..., 2, 1]) / s,
                   (m[..., 0, 2] - m[..., 2, 0]) / s], -1)
    s = np.sqrt(np.maximum(cand[..., 2], 1e-300)) * 2
    qz = np.stack([(m[..., 0, 2] + m[..., 2, 0]) / s, (m[..., 1, 2] + m[..., 2, 1]) / s, 0.25 * s,
                   (m[..., 1, 0] - m[..., 0, 1]) / s], -1)
    s = np.sqrt(np.maximum(cand[..., 3], 1e-300)) * 2
    qw = np.stack([(m[..., 2, 1] - m[..., 1, 2]) / s, (m[..., 0, 2] - m[..., 2, 0]) / s,
                   (m[..., 1, 0] - m[..., 0, 1]) / s, 0.25 * s], -1)
    q = np.choose(k[..., None], [qx, qy, qz, qw])
    q = np.where(q[..., 3:4] < 0, -q, q)
    return quat_normalize(q)


def euler_to_quat(angles: ArrayLike, seq: str) -> NDArray[np.float64]:
    """Compose rotations about fixed axes applied in ``seq`` order.

    Parameters
    ----------
    angles : array_like, shape (..., len(seq))
        Radians, one column per letter of ``seq``.
    seq : str
        Zero to three distinct letters of ``"xyz"``; ``"xz"`` gives ``Rz(a[..., 1]) @ Rx(a[..., 0])``.

    Returns
    -------
    (..., 4) unit quaternions; the identity for an empty ``seq``.
    """
    seq = _check_seq(seq)
    angles = np.asarray(angles, dtype=np.float64)
    if angles.shape[-1:] != (len(seq),):
        raise ValueError(f"expected angles of shape (..., {len(seq)}) for {seq!r}, got {angles.shape}")
    if not seq:
        return identity_quat(angles.shape[:-1])
    q = axis_quat(seq[0], angles[..., 0])
    for i, axis in enumerate(seq[1:], start=1):
        q = quat_multiply(axis_quat(axis, angles[..., i]), q)
    return q


def euler_to_matrix(angles: ArrayLike, seq: str) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` of :func:`euler_to_quat` ``(angles, seq)``."""
    return quat_to_matrix(euler_to_quat(angles, seq))


def _wrap_to(angle: NDArray[np.float64], reference: NDArray[np.float64]) -> NDArray[np.float64]:
    """``angle + 2*pi*k`` with the integer ``k`` that lands nearest ``reference``."""
    return angle + 2.0 * np.pi * np.round((reference - angle) / (2.0 * np.pi))


def _tait_bryan(q: NDArray[np.float64], i: int, j: int, k: int) -> NDArray[np.float64]:
    """Angles ``(a, b, c)`` with ``R = R_k(c) @ R_j(b) @ R_i(a)``, ``b`` in [-pi/2, pi/2]."""
    m = quat_to_matrix(q)
    eps = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    sb = -eps * m[..., k, i]
    cb = np.hypot(m[..., k, j], m[..., k, k])
    b = np.arctan2(sb, cb)
    a = np.arctan2(eps * m[..., k, j], m[..., k, k])
    c = np.arctan2(eps * m[..., j, i], m[..., i, i])
    # Gimbal lock (|b| = pi/2): only a - c (or a + c) is defined; put it all in a, c = 0.
    lock = cb < 1e-8  # balances the error of either branch at about 1e-8 rad
    if np.any(lock):
        # R_j(+-pi/2) couples the outer axes: put the whole coupled angle in a, with c = 0.
        a = np.where(lock, np.arctan2(-eps * m[..., j, k], m[..., j, j]), a)
        c = np.where(lock, 0.0, c)
    return np.stack([a, b, c], axis=-1)


def quat_to_euler(q: ArrayLike, seq: str, reference: ArrayLike | None = None) -> NDArray[np.float64]:
    """Angles about fixed axes in ``seq`` order whose composition is nearest to ``q``.

    The inverse of :func:`euler_to_quat`. For three axes the result is exact. For fewer axes
    the rotation is projected onto what those axes can reach: one axis takes the twist of ``q``
    about it (exact when ``q`` is such a rotation); two axes take the outer angles of the
    three-axis decomposition with the missing axis in the middle (exact when ``q`` lies in the
    two-axis family, otherwise off by the size of the dropped middle angle).

    Parameters
    ----------
    q : array_like, shape (..., 4)
    seq : str
        As in :func:`euler_to_quat`.
    reference : array_like, shape (..., len(seq)), optional
        Angles (radians) to stay near: each angle is moved by whole turns, and for three axes the
        second of the two equivalent solutions is taken when it is nearer. Without it, angles are
        in ``(-pi, pi]`` (the middle one of three in ``[-pi/2, pi/2]``).

    Returns
    -------
    (..., len(seq)) radians.
    """
    seq = _check_seq(seq)
    q = np.asarray(q, dtype=np.float64)
    lead = q.shape[:-1]
    if not seq:
        return np.zeros(lead + (0,))
    if len(seq) == 1:
        ax = _AXIS_INDEX[seq]
        out = (2.0 * np.arctan2(q[..., ax], q[..., 3]))[..., None]
        out = np.where(out > np.pi, out - 2 * np.pi, np.where(out <= -np.pi, out + 2 * np.pi, out))
    elif len(seq) == 2:
        i, k = _AXIS_INDEX[seq[0]], _AXIS_INDEX[seq[1]]
        j = 3 - i - k
        abc = _tait_bryan(q, i, j, k)
        out = abc[..., [0, 2]]
    else:
        i, j, k = (_AXIS_INDEX[c] for c in seq)
        out = _tait_bryan(q, i, j, k)
    if reference is None:
        return out
    ref = np.broadcast_to(np.asarray(reference, dtype=np.float64), out.shape)
    first = _wrap_to(out, ref)
    if len(seq) < 3:
        return first
    alt = np.stack([out[..., 0] + np.pi, np.pi - out[..., 1], out[..., 2] + np.pi], axis=-1)
    second = _wrap_to(alt, ref)
    use_alt = np.abs(second - ref).sum(-1) < np.abs(first - ref).sum(-1)
    return np.where(use_alt[..., None], second, first)


def slerp(q0: ArrayLike, q1: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
    """Spherical linear interpolation along the shorter arc.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        Unit quaternions; ``q1`` is flipped where ``q0 . q1 < 0`` so the path never takes the
        long way round (``q`` and ``-q`` are the same rotation).
    a : array_like, broadcastable to ``(...)``
        Blend weight, 0 gives ``q0`` and 1 gives ``q1`` (sign-adjusted).

    Returns
    -------
    (..., 4) unit quaternions.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    a = np.asarray(a, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6
    safe = np.where(near, 1.0, sin_theta)
    w0 = np.where(near, 1.0 - a, np.sin((1.0 - a) * theta) / safe)
    w1 = np.where(near, a, np.sin(a * theta) / safe)
    return quat_normalize(w0 * q0 + w1 * q1)


def quat_angle(q0: ArrayLike, q1: ArrayLike) -> NDArray[np.float64]:
    """Angle (radians, in [0, pi]) of the rotation taking ``q0`` to ``q1``; ``(...)``.

    Computed as ``2 atan2(|v|, |w|)`` of ``q0^-1 q1``, which stays accurate for tiny angles
    (``arccos`` of a dot product loses half the digits there).
    """
    d = quat_multiply(quat_conjugate(q0), q1)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., :3], axis=-1), np.abs(d[..., 3]))
