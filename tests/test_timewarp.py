"""Time maps, exact resampling, DTW, and the written AMC."""

from __future__ import annotations

import json

import numpy as np
import pytest
from asf_text import amc, asf, bone, chain_asf

from pipeline.cli import main
from pipeline.config.warp_model import warp_spec
from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics, motion_quats
from pipeline.mocap import load_demo
from pipeline.mocap.amc import parse_amc, read_amc
from pipeline.mocap.amc_writer import format_amc
from pipeline.mocap.asf import parse_asf, read_asf
from pipeline.mocap.motion import Motion
from pipeline.rotations import euler_to_quat, quat_angle, slerp
from pipeline.timewarp.dtw import align
from pipeline.timewarp.resample import resample
from pipeline.timewarp.spec import warp_motion
from pipeline.timewarp.timemap import from_keys, identity, parse_key


@pytest.fixture(scope="module")
def demo():
    return load_demo()[1]


@pytest.fixture(scope="module")
def punch_kick(mocap_dir):
    skel = read_asf(mocap_dir / "nycu_ca2022_hw2/skeleton.asf")
    return read_amc(mocap_dir / "nycu_ca2022_hw2/punch_kick.amc", skel)


# --------------------------------------------------------------------------- time maps


def test_keys_pin_ends_and_are_hit_exactly():
    tm = from_keys([(160, 150)], 450)
    assert tm.n_output == 450
    assert tm.times[0] == 0 and tm.times[-1] == 449 and tm.times[150] == 160
    assert np.all(np.diff(tm.times) > 0)
    assert tm.keys.tolist() == [[0, 0], [160, 150], [449, 449]]


def test_linear_map_is_the_course_formula():
    """s(i) = i old/new before the key, old + (i - new)(N-1-old)/(N-1-new) after (the grader's)."""
    n, old, new = 450, 200, 100
    tm = from_keys([(old, new)], n)
    i = np.arange(n)
    expected = np.where(i <= new, i * old / new, old + (i - new) * (n - 1 - old) / (n - 1 - new))
    np.testing.assert_allclose(tm.times, expected, atol=1e-12)


def test_smooth_curve_is_monotone_and_has_no_kinks():
    keys = [(100, 60), (200, 180), (300, 240)]
    lin = from_keys(keys, 400, curve="linear")
    smooth = from_keys(keys, 400, curve="smooth")
    for k_old, k_new in keys:
        assert smooth.times[k_new] == pytest.approx(k_old)
    assert np.all(np.diff(smooth.times) > 0)

    # speed jumps at a key for linear, changes little across it for smooth
    def jump(tm, j):
        return abs((tm.times[j + 1] - tm.times[j]) - (tm.times[j] - tm.times[j - 1]))

    assert jump(lin, 60) > 0.3
    assert jump(smooth, 60) < 0.05


@pytest.mark.parametrize("n", [2, 3, 4, 7, 25])
def test_our_pchip_is_scipys(n):
    """The numpy PCHIP (no 0.4 s scipy.interpolate import per command) equals scipy's: random
    knots, monotone and not, flat stretches, uneven spacing."""
    from scipy.interpolate import PchipInterpolator

    from pipeline.timewarp.pchip import pchip

    rng = np.random.default_rng(n)
    for trial in range(50):
        x = np.sort(rng.choice(2000, n, replace=False)).astype(float)
        y = rng.normal(size=n) * 50
        if trial % 2:
            y = np.sort(y)  # a time map: increasing
        if trial % 5 == 0 and n > 2:
            y[1] = y[0]  # a hold
        u = np.concatenate([np.linspace(x[0], x[-1], 301), x])
        np.testing.assert_allclose(pchip(x, y)(u), PchipInterpolator(x, y, extrapolate=False)(u), rtol=1e-12, atol=1e-9)
    assert np.isnan(pchip([0, 1], [0, 1])([-0.5, 1.5])).all()
    with pytest.raises(ValueError):
        pchip([0, 0, 1], [0, 1, 2])


