"""Monotone piecewise cubic Hermite interpolation (PCHIP, Fritsch & Carlson 1980; the derivative
rule of Fritsch & Butland 1984, as in MATLAB's ``pchip`` and ``scipy.interpolate.PchipInterpolator``).

The interpolant passes through every knot, is C1, and never overshoots: between two knots it stays
between their values, so a time map through increasing keys stays increasing. Written here in
numpy because importing ``scipy.interpolate`` is slow, and every command that plans a smooth
warp (``validate``, ``render``, ``--dry-run``) paid for it before it could start; the tests check
it against scipy's.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray


def pchip_slopes(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(K,)`` derivatives at the knots ``x`` (K,) strictly increasing, ``y`` (K,)."""
    h = np.diff(x)
    m = np.diff(y) / h  # secant slopes (K-1,)
    if len(x) == 2:
        return np.array([m[0], m[0]])
    d = np.zeros_like(y)
    # interior: weighted harmonic mean of the neighbouring secants, 0 where they disagree in sign
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same = (np.sign(m[:-1]) * np.sign(m[1:])) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / m[:-1] + w2 / m[1:])
    d[1:-1] = np.where(same, harmonic, 0.0)
    d[0] = _end_slope(h[0], h[1], m[0], m[1])
    d[-1] = _end_slope(h[-1], h[-2], m[-1], m[-2])
    return d


def _end_slope(h0: float, h1: float, m0: float, m1: float) -> float:
    """The one-sided three-point estimate at an end, kept shape-preserving."""
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
        return 3.0 * m0
    return float(d)


def pchip(x: ArrayLike, y: ArrayLike) -> Callable[[ArrayLike], NDArray[np.float64]]:
    """The interpolant through knots ``(x, y)`` (``x`` strictly increasing, at least 2 knots) as a
    function of any array of points inside ``[x[0], x[-1]]`` (NaN outside)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape or len(x) < 2 or np.any(np.diff(x) <= 0):
        raise ValueError("pchip needs at least 2 knots with strictly increasing x")
    d = pchip_slopes(x, y)

    def fn(u: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=np.float64)
        k = np.clip(np.searchsorted(x, u, side="right") - 1, 0, len(x) - 2)
        h = x[k + 1] - x[k]
        t = (u - x[k]) / h
        t2, t3 = t * t, t * t * t
        out = (
            (2 * t3 - 3 * t2 + 1) * y[k]
            + (t3 - 2 * t2 + t) * h * d[k]
            + (-2 * t3 + 3 * t2) * y[k + 1]
            + (t3 - t2) * h * d[k + 1]
        )
        return np.where((u >= x[0]) & (u <= x[-1]), out, np.nan)

    return fn
