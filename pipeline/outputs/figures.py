"""Plots for reports: the warp curve, a joint's speed and the feet's contacts, original vs warped (matplotlib, Agg).

Figures are built on ``matplotlib.figure.Figure`` directly (no pyplot, no global state) and
saved atomically in each requested format (png, pdf, svg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from pipeline import atomic
from pipeline.analysis.summary import Analysis
from pipeline.errors import InputError
from pipeline.kinematics.fk import Poses
from pipeline.timewarp.timemap import TimeMap

BLUE, ORANGE, GREY = "#3a73cc", "#e5852a", "#888888"


def key_output_times(tm: TimeMap) -> list[tuple[int, float, float]]:
    """``(old, input time s, output time s)`` of each interior key of a keyed map."""
    return [(old, old / tm.fps_in, j / tm.fps_out) for old, j in tm.key_frames()]


def warp_curve_figure(tm: TimeMap, title: str = "") -> Figure:
    """Input time shown at each output time (with the identity and the keys), and the speed."""
    fig = Figure(figsize=(7.0, 5.0))
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    t_out = np.arange(tm.n_output) / tm.fps_out
    t_in = tm.times / tm.fps_in
    top.plot(t_out, t_in, color=ORANGE, lw=2, label=f"warp ({tm.curve})")
    end = max(t_out[-1], t_in[-1])
    top.plot([0, end], [0, end], ls="--", color=GREY, lw=1, label="unchanged")
    for old, ti, to in key_output_times(tm):
        top.plot([to], [ti], "o", color="black", ms=5)
        top.annotate(f"input frame {old}", (to, ti), textcoords="offset points", xytext=(6, -12), fontsize=8)
    top.set_ylabel("input time shown (s)")
    top.set_xlim(0, t_out[-1] or 1.0)
    top.set_ylim(0, t_in[-1] * 1.02 or 1.0)
    top.grid(alpha=0.3)
    top.legend(loc="upper left", frameon=False)
    top.set_title(title or "Time warp: which moment of the input each output frame shows")
    bottom.plot(t_out, tm.speed(), color=ORANGE, lw=1.5)
    bottom.axhline(1.0, color=GREY, ls="--", lw=1)
    bottom.set_ylabel("speed (x)")
    bottom.set_xlabel("output time (s)")
    bottom.grid(alpha=0.3)
    return fig


def joint_speed(poses: Poses, bone: str) -> NDArray[np.float64]:
    """``(F,)`` speed of a bone's end point in m/s (central differences)."""
    j = poses.skeleton.index[bone]
    p = poses.end[:, j]
    if len(p) < 2:
        return np.zeros(len(p))
    return np.linalg.norm(np.gradient(p, axis=0), axis=1) * poses.fps


def fastest_hand(poses: Poses) -> str:
    """The wrist or hand bone with the highest peak speed (the punching one)."""
    names = [n for n in poses.skeleton.bone_names if any(k in n.lower() for k in ("wrist", "hand"))]
    if not names:
        names = [n for n in poses.skeleton.bone_names if n != "root"]
    return max(names, key=lambda n: float(joint_speed(poses, n).max()))


