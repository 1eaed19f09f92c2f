"""The built-in demo is our own, loads anywhere, and matches the script that authors it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap import load_demo

REPO = Path(__file__).resolve().parents[1]


def test_demo_files_match_their_script():
    r = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "make_demo.py"), "--check"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr


def test_demo_is_a_standing_boxer_that_punches_with_the_right_hand():
    skel, motion = load_demo()
    assert motion.n_frames == 300 and motion.fps == 120.0
    p = forward_kinematics(motion)
    height = p.end[0, :, 1].max() - p.end[0, :, 1].min()
    assert 1.5 < height < 1.8  # metres
    np.testing.assert_allclose(p.end[:, :, 1].min(axis=1), 0.02, atol=1e-6)  # feet stay on the floor
    wrist = p.end[:, skel.index["rwrist"]]
    speed = np.linalg.norm(np.diff(wrist, axis=0), axis=1) * motion.fps
    assert speed.max() > 3.0  # m/s: a real punch
    assert 90 < int(np.argmax(speed)) < 125  # it lands around 0.8 to 1.0 s
    assert wrist[:, 2].max() - wrist[0, 2] > 0.4  # the fist goes forward (+z)
