"""What a render process holds: its Mitsuba variant and thread count, the scenes of the clips it
rendered last, and where its background plates come from. One object, used alike by the local
pool's workers (:mod:`pipeline.jobs.workers`) and by Ray's worker processes
(:mod:`pipeline.jobs.ray_backend`).

Nothing here imports Mitsuba at module level: a parent that forks render workers must not load
it (Dr.Jit's threads would not survive the fork).
"""

from __future__ import annotations

from collections import OrderedDict

from pipeline.clock import Spent, now
from pipeline.rendering.job import RenderJob
from pipeline.rendering.plate_source import PlateSource
from pipeline.rendering.plate_store import PlateStore, where_made
from pipeline.rendering.variant import VariantChoice, apply_variant

SCENES_KEPT = 2  # scenes a process keeps built, for the clips it rendered last (a batch's clips follow each other)


class RenderProcess:
    """The render state of this process (:func:`set_up` makes it once per variant)."""

    def __init__(self, choice: VariantChoice, threads: int | None) -> None:
        mark = now()
        apply_variant(choice)
        import drjit as dr  # after the variant: Mitsuba's import picks its backend

        if threads:
            dr.set_thread_count(int(threads))
        self.choice = choice
        self.plates = PlateSource(PlateStore.default(), where_made(choice.variant, choice.llvm_path))
        self.scenes: OrderedDict = OrderedDict()
        self.setup = Spent.since(mark)  # the variant and Mitsuba's import: reported with the first scene built

    def renderer(self, key, job: RenderJob):
        """The frame renderer of the clip ``key`` (built from ``job`` on first use), what building
        it took (with this process's set-up, the first time) and whether it was built now; the
        scenes of the :data:`SCENES_KEPT` clips used last stay built."""
        from pipeline.rendering.views import FrameRenderer  # Mitsuba loads in the render process only

        if key in self.scenes:
            self.scenes.move_to_end(key)
            return self.scenes[key], Spent(), False
        while len(self.scenes) >= SCENES_KEPT:
            self.scenes.popitem(last=False)
        self.scenes[key] = renderer = FrameRenderer(job, plates=self.plates)
        spent, self.setup = self.setup + renderer.build, Spent()
        return renderer, spent, True


_this: RenderProcess | None = None


def set_up(choice: VariantChoice, threads: int | None = None) -> RenderProcess:
    """This process's :class:`RenderProcess`, made on first use (and again for another variant)."""
    global _this
    if _this is None or _this.choice.variant != choice.variant:
        _this = RenderProcess(choice, threads)
    return _this
