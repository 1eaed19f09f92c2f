"""Image files: 8-bit sRGB PNG (with metadata, for resuming), half-float EXR, and reading them.

Arrays are ``(H, W, 3)``: float32 linear RGB from the renderer, float32 sRGB-encoded in [0, 1]
for display work, uint8 for 8-bit files and video. Pixels in memory (sRGB encoding, text,
composition) are :mod:`pipeline.raster`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
from numpy.typing import NDArray

from pipeline import atomic
from pipeline.errors import InputError
from pipeline.raster.buffers import image_buf, pixels
from pipeline.raster.srgb import to_uint8
import struct
import zlib
from isal import isal_zlib

def write_png(path: str | Path, srgb: NDArray, metadata: dict[str, str] | None = None, fast: bool = False) -> Path:
    """An 8-bit sRGB PNG (input sRGB float in [0, 1], or uint8), written atomically.

    ``metadata`` goes into the PNG's text chunks (e.g. the render's config hash, for resuming).
    ``fast`` is for rendered frames (:func:`png_bytes`: no row filters, ISA-L's deflate at level
    1): several times faster than libpng at any setting, and the file is even smaller than
    libpng's at level 1 with filters, since render noise defeats the filters' predictions. The contact sheet
    (rendered thumbnails) takes it too. Flat images (plots) keep libpng's defaults.
    """
    img = np.ascontiguousarray(srgb if np.asarray(srgb).dtype == np.uint8 else to_uint8(srgb))
    if img.ndim == 2:
        img = img[..., None]
    path = Path(path)
    if fast and img.shape[2] in (1, 3):
        data = png_bytes(img, metadata)
        with atomic.atomic_path(path) as tmp:
            tmp.write_bytes(data)
        return path
    h, w, c = img.shape
    spec = oiio.ImageSpec(w, h, c, oiio.UINT8)
    for k, v in (metadata or {}).items():
        spec.attribute(k, str(v))
    with atomic.atomic_path(path) as tmp:
        # straight to an ImageOutput: no ImageBuf copy of the pixels
        out = oiio.ImageOutput.create(str(tmp), "png")
        if out is None or not out.open(str(tmp), spec) or not out.write_image(img) or not out.close():
            raise OSError(f"cannot write {path}: {oiio.geterror() if out is None else out.geterror()}")
    return path


_PNG_COLOR_TYPE = {1: 0, 3: 2}  # channels -> grey, RGB
# sRGB with the gAMA and cHRM values the PNG spec pairs with it (as libpng writes for OpenImageIO)
_PNG_SRGB = (b"sRGB", b"\x00"), (b"gAMA", (45455).to_bytes(4, "big")), \
    (b"cHRM", b"".join(v.to_bytes(4, "big") for v in (31270, 32900, 64000, 33000, 30000, 60000, 15000, 6000)))


def png_bytes(img: NDArray[np.uint8], metadata: dict[str, str] | None = None) -> bytes:
    """A PNG file of 8-bit ``(H, W, C)`` pixels (C 1 or 3: no alpha, whose meaning OpenImageIO
    and PNG readers take differently), tagged sRGB, with ``metadata`` as
    ``tEXt`` chunks (Latin-1 keys and values, as OpenImageIO reads them back), rows unfiltered,
    compressed with ISA-L's deflate at level 1 (faster than zlib's level 1, and a little smaller)."""

    h, w, c = img.shape
    if c not in _PNG_COLOR_TYPE:
        raise ValueError(f"png_bytes writes grey or RGB pixels, not {c} channels")
    rows = np.empty((h, 1 + w * c), np.uint8)
    rows[:, 0] = 0  # filter type None
    rows[:, 1:] = img.reshape(h, w * c)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(tag)))

    parts = [b"\x89PNG\r\n\x1a\n", chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, _PNG_COLOR_TYPE[c], 0, 0, 0))]
    parts += [chunk(tag, data) for tag, data in _PNG_SRGB]
    parts += [chunk(b"tEXt", k.encode("latin-1") + b"\x00" + str(v).encode("latin-1")) for k, v in (metadata or {}).items()]
    parts += [chunk(b"IDAT", isal_zlib.compress(rows.data, 1)), chunk(b"IEND", b"")]
    return b"".join(parts)


def write_exr(path: str | Path, linear: NDArray[np.float32], metadata: dict[str, str] | None = None) -> Path:
    """A half-float linear EXR, written atomically."""
    buf = image_buf(np.asarray(linear, dtype=np.float32))
    for k, v in (metadata or {}).items():
        buf.specmod().attribute(k, str(v))
    path = Path(path)
    with atomic.atomic_path(path) as tmp:
        if not buf.write(str(tmp), oiio.HALF):
            raise OSError(f"cannot write {path}: {buf.geterror()}")
    return path


def read_image(path: str | Path, dtype=np.float32) -> NDArray:
    """An image file as float32 ``(H, W, C)`` (8-bit files scaled to [0, 1]), or with
    ``dtype=np.uint8`` as 8-bit values (an 8-bit file as stored, without a round trip through
    floats); bad files raise :class:`InputError`."""
    path = Path(path)
    if not path.is_file():
        raise InputError("image not found", path)
    buf = oiio.ImageBuf(str(path))
    if buf.has_error:
        raise InputError(f"cannot read image: {buf.geterror().strip() or 'unknown format'}", path)
    arr = pixels(buf, dtype)
    if buf.has_error or arr is None:
        raise InputError(f"cannot read image: {buf.geterror().strip() or 'corrupt data'}", path)
    return arr


def read_metadata(path: str | Path, key: str) -> str | None:
    """One metadata attribute of an image file, reading only its header."""
    return read_attributes(path, (key,))[0]


def read_attributes(path: str | Path, keys: tuple[str, ...]) -> tuple[str | None, ...]:
    """Metadata attributes of an image file (None for each where it has none), reading only its
    header."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        return (None,) * len(keys)
    try:
        spec = inp.spec()
        return tuple(None if (v := spec.getattribute(k)) is None else str(v) for k in keys)
    finally:
        inp.close()
