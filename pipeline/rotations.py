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

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _check_seq(seq: str) -> str:
    seq = seq.lower()
    if any(c not in _AXIS_INDEX for c in seq) or len(set(seq)) != len(seq) or len(seq) > 3:
        raise ValueError(f"expected an axis sequence of distinct letters from 'xyz', got {seq!r}")
    return seq


def sin_cos(x: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(sin x, cos x)`` from one ``tan(x / 2)`` call: ``u = tan(x / 2)``, ``sin = 2u / (1 + u^2)``,
    ``cos = (1 - u^2) / (1 + u^2)``.

    Half the transcendental work of ``np.sin`` plus ``np.cos`` (which numpy does not vectorise
    for float64), accurate to a few ulp. At ``x = pi`` the tangent is about 1.6e16, which the
    formulas handle (sin ~ 1e-16, cos = -1).
    """
    x = np.asarray(x, dtype=np.float64)
    u = np.multiply(x.reshape(-1), 0.5)  # 1-d, so that every step below can work in place
    np.tan(u, out=u)
    u2 = u * u
    inv = np.add(u2, 1.0)
    np.divide(1.0, inv, out=inv)
    # the same operations as 2u / (1 + u^2) and (1 - u^2) / (1 + u^2) (doubling is exact), with
    # three temporaries fewer: 10-13 % less time
    np.multiply(u, inv, out=u)
    u *= 2.0
    np.subtract(1.0, u2, out=u2)
    u2 *= inv
    return u.reshape(x.shape)[()], u2.reshape(x.shape)[()]  # a scalar for a scalar


def axis_quat(axis: str, angle: ArrayLike) -> NDArray[np.float64]:
    """Quaternion of a rotation by ``angle`` (radians, shape ``S``) about a world axis; ``S + (4,)``."""
    angle = np.asarray(angle, dtype=np.float64)
    q = np.zeros(angle.shape + (4,))
    half = 0.5 * angle
    q[..., _AXIS_INDEX[axis]] = np.sin(half)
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
    qx = np.stack(
        [
            0.25 * s,
            (m[..., 0, 1] + m[..., 1, 0]) / s,
            (m[..., 0, 2] + m[..., 2, 0]) / s,
            (m[..., 2, 1] - m[..., 1, 2]) / s,
        ],
        -1,
    )
    s = np.sqrt(np.maximum(cand[..., 1], 1e-300)) * 2
    qy = np.stack(
        [
            (m[..., 0, 1] + m[..., 1, 0]) / s,
            0.25 * s,
            (m[..., 1, 2] + m[..., 2, 1]) / s,
            (m[..., 0, 2] - m[..., 2, 0]) / s,
        ],
        -1,
    )
    s = np.sqrt(np.maximum(cand[..., 2], 1e-300)) * 2
    qz = np.stack(
        [
            (m[..., 0, 2] + m[..., 2, 0]) / s,
            (m[..., 1, 2] + m[..., 2, 1]) / s,
            0.25 * s,
            (m[..., 1, 0] - m[..., 0, 1]) / s,
        ],
        -1,
    )
    s = np.sqrt(np.maximum(cand[..., 3], 1e-300)) * 2
    qw = np.stack(
        [
            (m[..., 2, 1] - m[..., 1, 2]) / s,
            (m[..., 0, 2] - m[..., 2, 0]) / s,
            (m[..., 1, 0] - m[..., 0, 1]) / s,
            0.25 * s,
        ],
        -1,
    )
    q = np.choose(k[..., None], [qx, qy, qz, qw])
    q = np.where(q[..., 3:4] < 0, -q, q)
    return quat_normalize(q)


def euler_to_quat_components(angles: NDArray[np.float64], seq: str) -> NDArray[np.float64]:
    """:func:`euler_to_quat` on component-major data: ``angles`` (len(seq), ...) -> (4, ...).

    The factors each turn about one coordinate axis, so their products are written out
    sparsely (a two-axis product is four multiplications).
    """
    seq = _check_seq(seq)
    angles = np.asarray(angles, dtype=np.float64)
    lead = angles.shape[1:]
    q = np.zeros((4,) + lead)
    if not seq:
        q[3] = 1.0
        return q
    s, c = sin_cos(0.5 * angles)
    i = _AXIS_INDEX[seq[0]]
    q[i] = s[0]
    q[3] = c[0]
    if len(seq) == 1:
        return q
    k = _AXIS_INDEX[seq[1]]
    # (c_k + s_k e_k)(c_i + s_i e_i) = c_k c_i + c_k s_i e_i + s_k c_i e_k + s_k s_i (e_k x e_i)
    m = 3 - i - k
    cross = 1.0 if (k, i, m) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    q[i] = c[1] * s[0]
    q[k] = s[1] * c[0]
    q[m] = cross * s[1] * s[0]
    q[3] = c[1] * c[0]
    if len(seq) == 2:
        return q
    # (c_l + s_l e_l) q: w' = c_l w - s_l q_l, v' = c_l v + s_l w e_l + s_l (e_l x v)
    lax = _AXIS_INDEX[seq[2]]
    p, r = (lax + 1) % 3, (lax + 2) % 3  # e_l x e_p = e_r, e_l x e_r = -e_p
    out = np.empty_like(q)
    out[3] = c[2] * q[3] - s[2] * q[lax]
    out[lax] = c[2] * q[lax] + s[2] * q[3]
    out[p] = c[2] * q[p] - s[2] * q[r]
    out[r] = c[2] * q[r] + s[2] * q[p]
    return out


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
    return np.moveaxis(euler_to_quat_components(np.moveaxis(angles, -1, 0), seq), 0, -1)


def euler_to_matrix(angles: ArrayLike, seq: str) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` of :func:`euler_to_quat` ``(angles, seq)``."""
    return quat_to_matrix(euler_to_quat(angles, seq))


def _wrap_to(angle: NDArray[np.float64], reference: NDArray[np.float64]) -> NDArray[np.float64]:
    """``angle + 2*pi*k`` with the integer ``k`` that lands nearest ``reference``."""
    return angle + 2.0 * np.pi * np.round((reference - angle) / (2.0 * np.pi))


def _element(q, r: int, c: int):
    """Entry ``(r, c)`` of the rotation matrix of component-major quaternions ``q`` (4, ...)."""
    x, y, z, w = q
    if r == c:
        a, b = [(y, z), (x, z), (x, y)][r]
        return 1.0 - 2.0 * (a * a + b * b)
    v = (x, y, z)
    k = 3 - r - c
    sign = 1.0 if (r, c) in ((1, 0), (2, 1), (0, 2)) else -1.0
    return 2.0 * (v[r] * v[c] + sign * w * v[k])


def _tait_bryan(q, i: int, j: int, k: int, middle: bool = True):
    """Angles ``(a, b, c)`` with ``R = R_k(c) @ R_j(b) @ R_i(a)``, ``b`` in [-pi/2, pi/2].

    ``q`` is component-major ``(4, ...)``; returns three arrays of shape ``(...)`` (``b`` is
    ``None`` with ``middle=False``).
    """
    eps = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    m_kj, m_kk = _element(q, k, j), _element(q, k, k)
    cb = np.sqrt(m_kj * m_kj + m_kk * m_kk)  # (np.hypot is several times slower here)
    b = np.arctan2(-eps * _element(q, k, i), cb) if middle else None
    a = np.arctan2(eps * m_kj, m_kk)
    c = np.arctan2(eps * _element(q, j, i), _element(q, i, i))
    # Gimbal lock (|b| = pi/2): only a - c (or a + c) is defined; put it all in a, c = 0.
    lock = cb < 1e-8  # balances the error of either branch at about 1e-8 rad
    if np.any(lock):
        a = np.where(lock, np.arctan2(-eps * _element(q, j, k), _element(q, j, j)), a)
        c = np.where(lock, 0.0, c)
    return a, b, c


def quat_to_euler_components(
    q: NDArray[np.float64], seq: str, reference: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """:func:`quat_to_euler` on component-major data: ``q`` (4, ...) -> angles (len(seq), ...)."""
    seq = _check_seq(seq)
    q = np.asarray(q, dtype=np.float64)
    if not seq:
        return np.zeros((0,) + q.shape[1:])
    if len(seq) == 1:
        ax = _AXIS_INDEX[seq]
        ang = 2.0 * np.arctan2(q[ax], q[3])
        angles = [np.where(ang > np.pi, ang - 2 * np.pi, np.where(ang <= -np.pi, ang + 2 * np.pi, ang))]
    elif len(seq) == 2:
        i, k = _AXIS_INDEX[seq[0]], _AXIS_INDEX[seq[1]]
        a, _, c = _tait_bryan(q, i, 3 - i - k, k, middle=False)
        angles = [a, c]
    else:
        angles = list(_tait_bryan(q, *(_AXIS_INDEX[ch] for ch in seq)))
    if reference is None:
        return np.stack(angles)
    ref = [np.broadcast_to(r, angles[0].shape) for r in np.asarray(reference, dtype=np.float64)]
    first = [_wrap_to(x, r) for x, r in zip(angles, ref)]
    if len(seq) < 3:
        return np.stack(first)
    # The other solution of three axes is (a + pi, pi - b, c + pi). Its distance to the reference
    # is at least 2 pi minus ours (its a and c are half a turn from ours), so it can only be
    # nearer where ours is at least pi away: look there only.
    out = np.stack(first)
    d1 = np.abs(first[0] - ref[0]) + np.abs(first[1] - ref[1]) + np.abs(first[2] - ref[2])
    far = d1 >= np.pi
    if np.any(far):
        a, b, c = (x[far] for x in angles)
        r = [x[far] for x in ref]
        second = np.stack([_wrap_to(a + np.pi, r[0]), _wrap_to(np.pi - b, r[1]), _wrap_to(c + np.pi, r[2])])
        d2 = np.abs(second - np.stack(r)).sum(axis=0)
        keep = out[:, far]
        out[:, far] = np.where(d2 < d1[far], second, keep)
    return out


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
    q = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    ref = None if reference is None else np.moveaxis(np.asarray(reference, dtype=np.float64), -1, 0)
    return np.moveaxis(quat_to_euler_components(q, seq, ref), 0, -1)


def slerp_components(q0: NDArray[np.float64], q1: NDArray[np.float64], a: ArrayLike) -> NDArray[np.float64]:
    """:func:`slerp` on component-major quaternions ``(4, ...)``; ``a`` broadcasts to ``(...)``.

    Uses ``sin((1 - a) t) = sin t cos(a t) - cos t sin(a t)``, so the weights cost one arccos and
    one sine/cosine pair; ``cos t`` is the dot product and ``sin t = sqrt(1 - cos^2 t)``. For
    tiny ``t`` both ratios tend to the lerp weights, and ``t = 0`` (equal inputs) takes them.
    """
    a = np.asarray(a, dtype=np.float64)
    dot = np.einsum("c...,c...->...", q0, q1)
    shape = np.broadcast_shapes(a.shape, np.shape(dot))
    # the weights as arrays of one shape (one element for single quaternions), so that every
    # step below works in place: the same operations as with temporaries, in 13-15 % less time
    work = shape or (1,)
    dot = np.broadcast_to(dot, shape).reshape(work)
    cos_t = np.abs(dot)
    np.minimum(cos_t, 1.0, out=cos_t)
    sin_t = cos_t * cos_t
    np.subtract(1.0, sin_t, out=sin_t)
    np.sqrt(sin_t, out=sin_t)
    at = np.arccos(cos_t)
    np.multiply(a, at, out=at)
    zero = sin_t == 0.0
    sin_at, cos_at = sin_cos(at)
    if np.any(zero):
        w1 = np.where(zero, a, sin_at / np.where(zero, 1.0, sin_t))
    else:
        w1 = np.divide(sin_at, sin_t, out=sin_at)
    np.multiply(cos_t, w1, out=cos_t)
    w0 = np.subtract(cos_at, cos_t, out=cos_at)  # cos(a t) - cos t * w1
    np.copysign(w1, dot, out=w1)  # the shorter arc: use -q1 where q0 . q1 < 0
    out = q0 * w0.reshape(shape)
    out += q1 * w1.reshape(shape)
    return out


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
    q0 = np.moveaxis(np.asarray(q0, dtype=np.float64), -1, 0)
    q1 = np.moveaxis(np.asarray(q1, dtype=np.float64), -1, 0)
    return np.moveaxis(slerp_components(q0, q1, a), 0, -1)


def quat_angle(q0: ArrayLike, q1: ArrayLike) -> NDArray[np.float64]:
    """Angle (radians, in [0, pi]) of the rotation taking ``q0`` to ``q1``; ``(...)``.

    Computed as ``2 atan2(|v|, |w|)`` of ``q0^-1 q1``, which stays accurate for tiny angles
    (``arccos`` of a dot product loses half the digits there).
    """
    d = quat_multiply(quat_conjugate(q0), q1)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., :3], axis=-1), np.abs(d[..., 3]))


