#!/usr/bin/env python3
"""Author the built-in demo: a small boxer skeleton (ASF) and a right punch (AMC).

Everything here is our own: bone proportions in metres for a 1.75 m figure, and a punch made
from a handful of key poses blended with a smooth (C1) ease. The files it writes are committed
under ``pipeline/mocap/demo/``; ``tests/test_demo.py`` checks they match this script.

    python scripts/make_demo.py          # rewrite the demo files
    python scripts/make_demo.py --check  # exit 1 if the committed files differ
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.kinematics.fk import forward_kinematics  # noqa: E402
from pipeline.mocap.amc_writer import format_amc  # noqa: E402
from pipeline.mocap.asf import parse_asf  # noqa: E402
from pipeline.mocap.motion import Motion  # noqa: E402

OUT = ROOT / "pipeline" / "mocap" / "demo"
UNIT_M = 0.0254 / 0.45  # CMU's length unit: the file says `length 0.45`
FPS = 120.0
N_FRAMES = 300  # 2.5 s

# name, parent, direction (x = the boxer's left, y = up, z = forward), length m, dof
BONES = [
    ("lhipjoint", "root", (1.0, -0.35, 0.0), 0.095, ""),
    ("lfemur", "lhipjoint", (0.0, -1.0, 0.0), 0.43, "rx ry rz"),
    ("ltibia", "lfemur", (0.0, -1.0, 0.0), 0.42, "rx"),
    ("lfoot", "ltibia", (0.0, -0.45, 1.0), 0.15, "rx rz"),
    ("ltoes", "lfoot", (0.0, 0.0, 1.0), 0.06, "rx"),
    ("rhipjoint", "root", (-1.0, -0.35, 0.0), 0.095, ""),
    ("rfemur", "rhipjoint", (0.0, -1.0, 0.0), 0.43, "rx ry rz"),
    ("rtibia", "rfemur", (0.0, -1.0, 0.0), 0.42, "rx"),
    ("rfoot", "rtibia", (0.0, -0.45, 1.0), 0.15, "rx rz"),
    ("rtoes", "rfoot", (0.0, 0.0, 1.0), 0.06, "rx"),
    ("lowerback", "root", (0.0, 1.0, 0.0), 0.13, "rx ry rz"),
    ("upperback", "lowerback", (0.0, 1.0, 0.0), 0.13, "rx ry rz"),
    ("thorax", "upperback", (0.0, 1.0, 0.0), 0.13, "rx ry rz"),
    ("lowerneck", "thorax", (0.0, 1.0, 0.0), 0.07, "rx ry rz"),
    ("upperneck", "lowerneck", (0.0, 1.0, 0.0), 0.06, "rx ry rz"),
    ("head", "upperneck", (0.0, 1.0, 0.0), 0.15, "rx ry rz"),
    ("lclavicle", "thorax", (1.0, 0.12, 0.0), 0.17, "ry rz"),
    ("lhumerus", "lclavicle", (0.0, -1.0, 0.0), 0.29, "rx ry rz"),
    ("lradius", "lhumerus", (0.0, -1.0, 0.0), 0.25, "rx"),
    ("lwrist", "lradius", (0.0, -1.0, 0.0), 0.06, "ry"),
    ("lhand", "lwrist", (0.0, -1.0, 0.0), 0.08, "rx rz"),
    ("rclavicle", "thorax", (-1.0, 0.12, 0.0), 0.17, "ry rz"),
    ("rhumerus", "rclavicle", (0.0, -1.0, 0.0), 0.29, "rx ry rz"),
    ("rradius", "rhumerus", (0.0, -1.0, 0.0), 0.25, "rx"),
    ("rwrist", "rradius", (0.0, -1.0, 0.0), 0.06, "ry"),
    ("rhand", "rwrist", (0.0, -1.0, 0.0), 0.08, "rx rz"),
]

LIMITS = {"rx": (-180.0, 180.0), "ry": (-180.0, 180.0), "rz": (-180.0, 180.0)}


def asf_text() -> str:
    """The demo skeleton in Acclaim form (CMU units: `length 0.45`, degrees)."""
    out = [
        "# Built-in demo skeleton of the mocap pipeline: a 1.75 m boxer, arms hanging at rest.",
        "# Authored for this project (scripts/make_demo.py); free to use like the code.",
        ":version 1.10",
        ":name demo_boxer",
        ":units",
        "  mass 1.0",
        "  length 0.45",
        "  angle deg",
        ":documentation",
        "  Y up, the figure faces +Z, +X is its left. Bone lengths are in",
        "  CMU units (1 unit = 1/0.45 inch = 0.056444 m).",
        ":root",
        "  order TX TY TZ RX RY RZ",
        "  axis XYZ",
        "  position 0 0 0",
        "  orientation 0 0 0",
        ":bonedata",
    ]
    for i, (name, _, d, length_m, dof) in enumerate(BONES, start=1):
        d = np.asarray(d) / np.linalg.norm(d)
        out += [
            "  begin",
            f"    id {i}",
            f"    name {name}",
            "    direction " + " ".join(f"{v:.6g}" for v in d),
            f"    length {length_m / UNIT_M:.6g}",
            "    axis 0 0 0 XYZ",
        ]
        if dof:
            toks = dof.split()
            out.append(f"    dof {dof}")
            out.append("    limits " + "\n           ".join(f"({LIMITS[t][0]:.1f} {LIMITS[t][1]:.1f})" for t in toks))
        out.append("  end")
    out += [":hierarchy", "  begin"]
    parents: dict[str, list[str]] = {}
    for name, parent, *_ in BONES:
        parents.setdefault(parent, []).append(name)
    for parent, kids in parents.items():
        out.append(f"    {parent} {' '.join(kids)}")
    out += ["  end"]
    return "\n".join(out) + "\n"


# Key poses: time (s) -> {channel: degrees (or metres for root t*)}. Unlisted channels are 0.
GUARD = {
    "root.ty": 0.93,
    "root.rx": 4.0,
    "root.ry": -15.0,
    "lfemur.rx": -28.0,
    "ltibia.rx": 32.0,
    "lfoot.rx": -6.0,
    "rfemur.rx": -6.0,
    "rfemur.rz": -6.0,
    "rtibia.rx": 26.0,
    "rfoot.rx": -12.0,
    "rtoes.rx": 28.0,
    "ltoes.rx": 8.0,
    "lowerback.rx": 6.0,
    "upperback.rx": 4.0,
    "thorax.ry": -4.0,
    "lowerneck.rx": -6.0,
    "head.rx": -6.0,
    "lhumerus.rx": -38.0,
    "lhumerus.rz": 18.0,
    "lradius.rx": -118.0,
    "rhumerus.rx": -30.0,
    "rhumerus.rz": -16.0,
    "rradius.rx": -125.0,
    "lhand.rx": -10.0,
    "rhand.rx": -10.0,
}
WIND = {
    **GUARD,
    "root.ry": -24.0,
    "thorax.ry": -14.0,
    "rhumerus.rx": -22.0,
    "rradius.rx": -130.0,
    "root.ty": 0.915,
    "rtibia.rx": 34.0,
    "rfemur.rx": -12.0,
}
PUNCH = {
    **GUARD,
    "root.tz": 0.12,
    "root.ty": 0.91,
    "root.ry": 12.0,
    "thorax.ry": 18.0,
    "upperback.ry": 8.0,
    "rhumerus.rx": -84.0,
    "rhumerus.rz": 6.0,
    "rhumerus.ry": -10.0,
    "rradius.rx": -4.0,
    "rwrist.ry": 0.0,
    "rhand.rx": 0.0,
    "lhumerus.rx": -44.0,
    "lradius.rx": -124.0,
    "lfemur.rx": -36.0,
    "ltibia.rx": 38.0,
    "rfemur.rx": 8.0,
    "rtibia.rx": 14.0,
    "rfoot.rx": -26.0,
    "rtoes.rx": 36.0,
}
RECOIL = {**GUARD, "root.tz": 0.09, "root.ry": -8.0, "rhumerus.rx": -40.0, "rradius.rx": -110.0}
KEYS = [
    (0.0, GUARD),
    (0.45, GUARD),
    (0.80, WIND),
    (1.00, PUNCH),
    (1.18, PUNCH),
    (1.55, RECOIL),
    (2.05, {**GUARD, "root.tz": 0.06}),
    (2.5, {**GUARD, "root.tz": 0.06}),
]


def _ease(u: np.ndarray) -> np.ndarray:
    """Smoothstep: C1, zero velocity at both keys."""
    return u * u * (3.0 - 2.0 * u)


def demo_motion(skeleton) -> Motion:
    """The punch on ``skeleton`` (which must be the demo skeleton)."""
    t = np.arange(N_FRAMES) / FPS
    names = skeleton.channel_names
    times = np.array([k[0] for k in KEYS])
    table = np.array([[pose.get(n, 0.0) for n in names] for _, pose in KEYS])
    seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    u = _ease(np.clip((t - times[seg]) / (times[seg + 1] - times[seg]), 0.0, 1.0))
    values = table[seg] * (1.0 - u[:, None]) + table[seg + 1] * u[:, None]
    channels = np.where(skeleton.is_angle_channel, np.deg2rad(values), values)
    motion = Motion(skeleton, channels, np.arange(1, N_FRAMES + 1), FPS, "demo")
    # keep the lowest point of the feet on the floor (y = 0.02 m, the foot capsules' radius)
    poses = forward_kinematics(motion)
    lowest = poses.end[:, [skeleton.index[b] for b in ("lfoot", "ltoes", "rfoot", "rtoes")], 1].min(axis=1)
    channels[:, names.index("root.ty")] += 0.02 - lowest
    return motion.replace(channels=channels)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare with the committed files instead of writing")
    args = ap.parse_args()
    asf = asf_text()
    skeleton = parse_asf(asf, "demo.asf")
    amc = format_amc(
        demo_motion(skeleton),
        comment="Built-in demo motion of the mocap pipeline: a right punch, 120 Hz.\n"
        "Authored for this project (scripts/make_demo.py).",
    )
    files = {OUT / "demo.asf": asf, OUT / "demo.amc": amc}
    if args.check:
        stale = [p for p, text in files.items() if not p.exists() or p.read_text() != text]
        for p in stale:
            print(f"{p} differs from scripts/make_demo.py", file=sys.stderr)
        return 1 if stale else 0
    OUT.mkdir(parents=True, exist_ok=True)
    for p, text in files.items():
        p.write_text(text)
        print(f"wrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
