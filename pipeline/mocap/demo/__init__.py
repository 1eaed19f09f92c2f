"""The built-in demo motion: a boxer's right punch we authored (``scripts/make_demo.py``).

It ships with the package so that every command works on a fresh machine with no data.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from pipeline.mocap.amc import read_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.motion import DEFAULT_FPS, Motion
from pipeline.mocap.skeleton import Skeleton


def demo_paths() -> tuple[Path, Path]:
    """Paths of the demo skeleton (ASF) and motion (AMC) inside the installed package."""
    root = resources.files("pipeline.mocap.demo")
    return Path(str(root / "demo.asf")), Path(str(root / "demo.amc"))


def load_demo(fps: float = DEFAULT_FPS) -> tuple[Skeleton, Motion]:
    """The demo skeleton and its 300-frame (2.5 s at 120 Hz) punch."""

    asf, amc = demo_paths()
    skeleton = read_asf(asf)
    return skeleton, read_amc(amc, skeleton, fps=fps)