def test_output_length_speed_and_rate():
    assert from_keys([], 450, n_output=300).n_output == 300
    # pinned ends land exactly, at any speed and rate: 449 / 2 and 449 / 4 are not whole numbers
    half = from_keys([], 450, speed=2.0)
    assert half.n_output == 226 and half.times[0] == 0 and half.times[-1] == 449
    np.testing.assert_allclose(np.diff(half.times), 449 / 225)
    quarter = from_keys([], 450, fps_in=120, fps_out=30)
    assert quarter.n_output == 113 and quarter.times[0] == 0 and quarter.times[-1] == 449
    np.testing.assert_allclose(np.diff(quarter.times), 449 / 112)
    assert quarter.fps_out == 30 and quarter.speed()[5] == pytest.approx(449 / 448, rel=1e-9)
    assert from_keys([], 449, fps_in=120, fps_out=30).times.tolist() == list(range(0, 449, 4))  # 448 / 4: every 4th
    # keys, then speed: key 160:150 lands near output frame 75 at speed 2, the ends exactly
    both = from_keys([(160, 150)], 450, speed=2.0)
    ((_, at),) = [k for k in both.key_frames() if k[0] == 160]
    assert 75 <= at <= 76 and both.times[0] == 0 and both.times[-1] == 449
    # the course's warp at 30 fps shows the last input frame last (the seed's skipped it)
    course = from_keys([(160, 150)], 450, fps_in=120, fps_out=30)
    assert course.times[-1] == 449 and course.times[0] == 0
    assert from_keys([], 300, fps_in=120, fps_out=30).times[-1] == 299


def test_unpinned_ends_run_at_normal_speed():
    tm = from_keys([(100, 90), (300, 310)], 450, pin_ends=False)
    assert tm.times[0] == 10 and tm.times[90] == 100 and tm.times[-1] == 300 + (449 - 310)


@pytest.mark.parametrize(
    "keys, kw, message",
    [
        ([(160, 150), (100, 200)], {}, r"warp key 160:150 after 100:200: expected keys strictly increasing"),
        ([(160, 150), (170, 150)], {}, r"warp key 170:150 after 160:150"),
        ([(500, 150)], {}, r"warp key 500:150: input frame 500 is outside the motion \(frames 0..449\)"),
        ([(100, 460)], {}, r"warp key 100:460: output frame 460 is outside the output"),
        ([(0, 5)], {}, r"warp key 0:5 moves a pinned end"),
        ([], {"n_output": 1}, r"expected at least 2 output frames"),
        ([], {"speed": 2000.0}, r"leaves 1 output frame"),
        ([(400, 100)], {"pin_ends": False}, r"warp key 400:100: the map reaches input frame .* outside the motion"),
        ([], {"curve": "cubic"}, r"expected warp curve 'linear' or 'smooth'"),
    ],
)
def test_bad_warps_name_the_key(keys, kw, message):
    with pytest.raises(InputError, match=message):
        from_keys(keys, 450, **kw)


def test_parse_key():
    assert parse_key("160:150") == (160, 150)
    for bad in ("160", "a:b", "1:2:3", "1.5:2"):
        with pytest.raises(InputError, match="expected a warp key OLD:NEW"):
            parse_key(bad)


# --------------------------------------------------------------------------- resampling


def test_identity_returns_the_input_exactly(demo):
    out = resample(demo, identity(demo.n_frames, demo.fps))
    np.testing.assert_array_equal(out.channels, demo.channels)
    np.testing.assert_array_equal(out.frame_ids, demo.frame_ids)


def test_key_pose_lands_exactly_and_last_frame_is_reached(demo):
    out, tm = warp_motion(demo, warp_spec(keys=((120, 90),), curve="smooth"))
    a, b = forward_kinematics(demo), forward_kinematics(out)
    np.testing.assert_array_equal(b.end[90], a.end[120])
    np.testing.assert_array_equal(out.channels[-1], demo.channels[-1])
    np.testing.assert_array_equal(out.channels[0], demo.channels[0])


