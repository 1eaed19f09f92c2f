"""BVH in and out: every file of ../shared/mocap/bvh read and checked against independent
readings, the CMU conversion against its ASF/AMC, bad input located, and round trips."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics
from pipeline.kinematics.up import guess_up
from pipeline.mocap.amc import read_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.bvh import UNITS_M, parse_bvh, read_bvh, rest_size, to_motion
from pipeline.outputs.bvh import _tree_order, write_bvh

pytestmark = pytest.mark.realdata

# file under bvh/ -> (frames, fps, the unit its size says, its up axis); SOURCES.md describes each
FILES = {
    "bandai_namco/dataset-1_kick_normal_001.bvh": (358, 30, "cm", "y"),
    "bandai_namco/dataset-2_walk-turn-left_normal_001.bvh": (102, 30, "cm", "y"),
    "bvh_python/test_freebvh.bvh": (69, 30, "cm", "y"),
    "bvh_python/test_mocapbank.bvh": (455, 30, "cm", "y"),
    "bvhio/example.bvh": (2, 30, "in", "y"),
    "fairmotion/01_01.bvh": (2752, 120, "cmu", "y"),
    "fairmotion/sinusoidal.bvh": (120, 60, None, "y"),  # synthetic, no size to go by
    "manipnet/rightHand.bvh": (4000, 120, None, "y"),  # a hand: no person's height to go by
    "pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh": (1064, 120, "in", "y"),
    "video2bvh/cxk.bvh": (900, 30, "mm", "z"),
}


def _rot(axis: str, degrees: float) -> np.ndarray:
    a = np.deg2rad(degrees)
    c, s = np.cos(a), np.sin(a)
    k = "XYZ".index(axis)
    i, j = (k + 1) % 3, (k + 2) % 3  # the right-handed pair: Y turns Z towards X
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def reference_positions(bvh, frame: int) -> np.ndarray:
    """``(joints, 3)`` world origins in file units, frame by frame and joint by joint with 3x3
    matrices, straight from the format's rules: rotations about the joint's own axes in the
    listed order, position channels in place of the OFFSET."""
    values, col = bvh.values[frame], 0
    place, turn = {}, {}
    for i, j in enumerate(bvh.joints):
        offset, rot = np.array(j.offset, dtype=float), np.eye(3)
        for name in j.channels:
            if name.endswith("position"):
                offset["XYZ".index(name[0])] = values[col]
            else:
                rot = rot @ _rot(name[0], values[col])
            col += 1
        if j.parent < 0:
            place[i], turn[i] = offset, rot
        else:
            place[i], turn[i] = place[j.parent] + turn[j.parent] @ offset, turn[j.parent] @ rot
    return np.array([place[i] for i in range(len(bvh.joints))])


def _joint_origins(motion) -> np.ndarray:
    """``(F, joints, 3)`` in file units."""
    return forward_kinematics(motion).start[:, list(motion.skeleton.bvh.joint_bones)] / motion.skeleton.unit_m


def test_every_bvh_file_is_in_the_table(mocap_dir):
    on_disk = {p.relative_to(mocap_dir / "bvh").as_posix() for p in (mocap_dir / "bvh").rglob("*.bvh")}
    assert on_disk == set(FILES)


@pytest.mark.parametrize("name", sorted(FILES))
def test_fk_of_each_file_is_what_the_format_says(mocap_dir, name):
    frames, fps, _, _ = FILES[name]
    bvh = parse_bvh((mocap_dir / "bvh" / name).read_bytes(), name)
    assert bvh.values.shape[0] == frames and bvh.fps == fps
    motion = to_motion(bvh, 1.0)
    ours = _joint_origins(motion)
    tolerance = 1e-9 * rest_size(bvh)
    for f in np.unique(np.linspace(0, frames - 1, 9).astype(int)):
        np.testing.assert_allclose(ours[f], reference_positions(bvh, f), rtol=0, atol=tolerance)
    poses = forward_kinematics(motion)
    lengths = np.linalg.norm(poses.end - poses.start, axis=-1)
    assert np.ptp(lengths, axis=0).max() < tolerance  # bones keep their length


@pytest.mark.parametrize("name", sorted(FILES))
def test_bvhio_reads_the_same_world_positions(mocap_dir, name):
    """An independent reader from PyPI (float32 inside, hence the tolerance)."""
    bvhio = pytest.importorskip("bvhio")
    path = mocap_dir / "bvh" / name
    bvh = parse_bvh(path.read_bytes(), name)
    ours = _joint_origins(to_motion(bvh, 1.0))
    root = bvhio.readAsHierarchy(str(path))
    theirs = {j.Name: j for j, _, _ in root.layout()}
    for f in (0, len(ours) // 2, len(ours) - 1):
        root.loadPose(f)
        got = np.array([list(theirs[j.name].PositionWorld) for j in bvh.joints])
        np.testing.assert_allclose(ours[f], got, rtol=0, atol=5e-6 * rest_size(bvh))


def test_position_channels_replace_the_offset(mocap_dir):
    """Bandai Namco repeats each OFFSET in its position channels: added, the head would be at
    283 cm; PyMO's ROOT OFFSET is 35 units up beside absolute root positions."""
    kick = read_bvh(mocap_dir / "bvh/bandai_namco/dataset-1_kick_normal_001.bvh", "cm")
    head = kick.skeleton.bvh.joint_names.index("Head")
    assert 1.30 < _joint_origins(kick)[:, head, 1].max() / 100 < 1.50
    walk = read_bvh(mocap_dir / "bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh", 1.0)
    lowest = forward_kinematics(walk).end[:, :, 1].min(axis=1)  # file units
    assert np.all(np.abs(lowest) < 5)  # the feet on the floor, not 35 units above it


