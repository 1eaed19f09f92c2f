"""Every file in ../shared/mocap (or $MOCAP_DATA): it loads and its FK is consistent, or it is
rejected with a message that says why. The table below is the decision for each file."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.bench.baselines import fk_per_frame, parse_amc_per_line
from pipeline.cli import main
from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.amc import parse_amc, read_amc
from pipeline.mocap.asf import parse_asf, read_asf

pytestmark = pytest.mark.realdata

# ASF file -> None if it loads, else a regex the error must match (and why).
SKELETONS = {
    "cmu_01/01.asf": None,  # CRLF
    "cmu_02/02.asf": None,
    "cmu_09/09.asf": None,  # CRLF
    "hdm05/HDM_dg.asf": None,  # CRLF, other lab
    "jmocap/14.asf": None,  # CRLF
    "jmocap/Run.asf": None,  # BioVision: root order TX TY TZ RZ RY RX, zero-length and dof-less bones
    "jmocap/walk.asf": None,  # BioVision, a comment line with a leading space
    # hand-made test file: two bones share id 3; ids must be unique, so it is rejected
    "jmocap/skel.asf": r"skel\.asf:42: duplicate bone id 3 for 'lwrist'",
    "mgr_motiondata/badania.asf": None,  # lower-case axis tokens, zero-length bones with direction 0 0 0
    "mgr_motiondata/iniini.asf": None,
    "mgr_motiondata/modelTemplate.asf": None,  # empty :name
    "nctu_ca2020_hw2/Skeleton.asf": None,  # trailing spaces
    "nycu_ca2022_hw2/skeleton.asf": None,  # CRLF, dof subsets
    "nycu_ca2024_lab2/skeleton.asf": None,
    "nycu_ca2024_lab3/walker.ASF": None,
    "rmocap/backflip.asf": None,
    "usc_csci520_starter/07-walk.asf": None,
    "usc_csci520_starter/09-run.asf": None,
    "usc_csci520_starter/131-dance.asf": None,
    "usc_csci520_starter/135-martialArts.asf": None,
}

# AMC file, its ASF, expected frame count (SOURCES.md), first and last frame id.
MOTIONS = [
    ("cmu_01/01_01.amc", "cmu_01/01.asf", 2751, 1, 2751),  # CRLF, an extra comment in the header
    ("cmu_02/02_01.amc", "cmu_02/02.asf", 343, 1, 343),
    ("cmu_09/09_12.amc", "cmu_09/09.asf", 1918, 1, 1918),
    ("hdm05/HDM_dg_06-03_03_120.amc", "hdm05/HDM_dg.asf", 202, 1, 202),  # Latin-1 byte in the header
    ("jmocap/14.amc", "jmocap/14.asf", 22, 99, 120),  # frame numbers start at 99
    ("jmocap/14_24.amc", "jmocap/14.asf", 3702, 1, 3702),
    ("jmocap/RUN.AMC", "jmocap/Run.asf", 38, 1, 38),  # values in RZ RY RX root order
    ("jmocap/walk.amc", "jmocap/walk.asf", 58, 1, 58),
    ("mgr_motiondata/badania.amc", "mgr_motiondata/badania.asf", 1, 1, 1),  # zeros for dof-less bones
    ("mgr_motiondata/iniini.amc", "mgr_motiondata/iniini.asf", 0, None, None),  # an empty motion
    ("mgr_motiondata/modelTemplate.amc", "mgr_motiondata/modelTemplate.asf", 1, 1, 1),
    ("nycu_ca2022_hw2/punch_kick.amc", "nycu_ca2022_hw2/skeleton.asf", 450, 1, 450),
    ("nycu_ca2022_hw2/walk.amc", "nycu_ca2022_hw2/skeleton.asf", 148, 1, 148),
    ("nycu_ca2022_hw2/running.amc", "nycu_ca2022_hw2/skeleton.asf", 148, 1, 148),
    ("nycu_ca2022_hw2/punch_kick.amc", "nctu_ca2020_hw2/Skeleton.asf", 450, 1, 450),
    ("nycu_ca2024_lab2/IK.amc", "nycu_ca2024_lab2/skeleton.asf", 1, 1, 1),  # legs first
    ("nycu_ca2024_lab2/acrobatics.amc", "nycu_ca2024_lab2/skeleton.asf", 2422, 1, 2422),  # no final newline
    ("nycu_ca2024_lab2/gymnastics.amc", "nycu_ca2024_lab2/skeleton.asf", 481, 1, 481),
    ("nycu_ca2024_lab2/jump.amc", "nycu_ca2024_lab2/skeleton.asf", 410, 1, 410),
    ("nycu_ca2024_lab2/shoot.amc", "nycu_ca2024_lab2/skeleton.asf", 329, 1, 329),
    ("nycu_ca2024_lab3/walk_fwd_circle.AMC", "nycu_ca2024_lab3/walker.ASF", 5309, 1, 5309),
    ("rmocap/backflip.amc", "rmocap/backflip.asf", 247, 1, 247),
    # USC writer: :FORCE-ALL-JOINTS-BE-3DOF, legs first, -0 tokens
    ("usc_csci520_output/131_04-dance-bq-N20.amc", "usc_csci520_starter/131-dance.asf", 1086, 1, 1086),
    ("usc_csci520_starter/07_05-walk.amc", "usc_csci520_starter/07-walk.asf", 517, 1, 517),
    ("usc_csci520_starter/09_06-run.amc", "usc_csci520_starter/09-run.asf", 141, 1, 141),
    ("usc_csci520_starter/131_04-dance.amc", "usc_csci520_starter/131-dance.asf", 1086, 1, 1086),
    ("usc_csci520_starter/135_06-martialArts.amc", "usc_csci520_starter/135-martialArts.asf", 3261, 1, 3261),
]


def test_every_file_is_in_the_tables(mocap_dir):
    on_disk = {
        p.relative_to(mocap_dir).as_posix() for p in mocap_dir.rglob("*") if p.suffix.lower() in (".asf", ".amc")
    }
    listed = set(SKELETONS) | {m for m, *_ in MOTIONS} | {"jmocap/skel.amc"}
    assert on_disk == listed


@pytest.mark.parametrize("asf", sorted(SKELETONS))
def test_skeleton(mocap_dir, asf):
    expected = SKELETONS[asf]
    if expected is not None:
        with pytest.raises(InputError, match=expected):
            read_asf(mocap_dir / asf)
        return
    skel = read_asf(mocap_dir / asf)
    assert skel.bone_names[0] == "root"
    assert np.all(np.isfinite(skel.lengths_m)) and np.all(skel.lengths_m >= 0)
    norms = np.linalg.norm(skel.directions[1:], axis=1)
    assert np.allclose(norms[skel.lengths_m[1:] > 0], 1.0)
    # every bone reachable: the topological order covers the tree once
    assert sorted(skel.topological_order) == list(range(skel.n_bones))


def test_skel_amc_is_rejected_for_its_frame_numbers(mocap_dir):
    """skel.amc repeats frame numbers (1..6, 4, 5, 6, 6, 4, 5): rejected even with a valid skeleton."""
    text = (
        (mocap_dir / "jmocap/skel.asf").read_bytes().replace(b"id 3\r\n     name lwrist", b"id 4\r\n     name lwrist")
    )
    skel = parse_asf(text, "skel-fixed.asf")
    with pytest.raises(InputError, match=r"skel\.amc:34: decreasing frame number 4 after 6"):
        read_amc(mocap_dir / "jmocap/skel.amc", skel)


@pytest.mark.parametrize(
    "amc,asf,n_frames,first,last", MOTIONS, ids=[f"{m}+{a.split('/')[-1]}" for m, a, *_ in MOTIONS]
)
def test_motion_loads_and_fk_is_consistent(mocap_dir, amc, asf, n_frames, first, last):
    skel = read_asf(mocap_dir / asf)
    data = (mocap_dir / amc).read_bytes()
    motion = parse_amc(data, skel, mocap_dir / amc)
    assert motion.n_frames == n_frames
    if n_frames:
        assert (motion.frame_ids[0], motion.frame_ids[-1]) == (first, last)
    # the simple line-by-line reader agrees exactly
    slow = parse_amc_per_line(data, skel)
    np.testing.assert_array_equal(motion.frame_ids, slow.frame_ids)
    np.testing.assert_allclose(motion.channels, slow.channels, rtol=0, atol=1e-12)

    poses = forward_kinematics(motion)
    s = motion.skeleton
    # bone lengths hold in every frame
    lengths = np.linalg.norm(poses.end - poses.start, axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(s.lengths_m, lengths.shape), atol=1e-9)
    # bones start where their parents end
    np.testing.assert_allclose(poses.start[:, 1:], poses.end[:, s.parents[1:]], atol=1e-12)
    # the root follows position + the AMC's translation
    np.testing.assert_allclose(poses.root_position, s.root_position_m + motion.root_translation_m(), atol=1e-12)
    # rotations are rotations
    if n_frames:
        r = poses.rotation
        np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-9)
        # and the frame-by-frame matrix FK agrees
        frames = np.unique(np.linspace(0, n_frames - 1, 7).astype(int))
        np.testing.assert_allclose(poses.end[frames], fk_per_frame(motion, frames), atol=1e-9)


@pytest.mark.parametrize("amc,asf", [(m, a) for m, a, n, *_ in MOTIONS if n], ids=[m for m, _, n, *_ in MOTIONS if n])
def test_open_capsule_ends_stay_inside_their_joints(mocap_dir, amc, asf):
    """Every skeleton here, posed by its motion: the capsule ends an opaque figure leaves open are
    inside a joint sphere's mesh in every frame checked (odd bones included: zero-length, dof-less)."""
    from mesh_checks import assert_open_ends_buried

    from pipeline.geometry.capsules import build_rig, rig_mesh
    from pipeline.geometry.radii import bone_radii

    skel = read_asf(mocap_dir / asf)
    motion = read_amc(mocap_dir / amc, skel)
    poses = forward_kinematics(motion)
    poses = poses[np.unique(np.linspace(0, poses.n_frames - 1, 5).astype(int))]
    rig = build_rig(skel, bone_radii(skel))
    pos, _ = rig_mesh(rig, poses)
    assert assert_open_ends_buried(rig, poses, pos.astype(np.float64)) > 0