def test_in_between_frames_interpolate(demo):
    """The seed's integer division never blended: here a fractional time gives a pose strictly
    between its neighbours'."""
    tm = from_keys([(150, 180)], demo.n_frames)
    j = 100
    t = tm.times[j]
    assert t % 1 != 0
    i0, a = int(t), t % 1
    out = resample(demo, tm)
    q = motion_quats(demo)
    expected = slerp(q[i0], q[i0 + 1], a)
    assert np.all(quat_angle(motion_quats(out)[j], expected) < 1e-6)
    wrist = forward_kinematics(out).end[j, demo.skeleton.index["rwrist"]]
    w0, w1 = forward_kinematics(demo).end[[i0, i0 + 1], demo.skeleton.index["rwrist"]]
    assert 0 < np.dot(wrist - w0, w1 - w0) / np.dot(w1 - w0, w1 - w0) < 1


def test_speed_two_halves_and_rate_shows_both_ends(demo):
    half, _ = warp_motion(demo, warp_spec(speed=2.0))
    assert half.n_frames == 151  # 299 / 2 = 149.5 steps: 150 of 1.99
    np.testing.assert_array_equal(half.channels[[0, -1]], demo.channels[[0, -1]])
    thirty, tm = warp_motion(demo, warp_spec(fps=30.0))
    assert thirty.fps == 30.0 and thirty.n_frames == 76  # 299 / 4 = 74.75 steps: 75 of 3.99, both ends shown
    np.testing.assert_array_equal(thirty.channels[[0, -1]], demo.channels[[0, -1]])


def test_slerp_crossing_half_turn_does_not_flip():
    """A bone goes 170 deg -> 190 deg (written -170): midway it is at 180, not at 0."""
    skel = parse_asf(asf([bone("a", "1 0 0", "1", dof="rz")], ["root a"]))
    m = parse_amc(amc([(1, ["root 0 0 0 0 0 0", "a 170"]), (2, ["root 0 0 0 0 0 0", "a -170"])]), skel)
    mid = resample(m, from_keys([], 2, n_output=3))
    assert np.rad2deg(mid.bone_channels("a")[1, 0]) == pytest.approx(180.0)
    end = forward_kinematics(mid).end[1, 1] / 0.0254
    np.testing.assert_allclose(end, [-1, 0, 0], atol=1e-12)
    # and for three-axis bones through the quaternion path
    skel3 = parse_asf(asf([bone("a", "1 0 0", "1", dof="rx ry rz")], ["root a"]))
    m3 = parse_amc(amc([(1, ["root 0 0 0 0 0 0", "a 0 0 170"]), (2, ["root 0 0 0 0 0 0", "a 0 0 -170"])]), skel3)
    mid3 = resample(m3, from_keys([], 2, n_output=3))
    q = euler_to_quat(mid3.bone_channels("a")[1], "xyz")
    assert quat_angle(q, euler_to_quat([0, 0, np.pi], "xyz")) < 1e-9


def test_unwrapped_angles_stay_on_their_turn(mocap_dir):
    """135_06's root rx is unwrapped past 1000 degrees; warped values stay next to the input's."""
    skel = read_asf(mocap_dir / "usc_csci520_starter/135-martialArts.asf")
    m = read_amc(mocap_dir / "usc_csci520_starter/135_06-martialArts.amc", skel)
    assert np.rad2deg(m.bone_channels("root")[:, 3]).max() > 1000
    out, tm = warp_motion(m, warp_spec(keys=((1600, 1500),), curve="smooth"))
    i0 = np.floor(tm.times).astype(int)
    gap = np.rad2deg(np.abs(out.bone_channels("root")[:, 3:] - m.bone_channels("root")[i0, 3:]))
    assert gap.max() < 90  # a value on another turn would be 360 degrees off
    assert np.rad2deg(out.bone_channels("root")[:, 3]).max() > 1000


def test_cubic_interpolation_is_exact_at_integer_times_and_close_to_linear(demo):
    tm = from_keys([(120, 90)], demo.n_frames, curve="smooth")
    lin, cub = resample(demo, tm), resample(demo, tm, "cubic")
    np.testing.assert_array_equal(cub.channels[90], demo.channels[120])
    diff = np.abs(forward_kinematics(cub).end - forward_kinematics(lin).end).max()
    assert 0 < diff < 0.01  # metres: a smoother path through the same samples