@pytest.mark.parametrize("name", sorted(FILES))
def test_units_and_up_are_guessed_from_the_figure(mocap_dir, name):
    _, _, unit, up = FILES[name]
    motion = read_bvh(mocap_dir / "bvh" / name)
    if unit is not None:
        assert motion.skeleton.unit_m == UNITS_M[unit], motion.skeleton.bvh.unit_note
        assert f"units guessed: {unit} " in motion.skeleton.bvh.unit_note
    assert guess_up(forward_kinematics(motion))[0] == up


def test_the_cmu_conversion_agrees_with_the_asf_amc_of_the_same_take(mocap_dir):
    """fairmotion's 01_01.bvh is CMU 01_01 with a T-pose in front. The conversion drops the
    thorax segment (Neck sits where thorax starts), so the joints above it are the ASF's moved
    by that segment; the others are the same points. Within the BVH's 6 printed decimals."""
    bvh = read_bvh(mocap_dir / "bvh/fairmotion/01_01.bvh", "cmu")
    skel = read_asf(mocap_dir / "cmu_01/01.asf")
    amc = read_amc(mocap_dir / "cmu_01/01_01.amc", skel)
    assert bvh.n_frames == amc.n_frames + 1
    ours = forward_kinematics(bvh).start[1:]
    asf = forward_kinematics(amc)
    joint = dict(zip(bvh.skeleton.bvh.joint_names, bvh.skeleton.bvh.joint_bones))
    same = {
        "Hips": "root",
        "LeftUpLeg": "lfemur",
        "LeftLeg": "ltibia",
        "LeftFoot": "lfoot",
        "LeftToeBase": "ltoes",
        "RightUpLeg": "rfemur",
        "RightLeg": "rtibia",
        "RightFoot": "rfoot",
        "RightToeBase": "rtoes",
        "Spine": "upperback",
        "Spine1": "thorax",
        "Neck": "thorax",
    }
    above = {
        "Neck1": "upperneck",
        "Head": "head",
        "LeftArm": "lhumerus",
        "LeftForeArm": "lradius",
        "LeftHand": "lwrist",
        "RightArm": "rhumerus",
        "RightForeArm": "rradius",
        "RightHand": "rwrist",
    }
    thorax = skel.index["thorax"]
    dropped = asf.end[:, thorax] - asf.start[:, thorax]
    unit = skel.unit_m
    for names, shift in ((same, 0.0), (above, dropped)):
        for b, a in names.items():
            err = np.abs(ours[:, joint[b]] + shift - asf.start[:, skel.index[a]]).max() / unit
            assert err < 2e-4, (b, a, err)  # file units


