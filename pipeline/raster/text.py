"""Titles and frame counters drawn into images.

Text uses OpenImageIO's bundled Droid fonts (found by name on any machine; system fonts are not),
so labels look the same everywhere. Printable ASCII comes from cached glyphs."""

from __future__ import annotations

import functools

import numpy as np
import OpenImageIO as oiio
from numpy.typing import NDArray

FONT = "DroidSans"
FONT_BOLD = "DroidSans-Bold"


@functools.lru_cache(maxsize=1024)
def text_size(text: str, size: int, font: str = FONT) -> tuple[int, int]:
    """Width and height in pixels of ``text`` at ``size`` (kept: titles are sized every frame)."""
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


def draw_text(
    img: NDArray, text: str, x: int, y: int, size: int, color=(1.0, 1.0, 1.0), font: str = FONT, shadow: bool = True
) -> NDArray:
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
