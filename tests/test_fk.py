"""Forward kinematics: hand-computed cases for each convention, and invariants."""

from __future__ import annotations

import numpy as np
import pytest
from asf_text import amc, asf, bone, chain_asf

from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.amc import parse_amc
from pipeline.mocap.asf import parse_asf
from pipeline.mocap.motion import Motion

INCH = 0.0254  # `length 1.0`: one unit is one inch


def one_bone(direction="0 0 1", axis="0 0 0 XYZ", dof="rx ry rz", root_order="TX TY TZ RX RY RZ", units=None, **kw):
    kwargs = {"units": units} if units else {}
    return parse_asf(
        asf([bone("a", direction, "1", axis=axis, dof=dof)], ["root a"], root_order=root_order, **kwargs, **kw)
    )


def end_of(skel, lines, header=":DEGREES", bone_name="a"):
    m = parse_amc(amc([(1, lines)], header=header), skel)
    return forward_kinematics(m).end[0, skel.index[bone_name]] / INCH


def test_rest_pose_is_directions_times_lengths_down_the_tree():
    skel = parse_asf(chain_asf(position="1 2 3"))
    p = forward_kinematics(Motion.rest(skel, 3))
    root = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(p.end[:, 0] / INCH, np.tile(root, (3, 1)))
    np.testing.assert_allclose(p.end[:, 1] / INCH, np.tile(root + [0, 1, 0], (3, 1)))
    np.testing.assert_allclose(p.end[:, 2] / INCH, np.tile(root + [0, 1, 0] + [2, 0, 0], (3, 1)))
    np.testing.assert_allclose(p.start[:, 1], p.end[:, 0])  # children of the root start at it
    np.testing.assert_allclose(p.rotation, np.broadcast_to(np.eye(3), p.rotation.shape), atol=1e-15)


def test_axis_turns_the_dof_axes():
    """axis 0 0 90 XYZ: C = Rz(90), so the bone's rx turns about C x = world y; z goes to x."""
    skel = one_bone(direction="0 0 1", axis="0 0 90 XYZ", dof="rx")
    np.testing.assert_allclose(end_of(skel, ["root 0 0 0 0 0 0", "a 90"]), [1, 0, 0], atol=1e-12)


