"""Images put together: panels side by side, resized."""

from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
from numpy.typing import NDArray
from PIL import Image

from pipeline.raster.buffers import image_buf, pixels


def hstack(panels: list[NDArray]) -> NDArray:
    """Panels of equal height side by side."""
    if len({p.shape[0] for p in panels}) != 1:
        raise ValueError("panels must have the same height")
    return np.concatenate(panels, axis=1)


def resize_uint8(img: NDArray[np.uint8], width: int, height: int) -> NDArray[np.uint8]:
    """8-bit ``(H, W, 3)`` pixels resized with a Lanczos filter (Pillow's: an order of magnitude
    cheaper than OpenImageIO's lanczos3 for a contact-sheet thumbnail)."""

    return np.asarray(Image.fromarray(np.ascontiguousarray(img)).resize((width, height), Image.Resampling.LANCZOS))


def resize(img: NDArray, width: int, height: int) -> NDArray[np.float32]:
    """Filtered resize (OpenImageIO's default filter for the direction of scaling)."""
    out = oiio.ImageBufAlgo.resize(image_buf(img), roi=oiio.ROI(0, width, 0, height, 0, 1, 0, img.shape[2]))
    return pixels(out)