def test_translations_lerp():
    skel = parse_asf(chain_asf())
    m = parse_amc(
        amc([(1, ["root 0 0 0 0 0 0", "a 0 0 0", "b 0 0"]), (2, ["root 10 20 30 0 0 0", "a 0 0 0", "b 0 0"])]), skel
    )
    out = resample(m, from_keys([], 2, n_output=5))
    np.testing.assert_allclose(out.root_translation_m()[:, 0] / 0.0254, [0, 2.5, 5, 7.5, 10])


# --------------------------------------------------------------------------- the homework's cases


def _course_reference(motion: Motion, old: int, new: int):
    """The 2022 grader's warp, frame by frame: s(i), then lerp/slerp of every bone's quaternion."""
    n = motion.n_frames
    q = motion_quats(motion)
    trans = motion.root_translation_m()
    rot, pos = [], []
    for i in range(n):
        s = i * old / new if i <= new else old + (i - new) * (n - 1 - old) / (n - 1 - new)
        lo = int(np.floor(s))
        hi = min(lo + 1, n - 1)
        t = s - lo
        rot.append(slerp(q[lo], q[hi], t))
        pos.append((1 - t) * trans[lo] + t * trans[hi])
    return np.array(rot), np.array(pos)


@pytest.mark.realdata
@pytest.mark.parametrize("old, new", [(160, 150), (175, 135), (200, 100)])
def test_grader_cases_match_the_course_formula(punch_kick, old, new):
    out, tm = warp_motion(punch_kick, warp_spec(keys=((old, new),)))
    rot, pos = _course_reference(punch_kick, old, new)
    assert np.all(quat_angle(motion_quats(out), rot) < 1e-3)  # the grader's tolerance
    np.testing.assert_allclose(out.root_translation_m(), pos, atol=1e-12)
    a, b = forward_kinematics(punch_kick), forward_kinematics(out)
    np.testing.assert_array_equal(b.end[new], a.end[old])
    np.testing.assert_array_equal(b.end[-1], a.end[-1])
    assert np.all(np.diff(tm.times) > 0)


@pytest.mark.realdata
def test_seed_case_median_to_180(punch_kick):
    n = punch_kick.n_frames
    median = n // 2
    out, tm = warp_motion(punch_kick, warp_spec(keys=((median, 180),)))
    assert tm.times[180] == median and tm.times[-1] == n - 1
    assert np.count_nonzero(tm.times % 1) > 0.85 * n  # it interpolates (the seed never did)
    np.testing.assert_array_equal(forward_kinematics(out).end[180], forward_kinematics(punch_kick).end[median])
    np.testing.assert_array_equal(out.channels[-1], punch_kick.channels[-1])  # the last frame is there


@pytest.mark.realdata
def test_written_amc_round_trips(punch_kick, tmp_path):
    out, _ = warp_motion(punch_kick, warp_spec(keys=((160, 130), (300, 320)), curve="smooth"))
    back = parse_amc(format_amc(out), punch_kick.skeleton)
    np.testing.assert_array_equal(back.frame_ids, out.frame_ids)
    err = np.abs(forward_kinematics(back).end - forward_kinematics(out).end).max()
    assert err <= 1e-6


# --------------------------------------------------------------------------- DTW


@pytest.mark.realdata
@pytest.mark.parametrize("keys, curve", [([(160, 130), (300, 320)], "smooth"), ([(200, 100)], "linear")])
def test_dtw_recovers_a_known_warp(punch_kick, keys, curve):
    tm = from_keys(keys, punch_kick.n_frames, curve=curve)
    warped = resample(punch_kick, tm)
    found = align(punch_kick, warped)
    assert found.timemap.n_output == warped.n_frames
    assert np.abs(found.timemap.times - tm.times).max() < 1.0  # within a frame everywhere
    assert np.all(np.diff(found.timemap.times) > 0)


def test_dtw_of_a_motion_with_itself_is_the_identity(demo):
    found = align(demo, demo)
    np.testing.assert_allclose(found.timemap.times, np.arange(demo.n_frames))
    assert found.cost == pytest.approx(0.0, abs=1e-6)