def test_hdm05_header_is_latin1_and_reads(mocap_dir):
    raw = (mocap_dir / "hdm05/HDM_dg_06-03_03_120.amc").read_bytes()
    assert b"\xfc" in raw.split(b"\n", 1)[0]  # the premise
    skel = read_asf(mocap_dir / "hdm05/HDM_dg.asf")
    assert read_amc(mocap_dir / "hdm05/HDM_dg_06-03_03_120.amc", skel).n_frames == 202


def test_biovision_root_order(mocap_dir):
    """Run.asf's root order is TX TY TZ RZ RY RX: values 4-6 are rz, ry, rx, composed Rx Ry Rz."""
    skel = read_asf(mocap_dir / "jmocap/Run.asf")
    assert skel.dofs[0] == ("tx", "ty", "tz", "rz", "ry", "rx")
    motion = read_amc(mocap_dir / "jmocap/RUN.AMC", skel)
    # frame 1: root -1.244205 36.710186 7.591899 0.958161 4.190043 -18.282991
    rz, ry, rx = np.deg2rad([0.958161, 4.190043, -18.282991])
    np.testing.assert_allclose(motion.bone_channels("root")[0, 3:], [rz, ry, rx])
    from pipeline.rotations import axis_quat, quat_multiply, quat_to_matrix

    expected = quat_to_matrix(quat_multiply(axis_quat("x", rx), quat_multiply(axis_quat("y", ry), axis_quat("z", rz))))
    np.testing.assert_allclose(forward_kinematics(motion).rotation[0, 0], expected, atol=1e-12)


