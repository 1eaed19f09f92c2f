"""Phase 2 of a run: the frames rendered, each written as it comes and fed on in output order.

Any pool of workers that yields :class:`~pipeline.jobs.workers.Rendered` results drives this
loop; it does not care where or in which order the frames were rendered.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.jobs.prepare import Prepared
from pipeline.jobs.progress import Progress
from pipeline.jobs.sink import FrameSink
from pipeline.jobs.workers import ONION, RENDER_KEY_ATTR, Rendered
from pipeline.jobs.writer import FrameWriter
from pipeline.outputs.images import write_png

WORKER_PARTS = ("mitsuba_render", "mitsuba_update", "worker_setup", "plate")


@dataclass
class WorkerTime:
    """Wall and CPU seconds the workers spent, summed over their tasks, by part."""

    seconds: dict[str, float] = field(
        default_factory=lambda: dict.fromkeys(
            [f"{p}{s}" for p in WORKER_PARTS for s in ("_s", "_cpu_s")] + ["worker_busy_s"], 0.0
        )
    )

    builds: int = 0  # scenes built for these tasks (one per worker process and clip)
    strips_rendered: int = 0  # background plate strips rendered, not read from the store

    def add(self, r: Rendered) -> None:
        self.builds += r.built
        self.strips_rendered += r.strips_rendered
        for name, spent in zip(WORKER_PARTS, (r.render, r.update, r.setup, r.plate), strict=True):
            self.seconds[f"{name}_s"] += spent.wall
            self.seconds[f"{name}_cpu_s"] += spent.cpu
        self.seconds["worker_busy_s"] += r.busy.wall


class ClipFeed:
    """One clip's results as they come (in any order): each is saved at once, and the clip's
    frames (reused ones read back from disk) reach its sink in output order."""

    def __init__(
        self, prep: Prepared, writer: FrameWriter, sink: FrameSink, progress: Progress, spent: WorkerTime
    ) -> None:
        self.prep, self.writer, self.sink, self.progress, self.spent = prep, writer, sink, progress, spent
        self.pending: dict[int, np.ndarray] = {}  # written, waiting for an earlier frame
        self.k = 0  # the next frame (in output order) the sink wants

    def take(self, r: Rendered) -> None:
        self.spent.add(r)
        if r.task == ONION:
            self.sink.submit(write_png, self.prep.onion_path, r.image, {RENDER_KEY_ATTR: self.prep.onion_key})
            return
        self.writer.save(r.task, r.image, r.linear, r.plate_checksum)  # on disk now, whatever comes before it
        self.pending[r.task] = r.image
        self.progress.advance()
        order, done = self.prep.order, self.prep.done
        while self.k < len(order) and (order[self.k] in self.pending or order[self.k] in done):
            j = order[self.k]
            self.writer.feed(self.k, j, self.pending.pop(j, None))  # None: reused, the writer reads it back
            self.k += 1

    def close(self) -> None:
        """Feed the reused frames after the last new one, and wait for the writer."""
        order = self.prep.order
        for kk in range(self.k, len(order)):
            self.writer.feed(kk, order[kk], None)
        self.k = len(order)
        self.writer.close()


def render_frames(
    prep: Prepared, results, writer: FrameWriter, sink: FrameSink, progress: Progress, spent: WorkerTime
) -> None:
    """Take every result of a one-clip run (see :class:`ClipFeed`), then close the writer."""
    feed = ClipFeed(prep, writer, sink, progress, spent)
    for r in results:
        feed.take(r)
    feed.close()
