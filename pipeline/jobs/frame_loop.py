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

WORKER_PARTS = ("mitsuba_render", "mitsuba_update", "worker_setup")


@dataclass
class WorkerTime:
    """Wall and CPU seconds the workers spent, summed over their tasks, by part."""

    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(
        [f"{p}{s}" for p in WORKER_PARTS for s in ("_s", "_cpu_s")] + ["worker_busy_s"], 0.0))

    def add(self, r: Rendered) -> None:
        for name, spent in zip(WORKER_PARTS, (r.render, r.update, r.setup)):
            self.seconds[f"{name}_s"] += spent.wall
            self.seconds[f"{name}_cpu_s"] += spent.cpu
        self.seconds["worker_busy_s"] += r.busy.wall


def render_frames(prep: Prepared, results, writer: FrameWriter, sink: FrameSink, progress: Progress,
                  spent: WorkerTime) -> None:
    """Take every result, save it, and feed all frames of the run (reused ones read back from
    disk) to the sink in output order; then close the writer."""
    order, pending, k = prep.order, {}, 0  # pending: written, waiting for an earlier frame
    for r in results:
        spent.add(r)
        if r.task == ONION:
            sink.submit(write_png, prep.onion_path, r.image, {RENDER_KEY_ATTR: prep.onion_key})
            continue
        writer.save(r.task, r.image, r.linear)  # on disk now, whatever comes before it
        pending[r.task] = r.image
        progress.advance()
        k = _feed_ready(prep, writer, pending, k)
    for kk in range(k, len(order)):  # frames reused from an earlier run, after the last new one
        writer.feed(kk, order[kk], None)
    writer.close()


def _feed_ready(prep: Prepared, writer: FrameWriter, pending: dict[int, np.ndarray], k: int) -> int:
    """Feed frames from the ``k``-th on while each is rendered or reused; the next ``k``."""
    order = prep.order
    while k < len(order) and (order[k] in pending or order[k] in prep.done):
        j = order[k]
        writer.feed(k, j, pending.pop(j, None))  # None: reused, the writer reads it back
        k += 1
    return k
