"""Capsule radii per bone: sensible defaults scaled to the skeleton, with overrides.

Defaults are fractions of the skeleton's standing height, chosen by bone name (CMU, BioVision
and Mixamo-style names are recognised; anything else gets the default fraction). Users override
by exact name or by a shell-style pattern (``"*finger*": 0.008``), in metres.
"""

from __future__ import annotations

import fnmatch
import re

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.motion import Motion
from pipeline.mocap.skeleton import Skeleton

# (regex on the lower-case bone name, radius as a fraction of standing height); first match wins
DEFAULT_FRACTIONS: tuple[tuple[str, float], ...] = (
    (r"head", 0.050),
    (r"neck", 0.024),
    (r"thumb|finger|index|middle|ring|pinky", 0.010),
    (r"hand|wrist|palm", 0.014),
    (r"toe", 0.015),
    (r"foot|ankle", 0.020),
    (r"clavicle|collar|shoulder", 0.020),
    (r"forearm|radius|lowarm|lowerarm|ulna|elbow", 0.019),
    (r"humerus|uparm|upperarm|arm", 0.024),
    (r"hipjoint|hips?\d*$|pelvis", 0.034),
    (r"upleg|upperleg|femur|thigh", 0.033),
    (r"tibia|lowleg|lowerleg|shin|knee|leg", 0.026),
    (r"back|spine|thorax|chest|torso|abdomen|waist", 0.048),
)
DEFAULT_FRACTION = 0.020


def standing_height(skeleton: Skeleton, up_axis: int = 1) -> float:
    """Extent of the rest pose along the up axis, metres (at least 1 cm). A BVH rest pose need
    not stand (Bandai Namco's lies along +X), so there it is the largest extent along any axis."""
    rest = forward_kinematics(Motion.rest(skeleton)).end[0]
    if skeleton.bvh is not None:
        return float(max(np.ptp(rest, axis=0).max(), 0.01))
    return float(max(np.ptp(rest[:, up_axis]), np.ptp(rest, axis=0).max() * 0.25, 0.01))


def default_radius_fraction(name: str) -> float:
    """The fraction for a bone name; a BVH segment bone (``"LeftUpLeg>LeftLeg"``) is its joint's limb."""
    low = name.split(">")[0].lower()
    for pattern, fraction in DEFAULT_FRACTIONS:
        if re.search(pattern, low):
            return fraction
    return DEFAULT_FRACTION


def bone_radii(
    skeleton: Skeleton,
    overrides: dict[str, float] | None = None,
    scale: float = 1.0,
    up_axis: int = 1,
) -> NDArray[np.float64]:
    """``(J,)`` capsule radius of every bone in metres (the root's is its joint sphere's).

    ``overrides`` maps bone names or fnmatch patterns to radii in metres; later entries win over
    earlier ones, and exact names over patterns. ``scale`` multiplies the defaults only.
    """
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"expected a positive radius scale, got {scale}")
    height = standing_height(skeleton, up_axis)
    radii = np.array([default_radius_fraction(n) * height * scale for n in skeleton.bone_names])
    for key, value in (overrides or {}).items():
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"expected a positive radius in metres for {key!r}, got {value}", key=f"view.radii.{key}")
        hits = [j for j, n in enumerate(skeleton.bone_names) if fnmatch.fnmatchcase(n, key)]
        if not hits:
            raise InputError(
                f"no bone matches {key!r} (bones: {', '.join(skeleton.bone_names[1:6])}, ...)", key=f"view.radii.{key}"
            )
        if not any(c in key for c in "*?["):
            continue  # exact names last, below
        radii[hits] = value
    for key, value in (overrides or {}).items():
        if key in skeleton.index:
            radii[skeleton.index[key]] = value
    return radii
