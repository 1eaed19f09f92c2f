"""Colours: the sRGB transfer function and the colour values configs and scene templates accept.

The renderer works in linear RGB; 8-bit files and colour pickers speak sRGB. A colour in a config
or template is ``'#rrggbb'`` (sRGB, as a colour picker gives it), three linear numbers in
[0, 1], or one number for a grey.
"""

from __future__ import annotations

import re

import numpy as np
from numpy.typing import NDArray

RGB = tuple[float, float, float]

_HEX = re.compile(r"#?([0-9a-fA-F]{6})")
_EXPECTED = "expected a colour as '#rrggbb', three numbers in [0, 1] or one grey level in [0, 1]"


def linear_to_srgb(linear: NDArray) -> NDArray[np.float32]:
    """The sRGB transfer function (IEC 61966-2-1), clipped to [0, 1]."""
    x = np.clip(np.asarray(linear, dtype=np.float32), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055).astype(np.float32)


def srgb_to_linear(srgb: NDArray) -> NDArray[np.float32]:
    """The inverse of :func:`linear_to_srgb`, clipped to [0, 1]."""
    x = np.clip(np.asarray(srgb, dtype=np.float32), 0.0, 1.0)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4)).astype(np.float32)


def parse_color(value) -> RGB:
    """Linear RGB of a config colour (see the module docstring); raises ``ValueError`` otherwise."""
    if isinstance(value, str):
        m = _HEX.fullmatch(value.strip())
        if not m:
            raise ValueError(_EXPECTED)
        h = m.group(1)
        srgb = np.array([int(h[i : i + 2], 16) for i in (0, 2, 4)], dtype=np.float64) / 255.0
        return tuple(float(c) for c in srgb_to_linear(srgb))
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value,) * 3
    if (
        isinstance(value, (list, tuple))
        and len(value) == 3
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) and 0 <= c <= 1 for c in value)
    ):
        return tuple(float(c) for c in value)
    raise ValueError(_EXPECTED)
