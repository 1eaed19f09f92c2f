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
from pipeline.render.camera import CameraPath
from pipeline.render.settings import RenderSettings
from pipeline.render.templates import SceneTemplate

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
    template: SceneTemplate
    settings: RenderSettings  # of one scene (a panel's width in side by side)
    fps: float  # output frames per second
    n_output: int
    frames: NDArray[np.int64]  # the output frames a run renders
    key_frames: tuple[float, ...]  # output frames where the warp's keys land
    seed: int
    denoise: bool
    counter: bool  # draw a frame counter
