"""Videos and GIFs of rendered frames.

MP4: H.264 (libx264, which PyAV's wheels carry; they have no openh264) in yuv420p, which every
player and browser plays, at the run's frame rate; yuv420p needs an even width and height.
GIF: Pillow, one palette for the whole clip (computed from frames spread over it, or over its
first part when it is written as the frames come, so colours do not flicker), Floyd-Steinberg
dithering, pixels that barely changed left as they were (see :class:`GifWriter`), reduced size
and rate for slides.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import numpy as np
from numpy.typing import NDArray
from PIL import Image

from pipeline import atomic


def frame_rate(fps: float) -> Fraction:
    """A rational frame rate (29.97 -> 30000/1001)."""
    return Fraction(fps).limit_denominator(1001)


class Mp4Writer:
    """An H.264 MP4 written frame by frame, to a temporary file renamed into place by
    :meth:`close` (:meth:`abort` deletes it), so a final name never holds half a video.

    ``with Mp4Writer(path, fps) as mp4: mp4.add(frame)`` closes on success, aborts on error.
    """

    def __init__(self, path: str | Path, fps: float, crf: int = 20, preset: str = "veryfast") -> None:
        self.path = Path(path)
        self.fps, self.crf, self.preset = fps, crf, preset
        self._ctx = atomic.atomic_path(self.path)
        self._tmp = self._ctx.__enter__()
        self._container = av.open(str(self._tmp), mode="w", format="mp4")
        self._stream = None
        self.frames = 0

    def add(self, img: NDArray[np.uint8]) -> None:
        try:
            self._add(img)
        except OSError as exc:  # a full disk: named as the video, not its temporary file
            raise atomic.naming_final(exc, self.path) from None

    def _add(self, img: NDArray[np.uint8]) -> None:
        if self._stream is None:
            h, w = img.shape[:2]
            if w % 2 or h % 2:
                raise ValueError(f"H.264 in yuv420p needs an even frame size, got {w}x{h}")
            self._stream = self._container.add_stream("libx264", rate=frame_rate(self.fps))
            self._stream.width, self._stream.height, self._stream.pix_fmt = w, h, "yuv420p"
            self._stream.options = {"crf": str(self.crf), "preset": self.preset, "movflags": "+faststart"}
            # one encoder thread: frames come while the render workers keep every core busy, where
            # x264's own threads only add work (demo: 0.54 instead of 0.71 CPU-s, same file size)
            self._stream.codec_context.thread_count = 1
        for packet in self._stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> Path:
        if self._stream is None:
            self.abort()
            raise ValueError("no frames to encode")
        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
            self._container.close()
        except OSError as exc:
            self.abort()
            raise atomic.naming_final(exc, self.path) from None
        self._ctx.__exit__(None, None, None)
        return self.path

    def abort(self) -> None:
        try:
            self._container.close()
        except Exception:  # noqa: BLE001 - closing a half-written container may fail; it is deleted anyway
            pass
        self._ctx.__exit__(RuntimeError, RuntimeError("aborted"), None)

    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def probe_video(path: str | Path) -> dict:
    """Frame count, size, frame rate, codec and pixel format of a video (decoding every frame)."""
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        n = sum(1 for _ in c.decode(s))
        return {"frames": n, "width": s.codec_context.width, "height": s.codec_context.height,
                "fps": float(s.average_rate), "codec": s.codec_context.name, "pix_fmt": s.codec_context.pix_fmt}


def gif_size(w0: int, h0: int, width: int) -> tuple[int, int]:
    """A GIF frame's ``(width, height)`` for a ``w0`` x ``h0`` frame shrunk to ``width`` (never enlarged)."""
    w = min(width, w0)
    return w, max(2, round(h0 * w / w0))


def gif_frame(img: NDArray[np.uint8], width: int) -> Image.Image:
    """One frame shrunk to ``width`` (aspect kept) for :class:`GifWriter`.

    Whole factors of the shrink are box-averaged first (``reducing_gap=1``), the rest Lanczos:
    several times cheaper, and within a level of a full Lanczos on average, which the GIF's 255
    colours and dither do not keep anyway.
    """
    h0, w0 = img.shape[:2]
    return Image.fromarray(img).resize(gif_size(w0, h0, width), Image.Resampling.LANCZOS, reducing_gap=1.0)


