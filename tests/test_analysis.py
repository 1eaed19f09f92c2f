"""Foot contacts, skate and the summary tables, checked on real walks and runs."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.analysis.contacts import feet, foot_contacts
from pipeline.cli import main
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.amc import read_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.bvh import read_bvh

# Counted by eye on plots of each foot's lowest point over time (stance: the flat stretches near
# the floor between swing arcs). Walks alternate feet; the run has flight between contacts.
BY_EYE = {
    ("cmu_02/02.asf", "cmu_02/02_01.amc"): {"left": 3, "right": 3},  # 2.9 s walk
    ("usc_csci520_starter/07-walk.asf", "usc_csci520_starter/07_05-walk.amc"): {"left": 3, "right": 3},
    ("usc_csci520_starter/09-run.asf", "usc_csci520_starter/09_06-run.amc"): {"left": 1, "right": 2},
}


@pytest.mark.realdata
@pytest.mark.parametrize("asf, amc", sorted(BY_EYE), ids=[k[1] for k in sorted(BY_EYE)])
def test_contacts_match_a_count_by_eye(mocap_dir, asf, amc):
    motion = read_amc(mocap_dir / amc, read_asf(mocap_dir / asf))
    contacts = foot_contacts(forward_kinematics(motion))
    counts = {f: sum(c.foot == f for c in contacts) for f in ("left", "right")}
    assert counts == BY_EYE[(asf, amc)]
    order = [c.foot for c in contacts]
    assert all(a != b for a, b in zip(order, order[1:]))  # left, right, left, ...: no foot twice in a row
    assert all(0 <= c.skate_m < 0.15 for c in contacts)  # a planted foot slides centimetres, not a step


def test_a_still_foot_does_not_skate_and_a_slow_slide_does():
    """The rest pose held for a second: one contact per foot over all of it, no skate; the same
    pose slid 10 cm across the floor in that second (0.1 m/s, under the speed threshold): 10 cm."""
    from pipeline.mocap import load_demo

    demo = load_demo()[1]
    skel = demo.skeleton
    frames = 121
    still = type(demo)(skel, np.zeros((frames, skel.n_channels)), np.arange(frames), 120.0)
    contacts = foot_contacts(forward_kinematics(still))
    assert sorted(c.foot for c in contacts) == ["left", "right"]
    assert all(c.start == 0 and c.end == frames - 1 and c.skate_m == pytest.approx(0.0, abs=1e-12) for c in contacts)
    slid = np.zeros((frames, skel.n_channels))
    slid[:, skel.channel_names.index("root.tx")] = np.linspace(0.0, 0.1, frames)  # metres along X
    contacts = foot_contacts(forward_kinematics(type(demo)(skel, slid, np.arange(frames), 120.0)))
    assert [round(c.skate_m, 6) for c in contacts] == [0.1, 0.1]


@pytest.mark.realdata
def test_feet_are_found_by_name_in_bvh_skeletons(mocap_dir):
    for name in ("bvh_python/test_freebvh.bvh", "bandai_namco/dataset-1_kick_normal_001.bvh", "fairmotion/01_01.bvh"):
        found = feet(read_bvh(mocap_dir / "bvh" / name).skeleton.bone_names)
        assert set(found) == {"left", "right"} and all(len(b) >= 2 for b in found.values()), name


def test_a_render_writes_the_analysis_tables(tmp_path, variant):
    cfg = tmp_path / "a.yaml"
    cfg.write_text(
        "name: a\nwarp: {keys: ['110:80'], fps: 30}\nrender: {resolution: [48, 32], spp: 1}\n"
        "frames: {stop: 2}\noutputs: {gif: false, onion_skin: false, video: false}\n"
    )
    assert main(["render", str(cfg), "--out-dir", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    folder = tmp_path / "out" / "a" / "analysis"
    assert sorted(p.name for p in folder.iterdir()) == [
        "contacts.csv",
        "keys.csv",
        "keys.md",
        "keys.tex",
        "summary.csv",
        "summary.md",
        "summary.tex",
    ]
    tex = (folder / "summary.tex").read_text()
    assert (
        tex.startswith("\\begin{tabular}{ll")
        and "mean\\_contact\\_s" in tex
        and tex.rstrip().endswith("\\end{tabular}")
    )
    rows = (folder / "summary.csv").read_text().splitlines()
    assert rows[0].startswith("motion,foot,contacts") and {r.split(",")[0] for r in rows[1:]} == {"original", "warped"}
    assert (
        main(
            [
                "render",
                str(cfg),
                "--out-dir",
                str(tmp_path / "off"),
                "--workers",
                "1",
                "--no-progress",
                "--set",
                "outputs.analysis=false",
            ]
        )
        == 0
    )
    assert not (tmp_path / "off" / "a" / "analysis").exists()


def test_a_linear_warp_shows_larger_angular_spikes_than_a_smooth_one():
    """The reason to prefer curve: smooth, in numbers: the same keys, linear has kinks in time
    that show as larger angular accelerations and jerks (both compared at the input's rate)."""
    from pipeline.analysis.summary import angular_extremes, key_rows
    from pipeline.config.warp_model import warp_spec
    from pipeline.mocap import load_demo
    from pipeline.timewarp.spec import warp_motion

    motion = load_demo()[1]
    got = {}
    for curve in ("linear", "smooth"):
        warped, tm = warp_motion(motion, warp_spec(keys=["110:80"], curve=curve))
        got[curve] = angular_extremes(forward_kinematics(warped))
        (row,) = key_rows(tm)
        assert row["input_frame"] == 110 and row["output_frame"] == pytest.approx(80, abs=0.01)
    assert got["linear"][0] > 1.5 * got["smooth"][0] and got["linear"][1] > 2 * got["smooth"][1]


def test_the_run_draws_a_gait_timeline_and_a_key_table(tmp_path, variant):
    cfg = tmp_path / "g.yaml"
    cfg.write_text(
        "name: g\nwarp: {keys: ['110:80'], fps: 30}\nrender: {resolution: [48, 32], spp: 1}\n"
        "frames: {stop: 2}\noutputs: {gif: false, onion_skin: false, video: false, figure_formats: [png, svg]}\n"
    )
    assert main(["render", str(cfg), "--out-dir", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    run = tmp_path / "out" / "g"
    assert (run / "figures/gait.png").stat().st_size > 0 and (run / "figures/gait.svg").stat().st_size > 0
    keys = (run / "analysis/keys.csv").read_text().splitlines()
    assert keys[0] == "input_frame,input_s,output_frame,output_s,speed_before,speed_after"
    old, _, at, _, _, _ = map(float, keys[1].split(","))
    assert old == 110 and at == pytest.approx(80 * 75 / 299, abs=0.1)  # the key's output frame at 30 fps


def test_the_contact_hysteresis_is_the_two_state_machine_it_stands_for():
    """In contact from a frame under both thresholds until one over 1.5 times either: checked
    frame by frame against the plain loop on random heights and speeds."""
    from pipeline.analysis.contacts import HEIGHT_M, LEAVE, SPEED_MS, _hysteresis

    rng = np.random.default_rng(7)
    height = rng.uniform(0, 2 * HEIGHT_M, 5000)
    speed = rng.uniform(0, 2 * SPEED_MS, 5000)
    want, current = [], False
    for h, v in zip(height, speed):
        current = (h < LEAVE * HEIGHT_M and v < LEAVE * SPEED_MS) if current else (h < HEIGHT_M and v < SPEED_MS)
        want.append(current)
    got = _hysteresis(height, speed)
    assert got.tolist() == want and 0.2 < got.mean() < 0.8


def test_feet_named_in_the_config_replace_the_ones_found_by_name(tmp_path, variant):
    """``outputs.analysis.feet`` picks the bones and labels the rows: here only the toes, and a
    foot label of the user's own; a foot that never lands still has its row of zeros."""
    cfg = tmp_path / "f.yaml"
    cfg.write_text(
        "name: f\nrender: {resolution: [48, 32], spp: 1}\nframes: {stop: 1}\n"
        "outputs: {gif: false, onion_skin: false, video: false, contact_sheet: false,\n"
        "          analysis: {feet: {toe_l: [ltoes], toe_r: [rtoes], head: [head]}}}\n"
    )
    assert main(["render", str(cfg), "--out-dir", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    rows = (tmp_path / "out/f/analysis/summary.csv").read_text().splitlines()
    feet_listed = [r.split(",")[1] for r in rows[1:]]
    assert feet_listed == ["toe_l", "toe_r", "head"] * 2  # original, then warped
    head = [r.split(",") for r in rows[1:] if r.split(",")[1] == "head"]
    assert all(r[2] == "0" for r in head)


def test_an_unknown_foot_bone_is_named_with_its_line(tmp_path, capsys):
    cfg = tmp_path / "f.yaml"
    cfg.write_text("name: f\noutputs:\n  analysis:\n    feet:\n      left: [lfoot, l_toe]\n")
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "f.yaml:5" in err and "unknown bone 'l_toe' for foot 'left'" in err


def test_the_joint_speed_plot_shows_each_motions_contacts(tmp_path):
    """The bands under the speed curve: one row per motion and foot, bars where the detector
    found a contact (compared with the detector through the bars' extents)."""
    from pipeline.analysis.summary import analyse
    from pipeline.mocap.demo import load_demo
    from pipeline.outputs.figures import joint_speed_figure
    from pipeline.timewarp.timemap import identity

    skel, motion = load_demo()
    poses = forward_kinematics(motion)
    found = analyse({"original": poses, "warped": poses})
    fig = joint_speed_figure(poses, poses, "rwrist", identity(motion.n_frames, motion.fps), contacts=found)
    strip = fig.axes[1]
    labels = [t.get_text() for t in strip.get_yticklabels()]
    assert labels == [f"{m}: {f}" for m in ("original", "warped") for f in found.feet]
    bars = [len(c.get_paths()) for c in strip.collections]
    assert bars == [sum(c.foot == f for c in found.contacts[m]) for m in ("original", "warped") for f in found.feet]


def test_a_linear_warp_has_two_speeds_at_its_key_and_a_smooth_one_nearly_one():
    """punch_kick-sized 200:100 at the input rate: 200 input frames in 100 output frames before
    the key (2x), the other 249 in 349 after it; a smooth curve has no kink there."""
    from pipeline.analysis.summary import key_rows
    from pipeline.timewarp.timemap import from_keys

    (row,) = key_rows(from_keys([(200, 100)], 450, curve="linear"))
    assert row["speed_before"] == pytest.approx(2.0, abs=1e-4)
    assert row["speed_after"] == pytest.approx(249 / 349, abs=1e-4)
    (row,) = key_rows(from_keys([(200, 100)], 450, curve="smooth"))
    assert row["speed_before"] == pytest.approx(row["speed_after"], rel=0.05)