def quat_log(q: ArrayLike) -> NDArray[np.float64]:
    """Logarithm of unit quaternions: half the rotation vector, ``(..., 3)``."""
    q = np.asarray(q, dtype=np.float64)
    v = q[..., :3]
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    half = np.arctan2(n, q[..., 3:4])
    return v * np.where(n > 1e-12, half / np.where(n > 1e-12, n, 1.0), 1.0)


def quat_exp(v: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`quat_log`: unit quaternions ``(..., 4)`` from ``(..., 3)``."""
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    sinc = np.where(n > 1e-12, np.sin(n) / np.where(n > 1e-12, n, 1.0), 1.0)
    return np.concatenate([v * sinc, np.cos(n)], axis=-1)


def continuous_quats(q: ArrayLike, axis: int = 0) -> NDArray[np.float64]:
    """Flip signs along ``axis`` so each quaternion is in the hemisphere of the one before it.

    ``q`` and ``-q`` are the same rotation; interpolating splines (squad) need neighbours on the
    same side. Shape is kept.
    """
    q = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0)
    if len(q) < 2:
        return np.moveaxis(q.copy(), 0, axis)
    flips = np.sum(q[1:] * q[:-1], axis=-1) < 0
    sign = np.concatenate([np.ones((1,) + flips.shape[1:]), np.where(np.cumsum(flips, axis=0) % 2 == 1, -1.0, 1.0)])
    return np.moveaxis(q * sign[..., None], 0, axis)


def squad(q0, q1, s0, s1, a: ArrayLike) -> NDArray[np.float64]:
    """Spherical cubic (Shoemake's squad) between ``q0`` and ``q1`` with control points ``s0``, ``s1``."""
    a = np.asarray(a, dtype=np.float64)
    return slerp(slerp(q0, q1, a), slerp(s0, s1, a), 2.0 * a * (1.0 - a))


def squad_controls(q: ArrayLike, axis: int = 0) -> NDArray[np.float64]:
    """Squad control points ``s_i = q_i exp(-(log(q_i^-1 q_{i+1}) + log(q_i^-1 q_{i-1})) / 4)``.

    ``q`` must be sign-continuous along ``axis`` (see :func:`continuous_quats`); the ends use
    their own quaternion as the missing neighbour.
    """
    q = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0)
    prev = np.concatenate([q[:1], q[:-1]])
    nxt = np.concatenate([q[1:], q[-1:]])
    inv = quat_conjugate(q)
    t = quat_log(quat_multiply(inv, nxt)) + quat_log(quat_multiply(inv, prev))
    s = quat_multiply(q, quat_exp(-0.25 * t))
    return np.moveaxis(s, 0, axis)