BAD = [
    (
        "a line too short",
        lambda t: t.replace(t.splitlines()[-1], " ".join(t.splitlines()[-1].split()[:-1])),
        "frame line 2 is too short: expected 57 numbers",
    ),
    ("a line too long", lambda t: t.rstrip() + " 1.0\n", "frame line 2 is too long"),
    ("a frame missing", lambda t: t.replace("Frames:    2", "Frames: 3"), "'Frames: 3' but the file has 2 frame lines"),
    ("a frame too many", lambda t: t.replace("Frames:    2", "Frames: 1"), "more frame lines than 'Frames: 1' says"),
    (
        "an unknown channel",
        lambda t: t.replace("Zrotation Xrotation Yrotation", "Zrotation Xrotation Wrotation", 1),
        "unknown channel 'Wrotation'",
    ),
    ("a missing brace", lambda t: t.replace("ROOT Hips\n{", "ROOT Hips\n", 1), "expected '{', got 'OFFSET'"),
    ("NaN", lambda t: t.replace(t.splitlines()[-1].split()[3], "nan", 1), "expected a finite channel value"),
    ("inf", lambda t: t.replace(t.splitlines()[-1].split()[3], "inf", 1), "expected a finite channel value"),
    ("a word", lambda t: t.replace(t.splitlines()[-1].split()[3], "x1", 1), "expected a number, got 'x1'"),
    ("two roots", lambda t: t.replace("MOTION", "ROOT Other\n{\nOFFSET 0 0 0\n}\nMOTION"), "a second ROOT"),
    ("no motion", lambda t: t[: t.index("MOTION")], "no MOTION line"),
    ("a bad frame time", lambda t: t.replace("Frame Time: 0.033333", "Frame Time: fast"), "expected a Frame Time"),
    ("too many channels", lambda t: t.replace("CHANNELS 6", "CHANNELS 7", 1), "expected a channel count from 0 to 6"),
    (
        "a cut-off hierarchy",
        lambda t: t[: t.index("End Site")] + "MOTION\nFrames: 1\nFrame Time: 0.1\n0\n",
        "the hierarchy ends early",
    ),
]


@pytest.mark.parametrize("what, edit, message", BAD, ids=[b[0] for b in BAD])
def test_bad_bvh_is_refused_with_its_line(mocap_dir, tmp_path, capsys, what, edit, message):
    text = (mocap_dir / "bvh/bvhio/example.bvh").read_text().replace("\r\n", "\n")
    bad = edit(text)
    assert bad != text
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")) as err:
        parse_bvh(bad.encode(), "bad.bvh")
    assert err.value.line is not None
    path = tmp_path / "bad.bvh"
    path.write_text(bad)
    assert main(["export", str(path), "-o", str(tmp_path / "out.npz")]) == 2
    assert f"bad.bvh:{err.value.line}: " in capsys.readouterr().err
    assert not (tmp_path / "out.npz").exists()


def test_a_joint_chain_deeper_than_pythons_recursion_limit_reads():
    depth = 5000
    text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
    text += "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n" for i in range(1, depth))
    text += "}\n" * depth + f"MOTION\nFrames: 1\nFrame Time: 0.1\n{' '.join(['0'] * (depth + 2))}\n"
    assert len(parse_bvh(text.encode()).joints) == depth


@pytest.mark.parametrize("name", sorted(FILES))
def test_bvh_to_bvh_is_exact_to_the_printed_precision(mocap_dir, tmp_path, name):
    path = mocap_dir / "bvh" / name
    motion = read_bvh(path)
    out = write_bvh(motion, tmp_path / "again.bvh")
    a, b = parse_bvh(path.read_bytes()), parse_bvh(out.read_bytes())
    assert [(j.name, j.parent, j.channels) for j in a.joints] == [(j.name, j.parent, j.channels) for j in b.joints]
    np.testing.assert_allclose(b.values, a.values, rtol=0, atol=5e-7 + 1e-12 * np.abs(a.values).max())
    assert b.fps == a.fps


MOTIONS = [
    ("cmu_01/01.asf", "cmu_01/01_01.amc"),
    ("cmu_09/09.asf", "cmu_09/09_12.amc"),
    ("hdm05/HDM_dg.asf", "hdm05/HDM_dg_06-03_03_120.amc"),
    ("jmocap/Run.asf", "jmocap/RUN.AMC"),
    ("jmocap/walk.asf", "jmocap/walk.amc"),
    ("jmocap/14.asf", "jmocap/14.amc"),
    ("nycu_ca2022_hw2/skeleton.asf", "nycu_ca2022_hw2/punch_kick.amc"),
    ("nycu_ca2024_lab2/skeleton.asf", "nycu_ca2024_lab2/acrobatics.amc"),
    ("nycu_ca2024_lab3/walker.ASF", "nycu_ca2024_lab3/walk_fwd_circle.AMC"),
    ("mgr_motiondata/badania.asf", "mgr_motiondata/badania.amc"),
    ("rmocap/backflip.asf", "rmocap/backflip.amc"),
    ("usc_csci520_starter/131-dance.asf", "usc_csci520_output/131_04-dance-bq-N20.amc"),
    ("usc_csci520_starter/135-martialArts.asf", "usc_csci520_starter/135_06-martialArts.amc"),
]