def test_dtw_handles_different_lengths_and_rejects_impossible_ones(demo):
    short, _ = warp_motion(demo, warp_spec(speed=1.5))
    found = align(demo, short)
    assert found.timemap.n_output == short.n_frames
    tiny, _ = warp_motion(demo, warp_spec(speed=4.0))
    with pytest.raises(InputError, match="lengths differ more than 2 times"):
        align(demo, tiny)


# --------------------------------------------------------------------------- commands and specs


def test_warp_command_writes_amc_and_time_map(tmp_path):
    from pipeline.mocap.demo import demo_paths

    asf_path, amc_path = demo_paths()
    out, csv_map, json_map = tmp_path / "w.amc", tmp_path / "m.csv", tmp_path / "m.json"
    assert (
        main(
            [
                "warp",
                str(asf_path),
                str(amc_path),
                "--warp",
                "120:90",
                "--curve",
                "smooth",
                "-o",
                str(out),
                "--map",
                str(csv_map),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "warp",
                str(asf_path),
                str(amc_path),
                "--warp",
                "120:90",
                "--curve",
                "smooth",
                "-o",
                str(out),
                "--map",
                str(json_map),
            ]
        )
        == 0
    )
    skel = read_asf(asf_path)
    back = read_amc(out, skel)
    rows = np.loadtxt(csv_map, delimiter=",", skiprows=1)
    assert rows.shape == (300, 5) and rows[90, 1] == 120
    data = json.loads(json_map.read_text())
    assert data["keys"] == [[0, 0], [120, 90], [299, 299]] and len(data["input_frame"]) == 300
    np.testing.assert_allclose(forward_kinematics(back).end[90], forward_kinematics(load_demo()[1]).end[120], atol=1e-6)


def test_warp_spec_yaml_errors_name_key_and_line(tmp_path, capsys):
    from pipeline.mocap.demo import demo_paths

    spec = tmp_path / "spec.yaml"
    spec.write_text("warp:\n  keys: ['120:90']\n  curve: wiggly\n")
    asf_path, amc_path = demo_paths()
    assert main(["warp", str(asf_path), str(amc_path), "--spec", str(spec), "-o", str(tmp_path / "o.amc")]) == 2
    err = capsys.readouterr().err
    assert f"{spec}:3: warp.curve:" in err and "'linear' or 'smooth'" in err
    spec.write_text("keys: ['120:90', '100:200']\n")
    assert main(["warp", str(asf_path), str(amc_path), "--spec", str(spec), "-o", str(tmp_path / "o.amc")]) == 2
    assert "warp key 120:90 after 100:200" in capsys.readouterr().err
    assert not (tmp_path / "o.amc").exists()


def test_warp_spec_yaml_with_align_to(tmp_path):
    from pipeline.mocap.demo import demo_paths

    asf_path, amc_path = demo_paths()
    skel, m = load_demo()
    slower, _ = warp_motion(m, warp_spec(keys=((150, 190),)))
    (tmp_path / "ref.amc").write_text(format_amc(slower))
    (tmp_path / "spec.yaml").write_text("warp:\n  align_to: ref.amc\n  dtw: {max_slope: 3}\n")
    out = tmp_path / "aligned.amc"
    assert main(["warp", str(asf_path), str(amc_path), "--spec", str(tmp_path / "spec.yaml"), "-o", str(out)]) == 0
    aligned = read_amc(out, skel)
    assert aligned.n_frames == slower.n_frames
    err = np.linalg.norm(forward_kinematics(aligned).end - forward_kinematics(slower).end, axis=-1)
    assert err.max() < 0.05 and err.mean() < 0.005  # metres: within a frame of the fastest joint


def test_export_with_warp_flags_equals_export_of_written_amc(tmp_path):
    from pipeline.mocap.demo import demo_paths

    asf_path, amc_path = demo_paths()
    w = tmp_path / "w.amc"
    assert main(["warp", str(asf_path), str(amc_path), "--warp", "120:90", "-o", str(w)]) == 0
    assert main(["export", str(asf_path), str(w), "-o", str(tmp_path / "a.npz"), "--units", "m"]) == 0
    assert (
        main(
            ["export", str(asf_path), str(amc_path), "--warp", "120:90", "-o", str(tmp_path / "b.npz"), "--units", "m"]
        )
        == 0
    )
    a, b = np.load(tmp_path / "a.npz"), np.load(tmp_path / "b.npz")
    for name in a["bone_names"]:
        np.testing.assert_allclose(a[name], b[name], atol=1e-6)