def test_axis_order_token_is_honoured():
    """Same angles (90 90 0), two orders; dof rz turns about C z.
    XYZ: C = Ry(90) Rx(90), C z = -y, so z -> -x.   ZYX: C = Rx(90) Ry(90), C z = x, so z -> -y."""
    lines = ["root 0 0 0 0 0 0", "a 90"]
    xyz = one_bone(direction="0 0 1", axis="90 90 0 XYZ", dof="rz")
    zyx = one_bone(direction="0 0 1", axis="90 90 0 ZYX", dof="rz")
    np.testing.assert_allclose(end_of(xyz, lines), [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(end_of(zyx, lines), [0, -1, 0], atol=1e-12)


def test_dof_order_decides_value_mapping_and_composition():
    """'rx rz' 90 90: M = Rz Rx, y -> z.   'rz rx' 90 90: M = Rx Rz, y -> -x."""
    lines = ["root 0 0 0 0 0 0", "a 90 90"]
    np.testing.assert_allclose(end_of(one_bone("0 1 0", dof="rx rz"), lines), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(end_of(one_bone("0 1 0", dof="rz rx"), lines), [-1, 0, 0], atol=1e-12)
    # the first value goes to the first token: 'rz rx' with 90 0 is a pure z turn
    np.testing.assert_allclose(
        end_of(one_bone("1 0 0", dof="rz rx"), ["root 0 0 0 0 0 0", "a 90 0"]), [0, 1, 0], atol=1e-12
    )


def test_absent_axes_are_identity():
    np.testing.assert_allclose(
        end_of(one_bone("1 0 0", dof="ry"), ["root 0 0 0 0 0 0", "a 90"]), [0, 0, -1], atol=1e-12
    )


def test_root_order_maps_values_and_composes_in_token_order():
    """RZ RY RX (BioVision) with rz=90, ry=90: M = Ry Rz, x -> y.  RX RY RZ, same angles: Rz Ry, x -> -z."""
    bio = one_bone("1 0 0", dof="", root_order="TX TY TZ RZ RY RX")
    cmu = one_bone("1 0 0", dof="", root_order="TX TY TZ RX RY RZ")
    np.testing.assert_allclose(end_of(bio, ["root 0 0 0 90 90 0"]), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(end_of(cmu, ["root 0 0 0 0 90 90"]), [0, 0, -1], atol=1e-12)


def test_root_translation_follows_order_tokens_and_adds_position():
    skel = one_bone("1 0 0", dof="", root_order="RX RY RZ TX TY TZ", position="1 1 1")
    m = parse_amc(amc([(1, ["root 0 0 0 5 6 7"])]), skel)
    np.testing.assert_allclose(forward_kinematics(m).root_position[0] / INCH, [6, 7, 8])
    np.testing.assert_allclose(m.root_translation_m()[0] / INCH, [5, 6, 7])


def test_root_orientation_is_applied_before_the_motion():
    """G_root = O M_root with O = Rz(90) (orientation 0 0 90): the motion turns in the rotated frame.
    M = I: x -> y.  M = Ry(90): Rz Ry x = Rz(-z) = -z.  M = Rx(90): Rz Rx x = Rz x = y.
    (M O would give y, y and z.)"""
    skel = one_bone("1 0 0", dof="", orientation="0 0 90")
    np.testing.assert_allclose(end_of(skel, ["root 0 0 0 0 0 0"]), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(end_of(skel, ["root 0 0 0 0 90 0"]), [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(end_of(skel, ["root 0 0 0 90 0 0"]), [0, 1, 0], atol=1e-12)


def test_parent_rotation_carries_children():
    skel = parse_asf(chain_asf())  # a: up 1 (rx ry rz), b: +x 2 (rx rz)
    # a.rz = 90 turns a (up) to -x and b (+x) to +y
    end = forward_kinematics(parse_amc(amc([(1, ["root 0 0 0 0 0 0", "a 0 0 90", "b 0 0"])]), skel)).end[0] / INCH
    np.testing.assert_allclose(end[1], [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(end[2], [-1, 2, 0], atol=1e-12)


def test_degrees_and_radians_agree():
    skel = parse_asf(chain_asf())
    deg = parse_amc(amc([(1, ["root 1 2 3 10 20 30", "a 40 50 60", "b 70 80"])], header=":DEGREES"), skel)
    rad_vals = np.deg2rad([10, 20, 30, 40, 50, 60, 70, 80])
    rad = parse_amc(
        amc(
            [
                (
                    1,
                    [
                        "root 1 2 3 " + " ".join(f"{v!r}" for v in rad_vals[:3].tolist()),
                        "a " + " ".join(f"{v!r}" for v in rad_vals[3:6].tolist()),
                        "b " + " ".join(f"{v!r}" for v in rad_vals[6:].tolist()),
                    ],
                )
            ],
            header=":RADIANS",
        ),
        skel,
    )
    np.testing.assert_allclose(forward_kinematics(deg).end, forward_kinematics(rad).end, atol=1e-14)


def test_file_units_become_metres():
    cmu = parse_asf(chain_asf(units="  length 0.45\n  angle deg", position="0 0 0"))
    unit = 0.0254 / 0.45
    m = parse_amc(amc([(1, ["root 10 0 0 0 0 0", "a 0 0 0", "b 0 0"])]), cmu)
    p = forward_kinematics(m)
    np.testing.assert_allclose(p.end[0, 0], [10 * unit, 0, 0])
    np.testing.assert_allclose(p.end[0, 2], [(10 + 2) * unit, unit, 0])
    assert unit == pytest.approx(0.056444, abs=1e-6)


def test_length_and_translation_dofs_on_a_bone():
    skel = parse_asf(asf([bone("a", "1 0 0", "2", axis="0 0 90 XYZ", dof="l tx")], ["root a"]))
    m = parse_amc(amc([(1, ["root 0 0 0 0 0 0", "a 1 3"])]), skel)
    p = forward_kinematics(m)
    # tx = 3 along C x = world y moves the start; l = 1 stretches 2 -> 3 along +x
    np.testing.assert_allclose(p.start[0, 1] / INCH, [0, 3, 0], atol=1e-12)
    np.testing.assert_allclose(p.end[0, 1] / INCH, [3, 3, 0], atol=1e-12)


def test_frames_are_independent_and_slicing_keeps_them():
    skel = parse_asf(chain_asf())
    lines = [(n, ["root 0 0 0 0 0 0", f"a {n * 10} 0 0", "b 0 0"]) for n in range(1, 6)]
    p = forward_kinematics(parse_amc(amc(lines), skel))
    single = forward_kinematics(parse_amc(amc(lines[2:3]), skel))
    np.testing.assert_allclose(p.end[2], single.end[0])
    np.testing.assert_allclose(p[2].end[0], single.end[0])
    assert p[1:3].n_frames == 2 and p[[0, 4]].frame_ids.tolist() == [1, 5]