@pytest.mark.parametrize("asf, amc", MOTIONS, ids=[m[1] for m in MOTIONS])
def test_asf_amc_to_bvh_keeps_fk(mocap_dir, tmp_path, asf, amc):
    """FK of the converted file equals FK of the source within 1e-4 file units, joint for joint
    (each BVH joint sits at its bone's start; the End Sites at the leaf bones' ends)."""
    skel = read_asf(mocap_dir / asf)
    motion = read_amc(mocap_dir / amc, skel)
    out = tmp_path / "converted.bvh"
    assert main(["-q", "convert", str(mocap_dir / asf), str(mocap_dir / amc), "-o", str(out)]) == 0
    converted = read_bvh(out, skel.unit_m)
    want = forward_kinematics(motion)
    got = forward_kinematics(converted)
    order = _tree_order(skel.parents)
    err = np.abs(got.start[:, list(converted.skeleton.bvh.joint_bones)] - want.start[:, order]).max() / skel.unit_m
    assert err < 1e-4
    ends = [b for b in order if not np.any(skel.parents == b)]
    tips = [converted.skeleton.index[f"{converted.skeleton.bvh.joint_names[order.index(b)]}>End"] for b in ends]
    assert np.abs(got.end[:, tips] - want.end[:, ends]).max() / skel.unit_m < 1e-4


def test_export_of_a_bvh_names_its_joints_in_file_units(mocap_dir, tmp_path):
    path = mocap_dir / "bvh/video2bvh/cxk.bvh"
    out = tmp_path / "cxk.npz"
    assert main(["-q", "export", str(path), "-o", str(out)]) == 0
    data = np.load(out)
    bvh = parse_bvh(path.read_bytes())
    names = [j.name for j in bvh.joints]
    assert list(data["bone_names"]) == names and list(data["parents"]) == [j.parent for j in bvh.joints]
    assert float(data["fps"]) == 30.0 and data["frame_ids"].tolist() == list(range(900))
    want = reference_positions(bvh, 450)
    np.testing.assert_allclose(np.array([data[n][450] for n in names]), want, atol=1e-6 * rest_size(bvh))
    assert main(["-q", "export", str(path), "-o", str(tmp_path / "m.npz"), "--units", "m"]) == 0
    np.testing.assert_allclose(np.load(tmp_path / "m.npz")["Hips"], data["Hips"] / 1000, atol=1e-12)


def test_warp_of_a_bvh_writes_a_bvh_that_plays_the_warp(mocap_dir, tmp_path):
    path = mocap_dir / "bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh"
    out = tmp_path / "warped.bvh"
    assert main(["-q", "warp", str(path), "--warp", "500:400", "-o", str(out), "--map", str(tmp_path / "m.json")]) == 0
    original, warped = read_bvh(path, 1.0), read_bvh(out, 1.0)
    assert warped.n_frames == original.n_frames
    np.testing.assert_allclose(_joint_origins(warped)[400], _joint_origins(original)[500], atol=1e-4)
    assert json.loads((tmp_path / "m.json").read_text())["keys"][1] == [500, 400]
    assert main(["-q", "warp", str(path), "-o", str(tmp_path / "w.amc")]) == 2  # a BVH has no ASF to go with


def _turned(m, rotation: np.ndarray):
    """The same motion with the whole figure turned by ``rotation`` (3x3): its root's rest frame
    (Acclaim's root orientation) and its root path."""
    from pipeline.rotations import matrix_to_quat, quat_to_euler

    skel = m.skeleton
    angles = skel.axis_angles.copy()
    angles[0] = quat_to_euler(matrix_to_quat(rotation), skel.axis_orders[0])
    t = [skel.channel_names.index(f"root.t{a}") for a in "xyz"]
    ch = m.channels.copy()
    ch[:, t] = m.channels[:, t] @ rotation.T
    turned = skel.replace(axis_angles=angles, root_position_m=rotation @ skel.root_position_m)
    return type(m)(turned, ch, m.frame_ids, m.fps, m.source)


