"""Linear renders to display pixels: 8-bit sRGB, the way every frame, still and file is encoded."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pipeline.colors import linear_to_srgb


def to_uint8(srgb: NDArray) -> NDArray[np.uint8]:
    """sRGB floats in [0, 1] to 8 bits (round to nearest)."""
    return np.clip(np.rint(np.asarray(srgb) * 255.0), 0, 255).astype(np.uint8)


_LUT_SIZE = 1 << 16
_SRGB8_LUT = to_uint8(linear_to_srgb(np.arange(_LUT_SIZE, dtype=np.float32) / (_LUT_SIZE - 1)))
_SRGB8_LUT.setflags(write=False)


_CHUNK = 1 << 16  # values converted at a time: the temporaries stay in the CPU's cache


def linear_to_srgb8(linear: NDArray) -> NDArray[np.uint8]:
    """Linear floats to 8-bit sRGB through a 65536-entry table (a few times faster than the
    formula; equal to ``to_uint8(linear_to_srgb(x))`` to within one level at a rounding edge).

    Scale, round, clamp and look up run over 65536 values at a time in two reused buffers:
    whole-image temporaries (fresh memory every frame) cost about three times as much in the
    frame loop.
    """
    src = np.ascontiguousarray(linear, dtype=np.float32).reshape(-1)
    out = np.empty(src.shape, dtype=np.uint8)
    scaled = np.empty(min(_CHUNK, src.size), dtype=np.float32)
    index = np.empty(scaled.shape, dtype=np.uint16)
    top = np.float32(_LUT_SIZE - 1)
    for s in range(0, src.size, _CHUNK):
        e = min(src.size, s + _CHUNK)
        f, i = scaled[: e - s], index[: e - s]
        np.multiply(src[s:e], top, out=f)
        f += np.float32(0.5)
        np.clip(f, 0.0, top, out=f)  # clamping after the scale is the same as before it
        i[...] = f
        np.take(_SRGB8_LUT, i, out=out[s:e])
    return out.reshape(np.shape(linear))
