"""Images: linear renders to display pixels, labels, panels side by side, files on disk.

Arrays are ``(H, W, 3)``: float32 linear RGB from the renderer, float32 sRGB-encoded in [0, 1]
for display work, uint8 for 8-bit files and video. Text uses OpenImageIO's bundled Droid fonts
(found by name on any machine; system fonts are not), so labels look the same everywhere.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
from numpy.typing import NDArray

from pipeline import atomic
from pipeline.colors import linear_to_srgb
from pipeline.errors import InputError

FONT = "DroidSans"
FONT_BOLD = "DroidSans-Bold"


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


def image_buf(img: NDArray) -> oiio.ImageBuf:
    """An OpenImageIO buffer holding a copy of ``(H, W, C)`` pixels (uint8 stays 8-bit, the rest float)."""
    img = np.ascontiguousarray(img)
    h, w, c = img.shape
    fmt = oiio.UINT8 if img.dtype == np.uint8 else oiio.FLOAT
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, fmt))
    buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, c), img if fmt == oiio.UINT8 else img.astype(np.float32))
    return buf


def _array(buf: oiio.ImageBuf, dtype=np.float32) -> NDArray | None:
    """The buffer's pixels as ``dtype`` (uint8 or float32); None if OpenImageIO could not read them."""
    px = buf.get_pixels(oiio.UINT8 if dtype == np.uint8 else oiio.FLOAT)
    return None if px is None else np.asarray(px)


@functools.lru_cache(maxsize=1024)
def text_size(text: str, size: int, font: str = FONT) -> tuple[int, int]:
    """Width and height in pixels of ``text`` at ``size`` (kept: titles are measured every frame)."""
    roi = oiio.ImageBufAlgo.text_size(text, size, font)
    return roi.width, roi.height


def _overlap(x0: int, y0: int, box: tuple[int, ...], bounds: tuple[int, ...]):
    """Where a box of shape ``box`` (h, w, ...) put at column ``x0``, row ``y0`` lands in an
    image of shape ``bounds`` (H, W, ...): ``(image slices, box slices)``, None if outside."""
    xs, ys = max(0, x0), max(0, y0)
    xe, ye = min(bounds[1], x0 + box[1]), min(bounds[0], y0 + box[0])
    if xe <= xs or ye <= ys:
        return None
    return (slice(ys, ye), slice(xs, xe)), (slice(ys - y0, ye - y0), slice(xs - x0, xe - x0))


def _render_mask(text: str, size: int, font: str, w: int, h: int, dx: int, dy: int) -> NDArray[np.float32]:
    """OpenImageIO's coverage ``(h, w)`` of ``text`` drawn at baseline ``(dx, dy)``."""
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, 1, oiio.FLOAT))
    if not oiio.ImageBufAlgo.render_text(buf, dx, dy, text, size, font, [1.0]):
        raise RuntimeError(f"OpenImageIO could not draw text: {oiio.geterror()}")
    return np.asarray(buf.get_pixels(oiio.FLOAT), dtype=np.float32)[..., 0]


@functools.lru_cache(maxsize=1024)
def _glyph(char: str, size: int, font: str) -> tuple[NDArray[np.float32], int, int, int]:
    """One character as OpenImageIO draws it: the coverage of its glyph's bitmap box, the box's
    offset ``(x, y)`` from the pen on the baseline, and the pen's advance (pixels)."""
    box = oiio.ImageBufAlgo.text_size(char, size, font)
    # the advance: how much wider the ink of "|c|" is than that of "||" (advances are whole pixels)
    advance = text_size(f"|{char}|", size, font)[0] - text_size("||", size, font)[0]
    if box.width <= 0 or box.height <= 0:  # a space
        return np.zeros((0, 0), np.float32), 0, 0, advance
    pen = (-box.xbegin, -box.ybegin)
    mask = _render_mask(char, size, font, box.width, box.height, *pen)
    mask.setflags(write=False)
    return mask, box.xbegin, box.ybegin, advance


def _layout(text: str, size: int, font: str) -> list[tuple[NDArray[np.float32], int, int]]:
    """Each glyph of ``text`` with its box's offset from the pen's start on the baseline: the pen
    moves by each advance, without kerning, as OpenImageIO's render_text moves it."""
    placed, x = [], 0
    for ch in text:
        g, gx, gy, advance = _glyph(ch, size, font)
        if g.size:
            placed.append((g, x + gx, gy))
        x += advance
    return placed


def _paint(placed: list[tuple[NDArray[np.float32], int, int]], w: int, h: int, dx: int, dy: int) -> NDArray[np.float32]:
    """Coverage ``(h, w)`` of laid-out glyphs with the baseline's start at ``(dx, dy)``: each box
    is written over what is there, in order, as OpenImageIO does (so the result equals its own
    rendering pixel for pixel; tested)."""
    mask = np.zeros((h, w), np.float32)
    for g, gx, gy in placed:
        where = _overlap(gx + dx, gy + dy, g.shape, mask.shape)
        if where is not None:
            mask[where[0]] = g[where[1]]
    return mask