def joint_speed_figure(original: Poses, warped: Poses, bone: str, tm: TimeMap, labels=("original", "warped"),
                       contacts: Analysis | None = None) -> Figure:
    """Speed of ``bone`` over time in the original and the warped motion, keys marked; with
    ``contacts``, each motion's foot contacts as bands below, on the same time axis."""
    if bone not in original.skeleton.index:
        raise InputError(f"unknown bone {bone!r} for the joint-speed plot")
    bands = contacts is not None and bool(contacts.feet)
    fig = Figure(figsize=(7.0, 3.6 + (0.25 * 2 * len(contacts.feet) if bands else 0)))
    if bands:
        ax, strip = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3.6, 0.3 * 2 * len(contacts.feet)]})
    else:
        ax, strip = fig.subplots(), None
    so, sw = joint_speed(original, bone), joint_speed(warped, bone)
    to, tw = np.arange(len(so)) / original.fps, np.arange(len(sw)) / warped.fps
    ax.plot(to, so, color=BLUE, lw=1.6, label=labels[0])
    ax.plot(tw, sw, color=ORANGE, lw=1.6, label=labels[1])
    peak = max(so.max(), sw.max())
    _mark_keys(ax, tm, peak)
    for t, s, c in ((to, so, BLUE), (tw, sw, ORANGE)):
        k = int(np.argmax(s))
        ax.plot([t[k]], [s[k]], "v", color=c, ms=6)
    ax.set_xlabel("" if bands else "time (s)")
    ax.set_ylabel(f"{bone} speed (m/s)")
    ax.set_ylim(0, peak * 1.22 if peak > 0 else 1.0)  # a motion that never moves this joint: a flat line at 0
    ax.set_xlim(0, max(to[-1], tw[-1]) or 1.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", frameon=False)
    ax.set_title(f"Speed of {bone}: original vs warped")
    if bands:
        _contact_bands(strip, contacts, {"original": original.fps, "warped": warped.fps}, labels)
    return fig


def _mark_keys(ax, tm: TimeMap, peak: float) -> None:
    """Each key's input time (blue) and output time (orange), an arrow from one to the other."""
    for old, ti, tout in key_output_times(tm):
        ax.axvline(ti, color=BLUE, ls=":", lw=1)
        ax.axvline(tout, color=ORANGE, ls=":", lw=1)
        ax.annotate("", xy=(tout, peak * 1.06), xytext=(ti, peak * 1.06),
                    arrowprops={"arrowstyle": "->", "color": "black", "lw": 1})
        ax.annotate(f"frame {old}: {ti:.2f} s -> {tout:.2f} s", ((ti + tout) / 2, peak * 1.06),
                    textcoords="offset points", xytext=(0, 4), ha="center", va="bottom", fontsize=8)


def _contact_bands(ax, found: Analysis, fps: dict[str, float], labels) -> None:
    """One row per motion and foot (original's first), a bar while the foot is planted."""
    rows = [(motion, foot) for motion in ("original", "warped") for foot in found.feet]
    for row, (motion, foot) in enumerate(rows):
        spans = [(c.start / fps[motion], (c.end - c.start + 1) / fps[motion])
                 for c in found.contacts.get(motion, []) if c.foot == foot]
        ax.broken_barh(spans, (row - 0.35, 0.7), color=BLUE if motion == "original" else ORANGE)
    names = dict(zip(("original", "warped"), labels))
    ax.set_yticks(range(len(rows)), [f"{names[m]}: {f}" for m, f in rows], fontsize=7)
    ax.set_ylim(len(rows) - 0.5, -0.5)
    ax.set_xlabel("time (s)   (bars: a foot on the ground)")
    ax.grid(True, axis="x", alpha=0.3)


def gait_figure(found: Analysis, fps: dict[str, float], duration: dict[str, float], title: str = "") -> Figure:
    """Foot contacts over time, one row per foot, the original above the warped: the gait a
    warp keeps or breaks. ``fps`` and ``duration`` (s) by motion label."""
    motions = list(found.contacts)
    feet = found.feet or ("left", "right")
    fig = Figure(figsize=(7.0, 1.2 + 0.45 * len(feet) * len(motions)))
    axes = fig.subplots(len(motions), 1, sharex=True, squeeze=False)[:, 0]
    colors = ["#3a73cc", "#e6852a", "#4a9a4a", "#9a4a9a", "#888888", "#c04040", "#40a0a0", "#a0a040"]
    for ax, label in zip(axes, motions):
        for row, foot in enumerate(feet):
            spans = [(c.start / fps[label], (c.end - c.start + 1) / fps[label]) for c in found.contacts[label]
                     if c.foot == foot]
            ax.broken_barh(spans, (row - 0.35, 0.7), color=colors[row % len(colors)])
        ax.set_yticks(range(len(feet)), feet)
        ax.set_ylim(-0.6, len(feet) - 0.4)
        ax.set_xlim(0, max(duration.values()))
        ax.set_ylabel(label)
        ax.grid(True, axis="x", alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    return fig


def write_figure(fig: Figure, path_stem: str | Path, formats: list[str]) -> list[Path]:
    """Save ``fig`` as ``path_stem.<fmt>`` for each format, atomically; returns the paths."""
    out = []
    for fmt in formats:
        path = Path(path_stem).with_suffix(f".{fmt}")
        with atomic.atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=150, bbox_inches="tight")
        out.append(path)
    return out
