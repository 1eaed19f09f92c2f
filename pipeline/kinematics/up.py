"""Which way is up in a motion whose file does not say (BVH): the axis along which the figure
is tallest in most frames."""

from __future__ import annotations

import numpy as np

from pipeline.kinematics.fk import Poses

UP_AXES = {"y": 1, "z": 2}


def guess_up(poses: Poses, samples: int = 64) -> tuple[str, str]:
    """``"y"`` or ``"z"``, and a sentence saying why: the one of the two along which the
    figure's joints spread furthest, in the median of ``samples`` frames spread over the clip.
    A standing or walking body is taller than it is wide or deep; the rest pose may not be
    standing at all (Bandai Namco's lies along +X), so frames of the motion decide. The spread
    is between the 10th and 90th percentiles, so that a joint left behind (a fixed root above
    the hips, as Bandai Namco's) does not count as the body's size."""
    rows = np.unique(np.linspace(0, poses.n_frames - 1, min(samples, poses.n_frames)).round().astype(np.int64))
    points = np.concatenate([poses.start[rows], poses.end[rows]], axis=1)  # (S, 2J, 3)
    low, high = np.percentile(points, [10, 90], axis=1)  # (S, 3) each
    extent = np.median(high - low, axis=0)  # (3,) metres
    up = "z" if extent[2] > extent[1] else "y"
    return (
        up,
        f"up guessed: {up} (the middle 80 % of the joints span {extent[1]:.2f} m along Y, {extent[2]:.2f} m along Z)",
    )
