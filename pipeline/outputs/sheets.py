"""Contact sheets: every k-th rendered frame in a grid, original row above warped row.

Thumbnails are cut from the rendered frames around the figures (the box their joints occupy in
the chosen frames, so the sheet is not mostly floor), and each carries its output frame number.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pipeline.raster.compose import resize_uint8

from pipeline.raster.text import FONT_BOLD, draw_text, label_panel, text_size

Box = tuple[int, int, int, int]  # x0, x1, y0, y1 in a panel's pixels


def contact_sheet(
    frames: list[tuple[int, NDArray[np.uint8]]],
    panels: int,
    row_titles: list[str],
    columns: int,
    width: int,
    crop: Box | None = None,
) -> NDArray[np.uint8]:
    """A grid of thumbnails: for each chosen frame a column of its ``panels`` (e.g. original over
    warped), ``columns`` frames per strip, strips stacked; ``row_titles`` label the rows.

    ``frames`` are ``(output frame, (H, W, 3) uint8 image)``; ``crop`` is the part of each panel
    to show (default: all of it).
    """
    if not frames:
        raise ValueError("no frames for the contact sheet")
    h, w = frames[0][1].shape[:2]
    pw = w // panels
    x0, x1, y0, y1 = crop or (0, pw, 0, h)
    title_w = max(text_size(t, 16, FONT_BOLD)[0] for t in row_titles) + 16 if row_titles else 0
    cols = min(columns, len(frames))
    tw = max(32, (width - title_w) // cols)
    th = max(16, int(round(tw * (y1 - y0) / max(x1 - x0, 1))))
    strips = []
    for s in range(0, len(frames), cols):
        chunk = frames[s: s + cols]
        rows = []
        for p in range(panels):
            row = np.full((th, title_w + tw * cols, 3), 255, dtype=np.uint8)
            if row_titles:
                row = draw_text(row, row_titles[p], 6, th // 2 + 6, 16, (0.15, 0.15, 0.15), FONT_BOLD, shadow=False)
            for c, (j, img) in enumerate(chunk):
                part = img[y0:y1, p * pw + x0: p * pw + x1, :3]
                thumb = label_panel(resize_uint8(part, tw - 4, th - 4), None, f"{j}")
                row[2: th - 2, title_w + c * tw + 2: title_w + (c + 1) * tw - 2] = thumb
            rows.append(row)
        strips.append(np.concatenate(rows, axis=0))
        strips.append(np.full((8, strips[-1].shape[1], 3), 255, dtype=np.uint8))
    return np.concatenate(strips[:-1], axis=0)
