"""Foot contacts and foot skate, from world joint positions (pure numpy).

A foot is the points of its bones whose names say foot, toe or ankle (``lfoot``, ``ltoes`` in
CMU skeletons; ``LeftFoot``, ``LeftToeBase`` and their End Sites in BVH), on the side the name
says (``l``/``left``, ``r``/``right``); its points are those bones' starts and ends (ankle,
ball, toe tip). Its height is its lowest point's, above the ground *near that moment*:
the lower foot's height at its 10th percentile within a second either side, since a capture's
floor is rarely level (a CMU walk's floor rises 4 cm over three seconds) and a glitch of a few
frames is no floor (07_05's right foot dips 6 cm below it for eight frames). Its speed is its slowest point's
across the ground: the heel is planted at heel strike, the toe at push-off. A foot is in contact
while its height is under :data:`HEIGHT_M` and its speed under :data:`SPEED_MS`, and leaves at
1.5 times either (hysteresis); gaps shorter than :data:`MERGE_GAP_S` are closed and contacts
shorter than :data:`MIN_CONTACT_S` dropped, so noise does not flicker a contact on and off.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.filters import running_percentile
from pipeline.kinematics.fk import Poses

HEIGHT_M = 0.05  # above the local ground: a foot flat on the floor has its lowest point within this
SPEED_MS = 0.30  # across the ground: a planted foot hardly moves; a swinging one moves at 2-5 m/s
LEAVE = 1.5  # a contact ends at 1.5 times either threshold
MIN_CONTACT_S = 0.10
MERGE_GAP_S = 0.10
GROUND_WINDOW_S = 1.0  # either side: how far the local ground looks for the lowest foot point
GROUND_PERCENTILE = 10  # of the lower foot's height in that window: a glitch of a few frames is not the floor

_FOOT = re.compile(r"foot|toe|ankle")


@dataclass(frozen=True)
class Contact:
    foot: str  # "left" or "right"
    start: int  # first frame row in contact
    end: int  # last frame row in contact (inclusive)
    skate_m: float  # how far the foot slid across the ground meanwhile, metres


def side(name: str) -> str | None:
    """``"left"``/``"right"`` from a bone name: ``lfoot``, ``LeftToeBase``, ``Toe_L``,
    ``mixamorig:RightFoot>End``."""
    low = name.split(">")[0].split(":")[-1].lower()
    for word, letter in (("left", "l"), ("right", "r")):
        if word in low or re.match(rf"{letter}(?=foot|toe|ankle|[_.\s-])", low) or re.search(rf"[_.\s-]{letter}$", low):
            return word
    return None


def feet(bone_names: tuple[str, ...]) -> dict[str, list[int]]:
    """Each foot's bones (their end points are its points), by name."""
    out: dict[str, list[int]] = {}
    for j, name in enumerate(bone_names):
        s = side(name)
        if s and _FOOT.search(name.split(">")[-1].lower() if ">" in name else name.lower()):
            out.setdefault(s, []).append(j)
    return out


def foot_points(poses: Poses, bones: list[int]) -> NDArray[np.float64]:
    """``(F, P, 3)`` a foot's points: its bones' starts and ends, metres."""
    return np.concatenate([poses.start[:, bones], poses.end[:, bones]], axis=1)


def foot_state(poses: Poses, foot_bones: dict[str, list[int]], up_axis: int = 1):
    """Per foot: ``(F,)`` height above the local ground and ``(F,)`` speed across it (see the
    module docstring), and ``(F, P, 3)`` its points."""
    points = {f: foot_points(poses, bones) for f, bones in foot_bones.items()}
    lowest = {f: p[..., up_axis].min(axis=1) for f, p in points.items()}
    window = 2 * max(1, int(round(GROUND_WINDOW_S * poses.fps))) + 1
    floor = np.min(list(lowest.values()), axis=0)
    ground = running_percentile(floor, GROUND_PERCENTILE, window)
    out = {}
    for f, p in points.items():
        flat = np.delete(p, up_axis, axis=2)  # (F, P, 2)
        speed = np.linalg.norm(np.gradient(flat, axis=0), axis=2).min(axis=1) * poses.fps
        out[f] = (lowest[f] - ground, speed, p)
    return out


def _hysteresis(height: NDArray, speed: NDArray) -> NDArray[np.bool_]:
    """In contact from a frame under both thresholds until a frame over 1.5 times either: a
    frame is in contact when the last frame that could start one comes after the last that
    ends one (every start frame is also a stay frame, so the two never coincide)."""
    on = (height < HEIGHT_M) & (speed < SPEED_MS)
    stay = (height < LEAVE * HEIGHT_M) & (speed < LEAVE * SPEED_MS)
    frame = np.arange(len(on))
    last_on = np.maximum.accumulate(np.where(on, frame, -1))
    last_off = np.maximum.accumulate(np.where(stay, -1, frame))
    return last_on > last_off


def intervals(mask: NDArray[np.bool_], merge: int = 0) -> list[tuple[int, int]]:
    """``(start, end)`` inclusive runs of True, runs closer than ``merge`` frames joined."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    runs = list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))
    joined: list[tuple[int, int]] = []
    for a, b in runs:
        if joined and a - joined[-1][1] - 1 < merge:
            joined[-1] = (joined[-1][0], b)
        else:
            joined.append((a, b))
    return joined


def foot_contacts(poses: Poses, up_axis: int = 1, foot_bones: dict[str, list[int]] | None = None) -> list[Contact]:
    """Every contact of every foot, in time order (see the module docstring)."""
    foot_bones = feet(poses.skeleton.bone_names) if foot_bones is None else foot_bones
    if not foot_bones or poses.n_frames < 2:
        return []
    shortest = max(1, int(round(MIN_CONTACT_S * poses.fps)))
    gap = int(round(MERGE_GAP_S * poses.fps))
    out = []
    for f, (height, speed, points) in foot_state(poses, foot_bones, up_axis).items():
        for a, b in intervals(_hysteresis(height, speed), gap):
            if b - a + 1 >= shortest:
                out.append(Contact(f, int(a), int(b), skate(points[a : b + 1], up_axis)))
    return sorted(out, key=lambda c: (c.start, c.foot))


def skate(points: NDArray[np.float64], up_axis: int = 1) -> float:
    """How far a planted foot slid, metres: the path across the ground of its slowest point,
    frame by frame (``points`` ``(n, P, 3)`` over the contact)."""
    flat = np.delete(points, up_axis, axis=2)
    steps = np.linalg.norm(np.diff(flat, axis=0), axis=2)  # (n - 1, P)
    return float(steps.min(axis=1).sum()) if len(steps) else 0.0
