"""Stage 3: time warping. A warp is a :class:`TimeMap` (output frame -> input time) built from
keys, a speed, a frame rate or a DTW alignment; :func:`resample` evaluates a motion at those times
(slerp on rotations, lerp on translations)."""

from pipeline.timewarp.dtw import Alignment, align
from pipeline.timewarp.resample import resample
from pipeline.timewarp.spec import WarpSpec, build_timemap, retime, warp_motion
from pipeline.timewarp.timemap import TimeMap, from_keys, identity, parse_key

__all__ = [
    "Alignment",
    "TimeMap",
    "WarpSpec",
    "align",
    "build_timemap",
    "from_keys",
    "identity",
    "parse_key",
    "resample",
    "retime",
    "warp_motion",
]