def _printable(text: str) -> bool:
    """Printable ASCII only (one glyph per character, no line breaks)."""
    return all(" " <= ch <= "~" for ch in text)


@functools.lru_cache(maxsize=512)
def text_mask(text: str, size: int, font: str = FONT) -> tuple[NDArray[np.float32], int, int]:
    """Coverage ``(h, w)`` in [0, 1] of ``text`` at ``size``, and the baseline's ``(dx, dy)`` in it.

    Printable ASCII is put together from cached glyphs (counters change every frame, and
    OpenImageIO's render_text is far slower a call, for the same pixels); anything else is drawn
    by OpenImageIO. Titles repeat every frame, so masks are kept.
    """
    dx, dy = size // 4, int(1.4 * size)
    if not (text and _printable(text)):
        tw, _ = text_size(text, size, font)
        mask = _render_mask(text, size, font, tw + size, 2 * size, dx, dy)
    else:
        placed = _layout(text, size, font)
        ink = max((x + g.shape[1] for g, x, _ in placed), default=0) - min((x for _, x, _ in placed), default=0)
        mask = _paint(placed, ink + size, 2 * size, dx, dy)
    mask.setflags(write=False)
    return mask, dx, dy


def draw_text(img: NDArray, text: str, x: int, y: int, size: int, color=(1.0, 1.0, 1.0),
              font: str = FONT, shadow: bool = True) -> NDArray:
    """``img`` (sRGB, H x W x 3, float in [0, 1] or uint8) with ``text`` drawn at baseline
    ``(x, y)`` in ``color`` (in [0, 1]); a dark shadow keeps it legible on any background."""
    mask, dx, dy = text_mask(text, int(size), font)
    out = np.array(img, copy=True)
    scale = 255.0 if out.dtype == np.uint8 else 1.0  # 8-bit images take colours in [0, 1] too
    layers = [(max(1, size // 16), (0.0, 0.0, 0.0))] if shadow else []
    layers.append((0, tuple(float(c) for c in color)))
    for off, col in layers:
        where = _overlap(x - dx + off, y - dy + off, mask.shape, out.shape)
        if where is None:
            continue
        m = mask[where[1]][..., None]
        region = out[where[0]].astype(np.float32)
        blended = region * (1.0 - m) + np.asarray(col, dtype=np.float32) * scale * m
        out[where[0]] = np.rint(blended) if out.dtype == np.uint8 else blended
    return out


def label_metrics(height: int) -> tuple[int, int]:
    """Title text size and margin (pixels) for a panel ``height`` pixels tall."""
    size = max(10, int(round(height * 0.06)))
    return size, max(4, size // 2)


def label_panel(img: NDArray, title: str | None, counter: str | None, color=(1.0, 1.0, 1.0)) -> NDArray:
    """A panel with its title at the top left and a frame counter at the bottom left."""
    h = img.shape[0]
    size, pad = label_metrics(h)
    out = img
    if title:
        out = draw_text(out, title, pad, pad + size, size, color, FONT_BOLD)
    if counter:
        small = max(9, int(round(size * 0.75)))
        out = draw_text(out, counter, pad, h - pad, small, color, FONT)
    return out


def hstack(panels: list[NDArray]) -> NDArray:
    """Panels of equal height side by side."""
    if len({p.shape[0] for p in panels}) != 1:
        raise ValueError("panels must have the same height")
    return np.concatenate(panels, axis=1)


def resize_uint8(img: NDArray[np.uint8], width: int, height: int) -> NDArray[np.uint8]:
    """8-bit ``(H, W, 3)`` pixels resized with a Lanczos filter (Pillow's: an order of magnitude
    cheaper than OpenImageIO's lanczos3 for a contact-sheet thumbnail)."""
    from PIL import Image

    return np.asarray(Image.fromarray(np.ascontiguousarray(img)).resize((width, height), Image.Resampling.LANCZOS))


def resize(img: NDArray, width: int, height: int) -> NDArray[np.float32]:
    """Filtered resize (OpenImageIO's default filter for the direction of scaling)."""
    out = oiio.ImageBufAlgo.resize(image_buf(img), roi=oiio.ROI(0, width, 0, height, 0, 1, 0, img.shape[2]))
    return _array(out)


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
    import struct
    import zlib

    from isal import isal_zlib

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
    arr = _array(buf, dtype)
    if buf.has_error or arr is None:
        raise InputError(f"cannot read image: {buf.geterror().strip() or 'corrupt data'}", path)
    return arr


def read_metadata(path: str | Path, key: str) -> str | None:
    """One metadata attribute of an image file, reading only its header."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        return None
    try:
        v = inp.spec().getattribute(key)
        return None if v is None else str(v)
    finally:
        inp.close()