def test_dtw_on_z_up_data_aligns_as_on_the_same_motion_turned_y_up(mocap_dir):
    """Heading-invariant DTW turns each pose about the up axis. A Z-up clip against a copy at
    half speed that faces 90 degrees away (turned about Z) aligns at half speed; the same pair
    turned Y-up gives the same path with up = Y, and reading the Z-up pair as Y-up does not."""
    from pipeline.timewarp.dtw import align

    full = read_bvh(mocap_dir / "bvh/video2bvh/cxk.bvh")
    ref = type(full)(full.skeleton, full.channels[:301], np.arange(301), full.fps, full.source)
    half = type(full)(full.skeleton, full.channels[:301:2], np.arange(151), full.fps, full.source)
    yaw = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 degrees about Z
    to_y_up = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # (x, y, z) -> (x, z, -y)
    mot = _turned(half, yaw)
    z = align(mot, ref, heading_invariant=True, up_axis=2)
    y = align(_turned(half, to_y_up @ yaw), _turned(ref, to_y_up), heading_invariant=True, up_axis=1)
    np.testing.assert_allclose(z.timemap.times, np.arange(301) / 2, atol=1.0)  # the half-speed copy, found
    np.testing.assert_array_equal(z.path, y.path)
    assert z.cost == pytest.approx(y.cost, rel=1e-6)
    assert z.cost == pytest.approx(align(half, ref, heading_invariant=True, up_axis=2).cost, rel=1e-6)
    wrong = align(mot, ref, heading_invariant=True, up_axis=1)
    assert wrong.cost > 2 * z.cost


def _plan(*sets):
    from pipeline.config.load import load_config
    from pipeline.jobs.plan import make_plan

    bvh = [
        "motion.asf=null",
        "motion.amc=null",
        "motion.fps=null",
        "outputs.joint_speed.joint=null",
        "warp.keys=[]",
    ]  # the demo config names its own motion, and its warp keys are for it
    return make_plan(load_config(None, [*bvh, "render.resolution=[160,64]", "render.spp=1", *sets]))


CAMERAS = ("front", "three_quarter", "side", "top", "follow", "follow_side", "turntable", "blueprint")
LAYOUTS = (("view.layout=side_by_side",), ("view.layout=overlay",), ("view.layout=single", "view.show=warped"))


@pytest.mark.parametrize("camera", CAMERAS)
@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda s: s[0].split("=")[1])
def test_every_layout_and_camera_plans_from_a_bvh_config(camera, layout):
    plan = _plan(
        "motion.bvh=data:bvh/bvh_python/test_mocapbank.bvh", "warp.keys=['200:150']", f"camera.preset={camera}", *layout
    )
    assert plan.skeleton.bvh is not None and plan.up == "y"
    assert all(np.isfinite(c.origin).all() for c in plan.cameras)


def test_a_z_up_bvh_stands_upright_on_screen():
    """cxk.bvh is Z-up: turned Y-up for the renderer, its head projects above its feet."""
    from pipeline.rendering.camera import project

    plan = _plan("motion.bvh=data:bvh/video2bvh/cxk.bvh", "camera.preset=front")
    assert plan.up == "z" and "up guessed: z" in " ".join(plan.motion_notes)
    index = plan.skeleton.index
    figure = plan.scenes[0][0].poses
    s = plan.settings
    for j in (0, 300, 899):  # the head is Neck1's End Site in this file
        points = figure.end[j, [index["Neck1>End"], index["LeftFoot"], index["RightFoot"]]]
        head, left, right = project(plan.cameras[0], j, points, s.width, s.height)
        assert head[1] < left[1] - 0.3 * s.height and head[1] < right[1] - 0.3 * s.height  # y grows downwards
    assert _plan("motion.bvh=data:bvh/video2bvh/cxk.bvh", "motion.up=y").up == "y"  # as given, never guessed over


