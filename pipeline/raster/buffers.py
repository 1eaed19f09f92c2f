"""numpy images to and from OpenImageIO buffers: ``(H, W, C)``, uint8 kept 8-bit, the rest float."""

from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
from numpy.typing import NDArray


def image_buf(img: NDArray) -> oiio.ImageBuf:
    """An OpenImageIO buffer holding a copy of ``(H, W, C)`` pixels (uint8 stays 8-bit, the rest float)."""
    img = np.ascontiguousarray(img)
    h, w, c = img.shape
    fmt = oiio.UINT8 if img.dtype == np.uint8 else oiio.FLOAT
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, fmt))
    buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, c), img if fmt == oiio.UINT8 else img.astype(np.float32))
    return buf


def pixels(buf: oiio.ImageBuf, dtype=np.float32) -> NDArray | None:
    """The buffer's pixels as ``dtype`` (uint8 or float32); None if OpenImageIO could not read them."""
    px = buf.get_pixels(oiio.UINT8 if dtype == np.uint8 else oiio.FLOAT)
    return None if px is None else np.asarray(px)