def test_dtw_is_not_biased_towards_the_diagonal():
    """Every frame of the motion differs from the reference by a large constant offset: the path
    weights are symmetric, so the offset adds the same to every path and the warp is found."""
    from pipeline.timewarp.dtw import dtw_path

    m = 200
    t = np.arange(m) / m

    def curve(u):
        return np.stack([np.sin(6 * np.pi * u), np.cos(4 * np.pi * u)], axis=1)

    true = t + 0.12 * np.sin(2 * np.pi * t)  # where in the motion each reference frame is (monotone)
    ref = np.column_stack([curve(true), np.zeros(m)])  # the reference shows the motion at the warped times
    mot = np.column_stack([curve(t), np.full(m, 5.0)])  # every pair of frames is at least 5 apart
    path, _ = dtw_path(ref, mot, band=None, max_slope=3)
    found = np.interp(np.arange(m), path[:, 0], path[:, 1]) / m
    assert np.abs(found - true).max() * m < 3.0  # frames
    assert np.abs(found - t).max() * m > 10.0  # clearly not the identity


def test_align_command_writes_the_map_and_the_aligned_motion(tmp_path, capsys):
    """`mocap align` on the demo against a retimed copy of itself: the map recovers the known
    warp, and --amc plays the motion in step with the reference."""
    from pipeline.mocap import demo_paths

    asf, amc_path = demo_paths()
    ref = tmp_path / "ref.amc"
    assert main(["warp", str(asf), str(amc_path), "--warp", "110:80", "--curve", "smooth", "-o", str(ref)]) == 0
    out_csv, out_amc = tmp_path / "map.csv", tmp_path / "aligned.amc"
    assert main(["align", str(asf), str(amc_path), str(ref), "-o", str(out_csv), "--amc", str(out_amc)]) == 0
    table = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    skel, motion = load_demo()
    reference = read_amc(ref, skel)
    truth = from_keys([(110, 80)], motion.n_frames, curve="smooth").times
    err = np.abs(table[:, 1] - truth)
    assert np.median(err) < 1.0 and err[70:91].max() < 1.5  # frames (the path is on whole frames); at the punch too
    # (the demo holds its guard still near the end, where any timing matches: no bound there)
    aligned = read_amc(out_amc, skel)
    assert aligned.n_frames == reference.n_frames
    gap = np.linalg.norm(forward_kinematics(aligned).end - forward_kinematics(reference).end, axis=-1)
    assert np.median(gap) < 0.01  # metres: pose for pose in step


def test_key_frames_follow_speed_and_rate():
    """Where each key lands in the output, after speed and frame-rate changes (the figures, the
    onion skin and render-frame's default frame all ask this)."""
    plain = from_keys([(110, 80)], 300)
    assert plain.key_frames() == [(110, 80.0)]
    ((old, j),) = from_keys([(110, 80)], 300, fps_out=30).key_frames()  # 80 / 4, the spacing pinned to 299 / 75
    assert old == 110 and j == pytest.approx(80 * 75 / 299, abs=0.05)  # read back between samples
    fast = from_keys([(110, 80)], 300, speed=2.0, fps_out=30)
    ((old, j),) = fast.key_frames()
    assert old == 110 and j == pytest.approx(80 * 37 / 299, abs=0.05)
    assert np.interp(j, np.arange(fast.n_output), fast.times) == pytest.approx(110.0, abs=1e-6)
    assert from_keys([], 300).key_frames() == []


@pytest.mark.render
def test_render_frame_defaults_to_the_key_frame(tmp_path, capsys):
    out = tmp_path / "f.png"
    sets = ["--set", "render.resolution=[64,32]", "--set", "render.spp=1", "--set", "warp.speed=2"]
    assert main(["render-frame", *sets, "-o", str(out)]) == 0
    assert "frame 10/" in capsys.readouterr().out  # 110:80 at 30 fps and twice the speed