def test_a_bvh_given_as_amc_alone_is_read_as_bvh_and_mixing_is_refused(mocap_dir, tmp_path, capsys):
    plan = _plan("motion.amc=data:bvh/bvhio/example.bvh", "motion.units=in")
    assert plan.skeleton.bvh is not None and plan.skeleton.unit_m == 0.0254
    assert plan.original.fps == 30.0  # from the file's Frame Time
    assert _plan("motion.bvh=data:bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh", "motion.fps=60").original.fps == 60.0
    cfg = tmp_path / "mixed.yaml"
    cfg.write_text("motion:\n  bvh: data:bvh/bvhio/example.bvh\n  asf: builtin:demo\n")
    assert main(["validate", str(cfg)]) == 2
    assert "mixed.yaml:1: motion: give bvh, or asf and amc, not both" in capsys.readouterr().err
    walk = mocap_dir / "bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh"
    assert main(["validate", "--motion", str(walk)]) == 0  # over the demo config's ASF/AMC


def test_a_bvh_config_renders_a_clip_with_its_warp_as_bvh(tmp_path, variant):
    cfg = tmp_path / "walk.yaml"
    cfg.write_text(
        "name: walk\nmotion: {bvh: data:bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh}\n"
        "warp: {keys: ['500:400'], fps: 30}\nrender: {resolution: [96, 48], spp: 1}\n"
        "frames: {start: 100, stop: 104}\noutputs: {gif: false, onion_skin: false}\n"
    )
    assert main(["-q", "render", str(cfg), "--out-dir", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    run = tmp_path / "out" / "walk"
    assert len(list((run / "frames").glob("*.png"))) == 4 and (run / "walk.mp4").stat().st_size > 0
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["motion"]["format"] == "bvh" and manifest["motion"]["metres_per_unit"] == 0.0254
    assert any(n.startswith("units guessed: in") for n in manifest["motion"]["notes"])
    warped = read_bvh(run / "warp" / "warped.bvh", 0.0254)
    assert warped.fps == 30.0 and warped.skeleton.bvh.joint_names[0] == "Hips"


def test_align_on_a_bvh_pair_finds_the_warp_between_them(mocap_dir, tmp_path):
    walk = mocap_dir / "bvh/bvh_python/test_mocapbank.bvh"
    fast = tmp_path / "fast.bvh"
    assert main(["-q", "warp", str(walk), "--speed", "2", "-o", str(fast)]) == 0
    out, resampled = tmp_path / "map.json", tmp_path / "aligned.bvh"
    assert main(["-q", "align", str(walk), str(fast), "-o", str(out), "--bvh", str(resampled)]) == 0
    times = np.array(json.loads(out.read_text())["input_frame"])
    reference = read_bvh(fast)
    assert len(times) == reference.n_frames
    np.testing.assert_allclose(times, 2 * np.arange(len(times)), atol=2.5)  # each fast frame is two of the walk
    assert read_bvh(resampled).n_frames == reference.n_frames


def _chain_bvh(n_joints: int, frames: int = 2) -> bytes:
    """A chain of ``n_joints`` joints with three rotations each."""
    head = [
        "HIERARCHY",
        "ROOT j0",
        "{",
        "OFFSET 0 0 0",
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    ]
    for i in range(1, n_joints):
        head += [f"JOINT j{i}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    head += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * n_joints
    n_channels = 6 + 3 * (n_joints - 1)
    data = [" ".join(["0"] * n_channels)] * frames
    return "\n".join(head + ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"] + data + [""]).encode()


def test_a_short_frame_line_before_a_long_one_is_refused_at_the_short_one():
    """The totals agree (one value missing, one too many), so a reader of the whole block would
    take every later value one channel late."""
    from pipeline.mocap.bvh import parse_bvh

    text = _chain_bvh(3, frames=4).decode().splitlines()
    first = next(i for i, line in enumerate(text) if line.startswith("Frame Time")) + 1
    text[first + 1] = " ".join(text[first + 1].split()[:-1])
    text[first + 2] += " 0"
    with pytest.raises(InputError, match="frame line 2 is too short") as err:
        parse_bvh("\n".join(text).encode(), "shifted.bvh")
    assert err.value.line == first + 2


def test_the_joint_count_has_a_limit():
    """Parsing was quadratic in joints (10 000 took 10.1 s, 20 000 29.2 s, with no limit); it is
    linear now (docs/safety.md), and past the limit a file is refused at once, at its line."""
    from pipeline import limits
    from pipeline.mocap.bvh import parse_bvh

    with pytest.raises(InputError, match=f"more than {limits.JOINTS} joints") as err:
        parse_bvh(_chain_bvh(limits.JOINTS + 1), "big.bvh")
    assert err.value.line == 2 + 4 * limits.JOINTS
