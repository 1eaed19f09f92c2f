"""What the renderer is asked to draw: a render-facing description of a run, built by the plan.

The frame renderer and the onion skin read only this, never the config or the plan, so that
``render/`` sits below ``jobs/`` (which builds it) and any backend that can carry a
:class:`RenderJob` to a worker can render its frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.geometry.capsules import CapsuleRig
from pipeline.kinematics.fk import Poses
from pipeline.rendering.camera import CameraPath, project
from pipeline.rendering.look import Look
from pipeline.rendering.plate import PlatePlan
from pipeline.rendering.settings import RenderSettings

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Figure:
    """One skeleton in a scene: its poses at every output frame and how it is drawn."""

    key: str  # "original" or "warped"
    title: str
    color: RGB  # linear RGB
    opacity: float  # below 1: see-through
    poses: Poses  # one per output frame, metres, Y up
    shown: NDArray[np.float64]  # (n_output,) the input frame row it shows at each output frame
    held: NDArray[np.bool_]  # (n_output,) past its motion's end: holding its last pose


@dataclass(frozen=True)
class RenderJob:
    """The scenes of every output frame and how to render them.

    ``scenes`` is a list of scenes, each a list of figures: side by side, two scenes of one
    figure; overlay, one of two; single, one of one. Frame ``j`` renders with seed ``seed + j``.
    """

    scenes: list[list[Figure]]
    rig: CapsuleRig
    ground: float  # height of the floor, metres
    cameras: list[CameraPath]  # one per scene
    look: Look
    settings: RenderSettings  # of one scene (a panel's width in side by side)
    fps: float  # output frames per second
    n_output: int
    frames: NDArray[np.int64]  # the output frames a run renders
    key_frames: tuple[float, ...]  # output frames where the warp's keys land
    seed: int
    denoise: bool
    counter: bool  # draw a frame counter
    plate: PlatePlan | None = None  # plates and windows, or full frames (pipeline.rendering.plate)


def subject_box(job: RenderJob, frames, margin: float = 0.12) -> tuple[int, int, int, int]:
    """The part of a panel, ``(x0, x1, y0, y1)`` in pixels, that the figures occupy in output
    ``frames`` (their projected joints with a margin), clear of the title and the counter: the
    crop of a contact sheet's cells."""
    w, h = job.settings.width, job.settings.height
    pts = []
    for scene, cam in zip(job.scenes, job.cameras):
        for p in scene:
            for j in frames:
                pts.append(project(cam, int(j), np.concatenate([p.poses.start[j], p.poses.end[j]]), w, h))
    pts = np.concatenate(pts)
    pts = pts[np.isfinite(pts).all(axis=1)]
    (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
    pad = margin * max(x1 - x0, y1 - y0) + 0.08 * h
    x0, x1 = int(max(0, x0 - pad)), int(min(w, x1 + pad))
    y0, y1 = int(max(0.1 * h, y0 - pad)), int(min(0.92 * h, y1 + pad))
    return (x0, x1, y0, y1) if x1 - x0 > 8 and y1 - y0 > 8 else (0, w, 0, h)