def test_usc_three_dof_file_matches_the_original_at_its_keys(mocap_dir):
    """131_04-dance-bq-N20 keeps every 21st frame of 131_04 as a key: the poses agree there exactly,
    which holds only if the forced third axes are read (they reach 33 degrees on rthumb)."""
    skel = read_asf(mocap_dir / "usc_csci520_starter/131-dance.asf")
    forced = read_amc(mocap_dir / "usc_csci520_output/131_04-dance-bq-N20.amc", skel)
    original = read_amc(mocap_dir / "usc_csci520_starter/131_04-dance.amc", skel)
    assert forced.skeleton.dofs[forced.skeleton.index["lfoot"]] == ("rx", "ry", "rz")
    assert np.rad2deg(np.abs(forced.bone_channels("rthumb")[:, 1])).max() > 30
    a, b = forward_kinematics(forced).end, forward_kinematics(original).end
    keys = np.arange(0, original.n_frames, 21)
    np.testing.assert_allclose(a[keys], b[keys], atol=1e-6)


def test_same_skeleton_different_bytes(mocap_dir):
    """The 2020 skeleton has the 2022 values with LF ends and trailing spaces: identical FK."""
    a = read_asf(mocap_dir / "nctu_ca2020_hw2/Skeleton.asf")
    b = read_asf(mocap_dir / "nycu_ca2022_hw2/skeleton.asf")
    amc = mocap_dir / "nycu_ca2022_hw2/punch_kick.amc"
    np.testing.assert_allclose(
        forward_kinematics(read_amc(amc, a)).end, forward_kinematics(read_amc(amc, b)).end, atol=1e-12
    )


@pytest.mark.parametrize("amc,asf", [(m, a) for m, a, *_ in MOTIONS])
def test_export_command_on_every_loadable_file(mocap_dir, tmp_path, amc, asf):
    out = tmp_path / "joints.npz"
    assert main(["-q", "export", str(mocap_dir / asf), str(mocap_dir / amc), "-o", str(out), "--units", "m"]) == 0
    data = np.load(out)
    assert data["bone_names"][0] == "root"
    n = int(data["frame_ids"].shape[0])
    assert data["root"].shape == (n, 3)


@pytest.mark.parametrize("amc_name, asf_name", [(m[0], m[1]) for m in MOTIONS if SKELETONS.get(m[1]) is None])
def test_parsing_in_small_pieces_reads_every_file_the_same(mocap_dir, monkeypatch, amc_name, asf_name):
    """Big files are parsed piece by piece (bounded memory); pieces of a few kilobytes, cut at
    frame lines, must give the same motion as one piece, holds across pieces included."""
    from pipeline.mocap import amc as amc_module

    skel = read_asf(mocap_dir / asf_name)
    whole = read_amc(mocap_dir / amc_name, skel)
    monkeypatch.setattr(amc_module, "CHUNK_BYTES", 3000)
    pieces = read_amc(mocap_dir / amc_name, skel)
    np.testing.assert_array_equal(pieces.channels, whole.channels)
    np.testing.assert_array_equal(pieces.frame_ids, whole.frame_ids)
