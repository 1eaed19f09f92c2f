"""Phase 1 of a run: what is left to do in an output folder.

A frame file is reused when it carries the frame key (the plan's render key and the Mitsuba
variant) and is whole, and, when it was composited on a background plate, when that plate is the
one this machine's plate store proves now (its checksum, :func:`plate_to_match`); the
onion-skin still likewise with its own key. Unfinished files of an
interrupted run are removed first, and so are the manifest, MP4 and GIF of an earlier run with
another config, which would otherwise describe pictures that are no longer there.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from pipeline import atomic
from pipeline.config.load import config_hash
from pipeline.jobs.lock import Fence
from pipeline.jobs.plan import Plan
from pipeline.jobs.sink import GIF_MEMORY_WARNING, gif_frames_bytes
from pipeline.jobs.workers import ONION, FrameFiles, carries_key
from pipeline.outputs.manifest import MANIFEST, read_summary
from pipeline.outputs.pages import REPORT
from pipeline.rendering.plate_source import stored_checksum
from pipeline.rendering.plate_store import PlateStore
from pipeline.rendering.variant import VariantChoice

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Prepared:
    """A run's plan in its output folder, and which of its frames are still to render."""

    plan: Plan
    choice: VariantChoice
    out_dir: Path
    files: FrameFiles
    key: str  # what every frame file of this run carries
    order: list[int]  # the frames of the run, in output order
    done: frozenset[int]  # frames reused from an earlier run
    onion_key: str
    render_onion: bool  # the onion-skin still is wanted and not reusable
    plate: str | None = None  # the plates' checksum a reused frame must carry (None: full frames)
    fence: Fence | None = None  # the run's lock: what a process writing for it checks first (a Ray task)

    def reusable(self, j: int) -> bool:
        """Frame ``j``'s files are on disk with this run's keys (a retried Ray segment asks)."""
        return self.plate != UNPROVEN and self.files.done(j, self.key, self.plate)

    @property
    def todo(self) -> list[int]:
        return [j for j in self.order if j not in self.done]

    @property
    def tasks(self) -> list[int]:
        """What the workers render: the onion skin first (it takes longest), then the frames."""
        return ([ONION] if self.render_onion else []) + self.todo

    @property
    def onion_path(self) -> Path:
        return self.out_dir / "figures" / "onion_skin.png"

    def frames_on_disk(self) -> int:
        """Frames of the run whose files are complete now (a stopped run's message counts them;
        those on a plate that turns out other are rendered again when the run resumes)."""
        return len(done_frames(self.plan, self.files, self.key))


def run_folders(out_dir: Path) -> tuple[Path, ...]:
    """The folders a run writes its files in (and so the only ones it cleans up)."""
    return out_dir, out_dir / "frames", out_dir / "figures", out_dir / "warp", out_dir / "analysis"


def frame_key(plan: Plan, variant: str) -> str:
    """What a frame file must carry to be reused: the plan's render key and the variant."""
    return config_hash({"render": plan.render_key, "variant": variant})


def onion_key(plan: Plan, frame_key_: str) -> str:
    """What the onion-skin still must carry to be reused: the frames' key (motion, warp, view,
    camera, scene, render settings, variant), its own settings and the frame range it spans."""
    o = plan.config.outputs.onion_skin
    return config_hash(
        {
            "frames": frame_key_,
            "onion": o.model_dump(mode="json", exclude={"enabled"}),
            "range": [int(plan.frames[0]), int(plan.frames[-1])],
        }
    )


def done_frames(plan: Plan, files: FrameFiles, key: str, plate: str | None = None) -> set[int]:
    """Frames whose files exist and carry ``key`` (and ``plate``; complete by construction:
    writes are atomic)."""
    if plate == UNPROVEN:
        return set()
    return {j for j in map(int, plan.frames) if files.done(j, key, plate)}


UNPROVEN = "unproven"  # frames on a plate the store cannot show: rendered again, never reused


def plate_to_match(plan: Plan, choice: VariantChoice) -> str | None:
    """The checksum of the plates a reused frame must have been composited on: None for full
    frames; :data:`UNPROVEN` when the store on this machine does not hold them whole (pruned,
    found bad, or made elsewhere), since a frame can then not be shown to be on the plate the
    run would use."""
    job = plan.job
    if job.plate is None or not job.plate.used:
        return None
    return stored_checksum(job, PlateStore.default(), choice.variant, choice.llvm_path) or UNPROVEN


def prepare(plan: Plan, choice: VariantChoice, out_dir: Path, force: bool, fence: Fence | None = None) -> Prepared:
    """Clear what an earlier run left unfinished in ``out_dir`` and find what is still to do
    (everything with ``force``). The caller holds the folder's lock (its ``fence``)."""
    files = FrameFiles(out_dir / "frames", plan.config.outputs.frames.exr)
    files.folder.mkdir(parents=True, exist_ok=True)
    if atomic.remove_partials(*run_folders(out_dir)):
        log.info("removed unfinished files of an interrupted run")
    key = frame_key(plan, choice.variant)
    forget_other_run(plan, out_dir)
    # the store's strips are checked here, once, before any worker reads them (a bad one is
    # removed with one warning, not one per worker)
    plate = plate_to_match(plan, choice)
    done = frozenset() if force else frozenset(done_frames(plan, files, key, plate))
    o_key = onion_key(plan, key)
    onion = plan.config.outputs.onion_skin.enabled
    if onion and not force and carries_key(out_dir / "figures" / "onion_skin.png", o_key):
        onion = False  # the same still as last time
    warn_gif_memory(plan)
    return Prepared(plan, choice, out_dir, files, key, [int(j) for j in plan.frames], done, o_key, onion, plate, fence)


def forget_other_run(plan: Plan, out_dir: Path) -> None:
    """Remove the manifest, report, MP4 and GIF of an earlier run with another config."""
    manifest = out_dir / MANIFEST
    try:
        same = read_summary(out_dir).config_hash == plan.loaded.hash()
    except FileNotFoundError:  # none yet
        same = True
    except (OSError, ValueError):  # unreadable, or not a manifest: nothing to trust
        same = False
    if not same:
        for p in (manifest, out_dir / REPORT, out_dir / f"{plan.name}.mp4", out_dir / f"{plan.name}.gif"):
            p.unlink(missing_ok=True)
        log.info("removed the manifest, report, video and GIF of an earlier run with another config")


def warn_gif_memory(plan: Plan) -> None:
    n_gif, gif_bytes = gif_frames_bytes(plan)
    if gif_bytes > GIF_MEMORY_WARNING:
        log.warning(
            "the GIF keeps its %d frames in memory until the end (up to %.1f GB); lower outputs.gif.fps or "
            "outputs.gif.width, render fewer frames, or set outputs.gif: false",
            n_gif,
            gif_bytes / 1e9,
        )