class GifWriter:
    """A looping GIF made as its frames come (``(H, W, 3)`` uint8, or from :func:`gif_frame`),
    at ``fps`` (GIF delays are in 1/100 s), written atomically by :meth:`close`.

    One palette serves every frame: median cut over a mosaic of up to 16 frames spread over the
    first ``palette_frames`` (all of them when None: the palette then waits for :meth:`close`).
    Until the palette is made the frames wait in full colour; after it, each frame is reduced to
    its palette indices as it comes, so the work overlaps whatever makes the frames and a frame
    is held in one byte a pixel instead of three.

    A pixel whose colour moved by at most ``hold`` 8-bit levels (any channel) from what the GIF
    already shows there keeps it, written as the transparent index: render noise then no longer
    rewrites every pixel of every frame, which makes the file several times smaller (6x for the
    demo at ``hold=4``) for an error bounded by ``hold``. ``hold=0`` keeps only pixels whose
    palette index is unchanged.
    """

    def __init__(self, path: str | Path, fps: float, width: int, hold: int = 4,
                 palette_frames: int | None = None) -> None:
        self.path, self.fps, self.width, self.hold = Path(path), fps, width, hold
        self.palette_frames = palette_frames
        self.waiting: list[Image.Image] = []  # full colour, before the palette
        self.indexed: list[Image.Image] = []
        self.palette: Image.Image | None = None
        self.colours: NDArray[np.int16] | None = None  # (256, 3) the palette's colours, padded
        self.entries = 0  # how many of them the palette made (the rest copy entry 0)
        self._palette_bytes: list[int] = []
        self._shown = None  # palette indices the GIF shows after the last indexed frame

    def add(self, image) -> None:
        frame = image if isinstance(image, Image.Image) else gif_frame(image, self.width)
        if self.palette is not None:
            self._index(frame)
            return
        self.waiting.append(frame)
        if self.palette_frames is not None and len(self.waiting) >= self.palette_frames:
            self._make_palette()

    def _make_palette(self) -> None:
        frames, self.waiting = self.waiting, []
        size = frames[0].size
        # a mosaic of frames spread over those seen, at half size (median cut costs by the
        # pixel; the colours are the same); index 255 is left free to mean "unchanged"
        pick = np.linspace(0, len(frames) - 1, min(16, len(frames))).astype(int)
        half = [frames[i].reduce(2) if min(size) >= 64 else frames[i] for i in pick]
        tile = half[0].size
        mosaic = Image.new("RGB", (tile[0], tile[1] * len(pick)))
        for k, im in enumerate(half):
            mosaic.paste(im, (0, k * tile[1]))
        palette = mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        entries = np.asarray(palette.getpalette(), np.int16).reshape(-1, 3)[:_UNCHANGED]
        self.entries = len(entries)
        colours = np.zeros((256, 3), np.int16)
        colours[: len(entries)] = entries
        colours[len(entries):] = entries[0]  # padding copies entry 0, so a pixel mapped there maps to 0
        self._palette_bytes = colours.astype(np.uint8).ravel().tolist()
        palette.putpalette(self._palette_bytes)
        self.palette, self.colours = palette, colours
        for f in frames:
            self._index(f)

    def _index(self, frame: Image.Image) -> None:
        q = np.asarray(frame.quantize(palette=self.palette, dither=Image.Dither.FLOYDSTEINBERG))
        q = np.where(q >= self.entries, np.uint8(0), q)
        if self._shown is None:
            self._shown, out = q, q
        else:
            if self.hold > 0:
                d = np.abs(self.colours[self._shown] - np.asarray(frame, np.int16))
                # the channel maximum as two elementwise maxima: cheaper than .max(axis=-1)
                keep = np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2]) <= self.hold
            else:
                keep = q == self._shown
            out = np.where(keep, np.uint8(_UNCHANGED), q)
            self._shown = np.where(keep, self._shown, q)
        im = Image.fromarray(out.astype(np.uint8), "P")
        im.putpalette(self._palette_bytes)
        self.indexed.append(im)

    def close(self) -> Path:
        """Index what still waits, write the file; returns its path."""
        if self.palette is None:
            if not self.waiting:
                raise ValueError("no frames for the GIF")
            self._make_palette()
        delay = max(2, round(100.0 / self.fps)) * 10  # ms, in GIF's 10 ms steps
        with atomic.atomic_path(self.path) as tmp:
            self.indexed[0].save(tmp, format="GIF", save_all=True, append_images=self.indexed[1:], duration=delay,
                                 loop=0, optimize=False, disposal=1, transparency=_UNCHANGED)
        return self.path


def write_gif(images: list, path: str | Path, fps: float, width: int, hold: int = 4) -> Path:
    """A :class:`GifWriter` GIF of ``images`` with its palette from all of them."""
    gif = GifWriter(path, fps, width, hold)
    for im in images:
        gif.add(im)
    return gif.close()


_UNCHANGED = 255  # palette index of "keep what the previous frame showed"
