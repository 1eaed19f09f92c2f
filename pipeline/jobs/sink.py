"""Everything made from a run's frames as they come: the MP4, the GIF and the contact sheet.

Frames are fed in output order while later ones still render, so encoding overlaps rendering.
The GIF needs all its frames at once at the end (Pillow's writer), so its memory is reckoned
here before a run starts.
"""

from __future__ import annotations

import logging
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from pipeline.jobs.plan import Plan
from pipeline.outputs.images import write_png
from pipeline.outputs.sheets import contact_sheet
from pipeline.rendering.job import subject_box

log = logging.getLogger(__name__)
GIF_MEMORY_WARNING = 1 << 30  # bytes of GIF frames held until the end that earn a warning
GIF_PALETTE_SHARE = 0.75  # the GIF's palette comes from frames spread over this share of it ...
GIF_PALETTE_MAX = 240  # ... or over its first 240 frames (16 s at 15 fps), whichever is fewer


def gif_step(plan: Plan) -> int:
    """The GIF takes every ``gif_step``-th frame (its fps from the video's)."""
    return max(1, round(plan.video_fps / plan.config.outputs.gif.fps))


def gif_frame_count(plan: Plan) -> int:
    """How many frames the GIF takes (0 without a GIF)."""
    return math.ceil(len(plan.frames) / gif_step(plan)) if plan.config.outputs.gif.enabled else 0


def gif_palette_frames(plan: Plan) -> int:
    """How many of the GIF's first frames its palette is made from: enough of the clip for its
    colours, early enough that the frames after it are indexed while the rest render."""
    n = gif_frame_count(plan)
    return max(1, min(GIF_PALETTE_MAX, math.ceil(GIF_PALETTE_SHARE * n)))


def gif_frames_bytes(plan: Plan) -> tuple[int, int]:
    """How many frames the GIF takes and, at most, the bytes they occupy until it is written at
    the end: every frame's palette indices (one byte a pixel) and the full-colour frames that
    wait for the palette (three)."""
    from pipeline.outputs.video import gif_size  # PyAV's import is most of a second; validate needs none

    n = gif_frame_count(plan)
    if not n:
        return 0, 0
    w, h = gif_size(*plan.resolution, plan.config.outputs.gif.width)
    return n, w * h * (n + 3 * gif_palette_frames(plan))


class FrameSink:
    """The run's encoders, fed frames in output order (:meth:`add`): the MP4 is encoded as frames
    come, the contact sheet is composed in a thread once its last frame is in, and the GIF is
    indexed as frames come once its palette is made and written at :meth:`finish`."""

    def __init__(self, plan: Plan, out_dir: Path) -> None:
        from pipeline.outputs.video import GifWriter, Mp4Writer  # PyAV: only a run that encodes pays for it

        out = plan.config.outputs
        self.plan, self.out_dir = plan, out_dir
        moving = len(plan.frames) > 1  # one frame (a still) makes no video
        if not moving and (out.video.enabled or out.gif.enabled):
            log.warning("%s: one frame, so no MP4 or GIF: the frame and the figures are the outputs", plan.name)
        self.mp4 = (
            Mp4Writer(out_dir / f"{plan.name}.mp4", plan.video_fps, out.video.crf, out.video.preset)
            if out.video.enabled and moving
            else None
        )
        self.gif_step = gif_step(plan)
        self.gif = (
            GifWriter(
                out_dir / f"{plan.name}.gif",
                plan.video_fps / self.gif_step,
                out.gif.width,
                out.gif.hold,
                gif_palette_frames(plan),
            )
            if out.gif.enabled and moving
            else None
        )
        cs = out.contact_sheet
        n = len(plan.frames)
        self.every = cs.every or max(1, math.ceil(n / cs.columns))
        self.last_sheet_frame = (n - 1) // self.every * self.every
        self.sheet = [] if cs.enabled else None
        self.jobs = ThreadPoolExecutor(max_workers=2, thread_name_prefix="figures")
        self.made = []  # futures of paths

    def add(self, k: int, j: int, image: np.ndarray) -> None:
        """Frame ``j``, the ``k``-th of the run."""
        if self.mp4 is not None:
            self.mp4.add(image)
        if self.gif is not None and k % self.gif_step == 0:
            self.gif.add(image)
        if self.sheet is not None and k % self.every == 0:
            self.sheet.append((j, image))
            if k == self.last_sheet_frame:
                self.made.append(self.jobs.submit(self._write_sheet, self.sheet))
                self.sheet = None

    def _write_sheet(self, frames: list[tuple[int, np.ndarray]]) -> Path:
        cs = self.plan.config.outputs.contact_sheet
        panels = len(self.plan.scenes)
        titles = [scene[0].title for scene in self.plan.scenes] if panels > 1 else []
        box = subject_box(self.plan.job, [j for j, _ in frames])
        img = contact_sheet(frames, panels, titles, cs.columns, cs.width, box)
        return write_png(self.out_dir / "figures" / "contact_sheet.png", img, fast=True)

    def submit(self, fn, *args) -> None:
        """Run ``fn(*args)`` (which returns the path it wrote) in the sink's threads."""
        self.made.append(self.jobs.submit(fn, *args))

    def finish(self) -> list[Path]:
        """Close the MP4, write the GIF, wait for the sheet; the paths made."""
        if self.mp4 is not None:
            self.made.insert(0, self.jobs.submit(self.mp4.close))
            self.mp4 = None
        if self.gif is not None:
            self.made.append(self.jobs.submit(self.gif.close))
            self.gif = None
        try:
            return [f.result() for f in self.made]
        finally:
            self.jobs.shutdown()

    def abort(self) -> None:
        self.jobs.shutdown(wait=True, cancel_futures=True)
        if self.mp4 is not None:
            self.mp4.abort()
            self.mp4 = None
