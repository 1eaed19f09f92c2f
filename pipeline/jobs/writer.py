"""A thread that writes each frame's files the moment it is rendered, and feeds the encoders.

Frames finish in any order; their files are written at once (:meth:`FrameWriter.save`), so a
stopped run keeps every frame that finished, and they reach the sink in output order
(:meth:`FrameWriter.feed`). The calls block when the thread is a few frames behind; its errors
surface in them and in :meth:`FrameWriter.close`.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable

import numpy as np

from pipeline.jobs.sink import FrameSink
from pipeline.jobs.workers import PLATE_ATTR, RENDER_KEY_ATTR, FrameFiles
from pipeline.outputs.images import read_image, write_exr, write_png


class FrameWriter:
    """Writes frames of render key ``key`` into ``files`` and feeds ``sink``. Without a sink only
    :meth:`save` is for use (the benchmarks time frames with it). ``guard`` is called before each
    write and stops the writer by raising (a Ray task's :meth:`~pipeline.jobs.lock.Fence.check`)."""

    def __init__(
        self,
        files: FrameFiles,
        key: str,
        sink: FrameSink | None,
        depth: int = 8,
        guard: Callable[[], None] | None = None,
    ) -> None:
        self.files, self.key, self.sink, self.guard = files, key, sink, guard
        self.queue: queue.Queue = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self.stopping = False  # abort(): write what is queued, feed nothing more
        self.thread = threading.Thread(target=self._run, name="frame-writer", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while (item := self.queue.get()) is not None:
            if self.error is not None:
                continue
            try:
                if item[0] == "save":
                    self._write(*item[1:])
                elif not self.stopping:
                    self._feed(*item[1:])
            except BaseException as exc:  # noqa: BLE001 - handed to the main thread
                self.error = exc

    def _write(self, j: int, image: np.ndarray, linear: np.ndarray | None, plate: str | None) -> None:
        if self.guard is not None:
            self.guard()
        meta = {RENDER_KEY_ATTR: self.key} | ({PLATE_ATTR: plate} if plate is not None else {})
        if self.files.exr and linear is not None:
            write_exr(self.files.exr_path(j), linear, meta)
        write_png(self.files.png(j), image, meta, fast=True)

    def _feed(self, k: int, j: int, image: np.ndarray | None) -> None:
        if image is None:
            image = read_image(self.files.png(j), np.uint8)[..., :3]
        self.sink.add(k, j, image)

    def _put(self, item) -> None:
        if self.error is not None:
            raise self.error
        self.queue.put(item)

    def save(self, j: int, image, linear, plate: str | None = None) -> None:
        """Write frame ``j``'s PNG (and EXR, with ``linear``); ``plate``: the checksum of the
        plates it was composited on, which it records."""
        self._put(("save", j, image, linear, plate))

    def feed(self, k: int, j: int, image) -> None:
        """Hand frame ``j``, the ``k``-th of the run, to the sink (``image`` None: read it back)."""
        self._put(("feed", k, j, image))

    def close(self) -> None:
        """Write and feed what is queued, then stop; raises the thread's error, if any."""
        self.queue.put(None)
        self.thread.join()
        if self.error is not None:
            raise self.error

    def abort(self) -> None:
        """Stop soon: the few frames queued for saving are still written, the sink gets nothing
        more; a write that fails now is dropped with the rest."""
        self.stopping = True
        try:
            self.queue.put(None, timeout=30)
        except queue.Full:  # the thread is stuck: give up on it
            return
        self.thread.join(timeout=30)
