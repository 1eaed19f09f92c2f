"""A warp as data: what the CLI flags and the YAML ``warp`` section describe.

``WarpSpec`` holds either keys (with a curve, an output length, a speed and an output frame
rate) or a reference motion to align to by DTW (then speed and rate apply on top).
:func:`warp_motion` turns it into the resampled motion and its time map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import InputError
from pipeline.mocap.motion import Motion
from pipeline.timewarp.dtw import align
from pipeline.timewarp.resample import INTERPOLATIONS, resample
from pipeline.timewarp.timemap import CURVES, TimeMap, from_keys, parse_key, uniform_steps


@dataclass(frozen=True)
class WarpSpec:
    """How to retime a motion: valid values, every field given. The config's warp model holds
    the defaults and ranges; :func:`pipeline.config.warp_model.warp_spec` builds one from them.

    Attributes
    ----------
    keys : tuple of (old, new)
        0-based frame rows: input frame ``old`` shows at output frame ``new``.
    curve : {"linear", "smooth"}
    frames : int, optional
        Output length before ``speed``/``fps`` (default: the input's).
    speed : float
        Global playback speed.
    fps : float, optional
        Output frame rate (default: the input's).
    pin_ends : bool
        Keep 0 -> 0 and last -> last.
    interpolation : {"linear", "cubic"}
        slerp/lerp, or squad/Catmull-Rom.
    align_to : Motion, optional
        Reference motion for DTW (instead of keys); the output has its frame count and rate.
    band, max_slope, weights, heading_invariant, up_axis :
        DTW options, see :func:`pipeline.timewarp.dtw.align`.
    """

    keys: tuple[tuple[int, int], ...]
    curve: str
    frames: int | None
    speed: float
    fps: float | None
    pin_ends: bool
    interpolation: str
    align_to: Motion | None
    band: int | None
    max_slope: int
    weights: dict[str, float]
    heading_invariant: bool
    up_axis: int  # the motion's up axis for DTW's heading: 1 (Y) or 2 (Z)

    def __post_init__(self) -> None:
        keys = tuple(parse_key(k) if isinstance(k, str) else (int(k[0]), int(k[1])) for k in self.keys)
        object.__setattr__(self, "keys", keys)
        if self.curve not in CURVES:
            raise InputError(f"expected warp curve 'linear' or 'smooth', got {self.curve!r}")
        if self.interpolation not in INTERPOLATIONS:
            raise InputError(f"expected interpolation 'linear' or 'cubic', got {self.interpolation!r}")
        if self.align_to is not None and (keys or self.frames is not None):
            raise InputError("a warp aligns to a reference motion or follows keys/frames, not both")

    @property
    def is_identity(self) -> bool:
        return (
            not self.keys and self.frames is None and self.speed == 1.0 and self.fps is None and self.align_to is None
        )


def build_timemap(spec: WarpSpec, motion: Motion) -> TimeMap:
    """The time map ``spec`` describes for ``motion``."""
    if spec.align_to is None:
        return from_keys(
            spec.keys, motion.n_frames, spec.frames, spec.curve, spec.pin_ends, spec.speed, motion.fps, spec.fps
        )
    tm = align(
        motion, spec.align_to, spec.band, spec.max_slope, spec.weights, spec.heading_invariant, spec.up_axis
    ).timemap
    return retime(tm, spec.speed, spec.fps)


def retime(tm: TimeMap, speed: float = 1.0, fps_out: float | None = None) -> TimeMap:
    """Play a time map at another speed and frame rate (linear between its samples)."""
    fps_out = tm.fps_out if fps_out is None else float(fps_out)
    if speed == 1.0 and fps_out == tm.fps_out:
        return tm
    if not (np.isfinite(speed) and speed > 0 and np.isfinite(fps_out) and fps_out > 0):
        raise InputError(f"expected a positive speed and frame rate, got {speed} and {fps_out}")
    u = uniform_steps(tm.n_output, speed * tm.fps_out / fps_out, f"speed {speed:g}, {tm.fps_out:g} -> {fps_out:g} fps")
    times = np.interp(u, np.arange(tm.n_output), tm.times)
    return TimeMap(times, tm.n_input, tm.fps_in, fps_out, tm.keys, tm.curve)


def warp_motion(motion: Motion, spec: WarpSpec) -> tuple[Motion, TimeMap]:
    """The warped motion and the time map that made it."""
    tm = build_timemap(spec, motion)
    return resample(motion, tm, spec.interpolation), tm
