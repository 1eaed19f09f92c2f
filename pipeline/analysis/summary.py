"""A warp's effect in numbers a report can quote: contacts, skate and peak speeds, original vs warped."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.analysis.contacts import Contact, foot_contacts
from pipeline.analysis.contacts import feet as find_feet
from pipeline.kinematics.fk import Poses
from pipeline.timewarp.timemap import TimeMap

SUMMARY = [
    "motion",
    "foot",
    "contacts",
    "mean_contact_s",
    "skate_cm",
    "skate_per_contact_cm",
    "peak_bone",
    "peak_speed_ms",
    "peak_at_s",
    "max_angular_accel",
    "max_angular_jerk",
]
KEYS = ["input_frame", "input_s", "output_frame", "output_s", "speed_before", "speed_after"]
CONTACTS = ["motion", "foot", "start_frame", "end_frame", "start_s", "end_s", "skate_cm"]


def contact_rows(label: str, contacts: list[Contact], fps: float) -> list[dict]:
    """One row per contact: for ``analysis/contacts.csv``."""
    return [
        {
            "motion": label,
            "foot": c.foot,
            "start_frame": c.start,
            "end_frame": c.end,
            "start_s": round(c.start / fps, 4),
            "end_s": round(c.end / fps, 4),
            "skate_cm": round(100 * c.skate_m, 2),
        }
        for c in contacts
    ]


def summary_rows(label: str, contacts: list[Contact], fps: float, feet: list[str] | None = None) -> list[dict]:
    """Per foot (``feet``, default those with contacts): how many contacts, how long on average,
    how far the foot slid while planted; a foot that never touched the ground has a row of zeros."""
    rows = []
    for foot in feet if feet is not None else sorted({c.foot for c in contacts}):
        mine = [c for c in contacts if c.foot == foot]
        skate = 100 * sum(c.skate_m for c in mine)
        mean_s = float(np.mean([(c.end - c.start + 1) / fps for c in mine])) if mine else 0.0
        rows.append(
            {
                "motion": label,
                "foot": foot,
                "contacts": len(mine),
                "mean_contact_s": round(mean_s, 3),
                "skate_cm": round(skate, 2),
                "skate_per_contact_cm": round(skate / len(mine), 2) if mine else 0.0,
            }
        )
    return rows


def peak_speed(poses: Poses) -> tuple[str, float, float]:
    """The fastest bone end of the clip: its name, its speed (m/s) and when (s)."""
    if poses.n_frames < 2:
        return "", 0.0, 0.0
    speed = np.linalg.norm(np.gradient(poses.end, axis=0), axis=2) * poses.fps  # (F, J)
    f, j = np.unravel_index(int(np.argmax(speed)), speed.shape)
    return poses.skeleton.bone_names[j], float(speed[f, j]), float(f / poses.fps)


def angular_extremes(poses: Poses) -> tuple[float, float]:
    """The largest angular acceleration (rad/s^2) and jerk (rad/s^3) of any bone's world
    rotation over the clip: where a linear warp's kinks show (a smooth curve has none)."""
    if poses.n_frames < 4:
        return 0.0, 0.0
    q = poses.orientation
    dot = np.abs(np.sum(q[1:] * q[:-1], axis=-1)).clip(0.0, 1.0)
    omega = 2.0 * np.arccos(dot) * poses.fps  # (F-1, J) rad/s
    accel = np.diff(omega, axis=0) * poses.fps
    jerk = np.diff(accel, axis=0) * poses.fps
    return float(np.abs(accel).max()), float(np.abs(jerk).max())


def foot_indices(poses: Poses, feet: dict[str, list[str]]) -> dict[str, list[int]]:
    """Each named foot's bone indices in ``poses``' skeleton."""
    return {foot: [poses.skeleton.index[b] for b in bones] for foot, bones in feet.items()}


def key_rows(tm: TimeMap) -> list[dict]:
    """Per interior key: where its input frame lands in the output, and the playback speed over
    the output frame step just before it and just after it (they differ at a linear warp's kink)."""
    rows = []
    for old, at in tm.key_frames():
        rows.append(
            {
                "input_frame": old,
                "input_s": round(old / tm.fps_in, 4),
                "output_frame": round(at, 3),
                "output_s": round(at / tm.fps_out, 4),
                **_speeds_around(tm, at),
            }
        )
    return rows


def _speeds_around(tm: TimeMap, at: float) -> dict[str, float]:
    """The speed over the whole output step ending at or before ``at``, and the one starting at
    or after it (one-sided, so that neither straddles the key)."""
    last = tm.n_output - 1
    if last < 1:
        return {"speed_before": 1.0, "speed_after": 1.0}
    before = int(np.clip(np.floor(at), 1, last))
    after = int(np.clip(np.ceil(at), 0, last - 1))
    scale = tm.fps_out / tm.fps_in
    return {
        "speed_before": round(float(tm.times[before] - tm.times[before - 1]) * scale, 4),
        "speed_after": round(float(tm.times[after + 1] - tm.times[after]) * scale, 4),
    }


@dataclass(frozen=True)
class Analysis:
    """What :func:`analyse` found, by motion label (``original``, ``warped``)."""

    feet: tuple[str, ...]  # the feet looked at, in order (the gait figure's rows)
    contacts: dict[str, list[Contact]]
    contact_rows: list[dict]  # :data:`CONTACTS` columns, every contact of every motion
    summary_rows: list[dict]  # :data:`SUMMARY` columns, per motion and foot


def analyse(motions: dict[str, Poses], up_axis: int = 1, feet: dict[str, list[str]] | None = None) -> Analysis:
    """Every contact of each labelled motion, and per foot its count, duration and skate beside
    the motion's peak speed and its largest angular acceleration and jerk. ``feet``: each foot's
    bone names (default: found by name, :func:`~pipeline.analysis.contacts.feet`)."""
    contacts, summary, found_by, labels = [], [], {}, {}
    for label, poses in motions.items():
        bones = foot_indices(poses, feet) if feet is not None else find_feet(poses.skeleton.bone_names)
        labels.update(dict.fromkeys(bones))
        found = found_by[label] = foot_contacts(poses, up_axis, bones)
        contacts += contact_rows(label, found, poses.fps)
        bone, speed, at = peak_speed(poses)
        accel, jerk = angular_extremes(poses)
        peak = {
            "peak_bone": bone,
            "peak_speed_ms": round(speed, 3),
            "peak_at_s": round(at, 3),
            "max_angular_accel": round(accel, 1),
            "max_angular_jerk": int(round(jerk)),
        }
        rows = summary_rows(label, found, poses.fps, list(bones)) or [{"motion": label, "foot": "-", "contacts": 0}]
        summary += [{**r, **peak} for r in rows]
    return Analysis(tuple(labels), found_by, contacts, summary)
