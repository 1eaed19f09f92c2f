"""A motion: every channel of every frame as one dense array, on a skeleton."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.mocap.skeleton import Skeleton

DEFAULT_FPS = 120.0
"""AMC files carry no frame rate; CMU and HDM05 capture at 120 Hz."""


@dataclass(frozen=True, eq=False)
class Motion:
    """Channels of a skeleton over time.

    Attributes
    ----------
    skeleton : Skeleton
        The bones the channels drive.
    channels : (F, C) float64
        Frame rows, channels in ``skeleton`` layout (each bone's dofs in its file order);
        rotations in radians, translations and length changes in metres.
    frame_ids : (F,) int64
        The frame numbers the AMC gave (CMU starts at 1; other files start elsewhere). Frame
        *rows* (0 .. F-1) are what time maps and warps count in.
    fps : float
        Frames per second (not stored in AMC files; 120 by default).
    source : str
        Where it came from, for messages.
    """

    skeleton: Skeleton
    channels: NDArray[np.float64]
    frame_ids: NDArray[np.int64]
    fps: float = DEFAULT_FPS
    source: str = "<memory>"

    def __post_init__(self) -> None:
        ch = self.channels
        if not (isinstance(ch, np.ndarray) and ch.dtype == np.float64 and ch.flags.owndata and not ch.flags.writeable):
            ch = np.array(ch, dtype=np.float64, copy=True)  # a read-only array that owns its data is handed over
        if ch.ndim != 2 or ch.shape[1] != self.skeleton.n_channels:
            raise ValueError(f"expected channels of shape (F, {self.skeleton.n_channels}), got {ch.shape}")
        ids = np.array(self.frame_ids, dtype=np.int64, copy=True).reshape(-1)
        if len(ids) != len(ch):
            raise ValueError(f"expected {len(ch)} frame ids, got {len(ids)}")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"expected a positive frame rate, got {self.fps}")
        ch.setflags(write=False)
        ids.setflags(write=False)
        object.__setattr__(self, "channels", ch)
        object.__setattr__(self, "frame_ids", ids)
        object.__setattr__(self, "fps", float(self.fps))

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return len(self.channels)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last frame, seconds."""
        return max(self.n_frames - 1, 0) / self.fps

    def bone_channels(self, bone: int | str) -> NDArray[np.float64]:
        """``(F, n_dof)`` channels of one bone, in its dof order (a read-only view)."""
        return self.channels[:, self.skeleton.channel_slice(bone)]

    def root_translation_m(self) -> NDArray[np.float64]:
        """``(F, 3)`` the root's TX TY TZ channels (zero where the root lacks one), metres."""
        idx = self.skeleton.translation_channels[0]
        out = np.zeros((self.n_frames, 3))
        have = idx >= 0
        out[:, have] = self.channels[:, idx[have]]
        return out

    def replace(self, **changes) -> Motion:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def rest(cls, skeleton: Skeleton, n_frames: int = 1, fps: float = DEFAULT_FPS) -> Motion:
        """All channels zero: the rest pose, ``n_frames`` times."""
        return cls(skeleton, np.zeros((n_frames, skeleton.n_channels)), np.arange(1, n_frames + 1), fps)
