"""Sliding-window filters over numpy arrays: a box mean and a running order statistic.

The same results as ``scipy.ndimage.uniform_filter(mode="nearest")`` and
``percentile_filter(mode="reflect")`` (the tests check them against scipy's), written here
because importing ``scipy.ndimage`` is slow (docs/design.md), and every run paid for it before
its workers could start, for one filter in the plate's matte and one in the contacts.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

CHUNK = 4096  # windows sorted at a time: a long take's (F, size) windows would not fit in memory


def box_mean(image: NDArray[np.floating], size: int) -> NDArray[np.float64]:
    """Mean of ``image`` ``(H, W)`` over a ``size`` x ``size`` box around each pixel (``size``
    odd), edges extended by their nearest pixel; float64 running sums, so no drift."""
    r = size // 2
    padded = np.pad(np.asarray(image, dtype=np.float64), r, mode="edge")
    for axis in (0, 1):
        c = np.cumsum(padded, axis=axis)
        c = np.concatenate([np.zeros_like(c.take([0], axis=axis)), c], axis=axis)
        n = c.shape[axis]
        padded = (c.take(np.arange(size, n), axis=axis) - c.take(np.arange(0, n - size), axis=axis)) / size
    return padded


def running_percentile(values: NDArray[np.floating], percent: float, size: int) -> NDArray[np.float64]:
    """``(F,)``: at each sample, the value of rank ``int(size * percent / 100)`` (scipy's rule: an
    order statistic, not interpolated) among the ``size`` samples around it, ``size`` odd, the
    ends mirrored (``d c b a | a b c d | d c b a``)."""
    x = np.asarray(values, dtype=np.float64)
    r = size // 2
    rank = size - 1 if percent >= 100 else int(size * percent / 100.0)
    windows = sliding_window_view(_mirror(x, r), size)
    out = np.empty(len(x))
    for a in range(0, len(x), CHUNK):
        out[a : a + CHUNK] = np.partition(windows[a : a + CHUNK], rank, axis=1)[:, rank]
    return out


def _mirror(x: NDArray[np.float64], r: int) -> NDArray[np.float64]:
    """``x`` extended by ``r`` on each side by repeated mirroring (for a window longer than ``x``)."""
    period = np.concatenate([x, x[::-1]])
    idx = np.arange(-r, len(x) + r) % len(period)
    return period[idx]
