"""AMC reader: layout, units, header options, missing bones, and every kind of bad file."""

from __future__ import annotations

import numpy as np
import pytest
from asf_text import amc, asf, bone, chain_asf

from pipeline.bench.baselines import parse_amc_per_line
from pipeline.errors import InputError
from pipeline.mocap.amc import parse_amc, read_amc
from pipeline.mocap.asf import parse_asf

SKEL = parse_asf(chain_asf(units="  length 0.45\n  angle deg"), "chain.asf")
UNIT = 0.0254 / 0.45


def frame(n, root="1 2 3 10 20 30", a="1 2 3", b="4 5"):
    return (n, [f"root {root}", f"a {a}", f"b {b}"])


def test_values_fill_dofs_in_order_and_convert_units():
    m = parse_amc(amc([frame(1), frame(2, a="-1 -2 -3")]), SKEL)
    assert m.channels.shape == (2, 11)
    np.testing.assert_allclose(m.bone_channels("root")[0], [UNIT, 2 * UNIT, 3 * UNIT, *np.deg2rad([10, 20, 30])])
    np.testing.assert_allclose(m.bone_channels("a")[1], np.deg2rad([-1, -2, -3]))
    np.testing.assert_allclose(m.bone_channels("b")[0], np.deg2rad([4, 5]))
    np.testing.assert_array_equal(m.frame_ids, [1, 2])
    assert m.fps == 120.0


def test_frame_rate_is_settable():
    assert parse_amc(amc([frame(1)]), SKEL, fps=30).fps == 30.0


def test_radians_header_and_asf_angle_default():
    m = parse_amc(amc([frame(1, a="0.1 0.2 0.3")], header=":RADIANS"), SKEL)
    np.testing.assert_allclose(m.bone_channels("a")[0], [0.1, 0.2, 0.3])
    rad_skel = parse_asf(chain_asf(units="  length 1\n  angle rad"))
    m = parse_amc(amc([frame(1, a="0.1 0.2 0.3")], header=""), rad_skel)  # no header: the ASF's unit
    np.testing.assert_allclose(m.bone_channels("a")[0], [0.1, 0.2, 0.3])
    m = parse_amc(amc([frame(1, a="10 20 30")], header=""), SKEL)
    np.testing.assert_allclose(m.bone_channels("a")[0], np.deg2rad([10, 20, 30]))


def test_bone_lines_in_any_order_comments_blank_lines_crlf_and_own_frame_numbers():
    text = (
        "# made by hand\n:FULLY-SPECIFIED\n# another\n:DEGREES\n\n"
        "99\nb 4 5\n# a comment between bones\nroot 1 2 3 10 20 30\n\na 1 2 3   # trailing comment\n"
        "100\na 7 8 9\nroot 0 0 0 0 0 0\nb 0 0\n"
    ).replace("\n", "\r\n")
    m = parse_amc(text, SKEL)
    np.testing.assert_array_equal(m.frame_ids, [99, 100])
    np.testing.assert_allclose(m.bone_channels("a"), np.deg2rad([[1, 2, 3], [7, 8, 9]]))
    np.testing.assert_allclose(m.bone_channels("b")[0], np.deg2rad([4, 5]))


def test_tabs_and_no_final_newline():
    text = amc([frame(1)]).replace(" ", "\t").rstrip("\n")
    assert parse_amc(text, SKEL).n_frames == 1


def test_empty_and_one_frame_motions():
    empty = parse_amc(":FULLY-SPECIFIED\n:DEGREES\n", SKEL)
    assert empty.channels.shape == (0, SKEL.n_channels) and empty.frame_ids.shape == (0,)
    assert parse_amc(amc([frame(7)]), SKEL).frame_ids.tolist() == [7]


def test_bone_missing_everywhere_keeps_rest_pose(caplog):
    m = parse_amc(amc([(1, ["root 0 0 0 0 0 0", "a 1 2 3"]), (2, ["root 0 0 0 0 0 0", "a 1 2 3"])]), SKEL)
    assert np.all(m.bone_channels("b") == 0)
    assert "keep the rest pose" in caplog.text


def test_bone_missing_from_some_frames_holds_its_last_value_without_fully_specified():
    frames = [frame(1, a="1 2 3"), (2, ["root 0 0 0 0 0 0", "b 0 0"]), frame(3, a="7 8 9")]
    m = parse_amc(amc(frames, header=":DEGREES"), SKEL)
    np.testing.assert_allclose(np.rad2deg(m.bone_channels("a")), [[1, 2, 3], [1, 2, 3], [7, 8, 9]])
    # before its first line a bone is at rest
    frames = [(1, ["root 0 0 0 0 0 0", "b 0 0"]), frame(2, a="4 5 6")]
    m = parse_amc(amc(frames, header=":DEGREES"), SKEL)
    np.testing.assert_allclose(np.rad2deg(m.bone_channels("a")), [[0, 0, 0], [4, 5, 6]])


def test_bone_missing_from_some_frames_is_an_error_when_fully_specified():
    frames = [frame(1), frame(2), (3, ["root 0 0 0 0 0 0", "b 0 0"])]
    with pytest.raises(InputError, match=r"m\.amc:11: frame 3 has no line for bone 'a'.*FULLY-SPECIFIED"):
        parse_amc(amc(frames), SKEL, "m.amc")


def test_truncated_last_frame_is_caught():
    text = amc([frame(1), frame(2)]) + "3\nroot 0 0 0 0 0 0\n"
    with pytest.raises(InputError, match="frame 3 has no line for bone 'a'"):
        parse_amc(text, SKEL)


def test_dofless_bone_lines_with_zeros_are_accepted_and_nonzero_rejected():
    skel = parse_asf(asf([bone("pad", "1 0 0", "1"), bone("a", dof="rx")], ["root pad", "pad a"]))
    ok = amc([(1, ["root 0 0 0 0 0 0", "pad 0 0 0", "a 5"])])
    assert parse_amc(ok, skel).bone_channels("a")[0, 0] == pytest.approx(np.deg2rad(5))
    bad = amc([(1, ["root 0 0 0 0 0 0", "pad 0 2 0", "a 5"])])
    with pytest.raises(InputError, match=r":5: bone 'pad' has dof none but its line moves it by 2"):
        parse_amc(bad, skel)


def test_force_all_joints_be_3dof_widens_rotating_bones():
    """USC layout: own dofs first, missing axes after in x, y, z order; composed x, then y, then z."""
    text = amc([frame(1, b="4 5 6")], header=":FULLY-SPECIFIED\n:FORCE-ALL-JOINTS-BE-3DOF\n:DEGREES")
    m = parse_amc(text, SKEL)
    j = m.skeleton.index["b"]
    assert m.skeleton.dofs[j] == ("rx", "ry", "rz")
    # b's own dofs are rx rz: 4 -> rx, 5 -> rz, then the missing ry = 6
    np.testing.assert_allclose(np.rad2deg(m.bone_channels("b")[0]), [4, 6, 5])
    assert SKEL.dofs[j] == ("rx", "rz")  # the given skeleton is untouched


@pytest.mark.parametrize(
    "text, message",
    [
        (amc([frame(1, a="1 2")]), r"m\.amc:5: expected 3 values for bone 'a' \(dof rx ry rz\), got 2"),
        (amc([frame(1, b="1 2 3")]), r":6: expected 2 values for bone 'b' \(dof rx rz\), got 3"),
        (amc([frame(1), (2, ["root 0 0 0 0 0 0", "a 1 2 3", "c 1"])]), r":10: unknown bone 'c'"),
        (amc([frame(1, a="1 x 3")]), r":5: expected a number, got 'x'"),
        (amc([frame(1, a="1 2.5.1 3")]), r":5: expected a finite number, got '2.5.1'"),
        (amc([frame(1, a="1 -nan 3")]), r":5: expected a finite number, got '-nan'"),
        (amc([frame(1, a="1 0x10 3")]), r":5: expected a finite number, got '0x10'"),
        (amc([frame(2), frame(2)]), r":7: duplicate frame number 2 after 2"),
        (amc([frame(3), frame(2)]), r":7: decreasing frame number 2 after 3"),
        (
            amc([frame(1), (2, ["root 0 0 0 0 0 0", "a 1 2 3", "a 1 2 3", "b 0 0"])]),
            r":10: bone 'a' appears twice in frame 2",
        ),
        (
            ":FULLY-SPECIFIED\n:DEGREES\nroot 0 0 0 0 0 0\n1\n",
            r":3: expected a frame number before the first bone line",
        ),
        (amc([frame(1)]) + "2 3\n", r":7: expected a frame number alone on its line"),
        (amc([frame(1)]) + "2.5\n", r":7: expected an integer frame number, got 2.5"),
        (amc([frame(1)]) + ":DEGREES\n", r":7: unexpected keyword among the frames"),
        (":DEGREES\n:RADIANS\n1\n", r"both :DEGREES and :RADIANS"),
        (amc([frame(1)]).replace("root", "ROOT"), r"unknown bone 'ROOT'.*\(the root is written 'root'\)"),
    ],
)
def test_bad_files_name_file_line_and_what_was_expected(text, message):
    with pytest.raises(InputError, match=message):
        parse_amc(text, SKEL, "m.amc")


def test_long_unknown_name_is_reported():
    with pytest.raises(InputError, match="unknown bone .a_very_long_bone_name_indeed.: not in the skeleton"):
        parse_amc(amc([(1, ["a_very_long_bone_name_indeed 1"])]), SKEL)


def test_bulk_reader_matches_per_line_reader_on_irregular_files():
    """Shuffled bone order per frame, comments and missing bones take the general path."""
    rng = np.random.default_rng(3)
    frames = []
    for n in range(1, 40):
        lines = [
            f"root {' '.join(f'{v:.4f}' for v in rng.normal(size=6))}",
            f"a {' '.join(f'{v:.4f}' for v in rng.normal(size=3) * 50)}",
            f"b {' '.join(f'{v:.4f}' for v in rng.normal(size=2) * 50)}",
        ]
        rng.shuffle(lines)
        if n % 7 == 0:
            lines.pop()
        frames.append((n, lines + (["# note"] if n % 5 == 0 else [])))
    text = amc(frames, header=":DEGREES")
    fast = parse_amc(text, SKEL)
    slow = parse_amc_per_line(text.encode(), SKEL)
    np.testing.assert_allclose(fast.channels, slow.channels, atol=1e-15)


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read motion file"):
        read_amc(tmp_path / "nope.amc", SKEL)


def test_pieces_keep_line_numbers_holds_and_frame_order(monkeypatch):
    """Errors in a later piece name their line in the file; a bone left out at the start of a
    piece holds its value from the piece before; frame numbers must increase across pieces."""
    from pipeline.mocap import amc as amc_module

    frames = [(i, ["root 0 0 0 0 0 0", f"a {i} 0 0"] if i % 3 == 1 else ["root 0 0 0 0 0 0"]) for i in range(1, 30)]
    text = amc(frames, ":DEGREES").encode()
    whole = parse_amc(text, SKEL)
    monkeypatch.setattr(amc_module, "CHUNK_BYTES", 40)
    assert len(amc_module._chunks(text, 0)) > 5
    pieces = parse_amc(text, SKEL)
    np.testing.assert_array_equal(pieces.channels, whole.channels)
    np.testing.assert_allclose(np.rad2deg(pieces.bone_channels("a")[:7, 0]), [1, 1, 1, 4, 4, 4, 7])
    back = text.replace(b"\n27\n", b"\n3\n")
    line = back[: back.rindex(b"\n3\nroot") + 1].count(b"\n") + 1
    with pytest.raises(InputError, match=rf":{line}: decreasing frame number 3 after 26"):
        parse_amc(back, SKEL)
    bad = text.replace(b"a 25 0 0", b"a 25 0")
    line = bad[: bad.index(b"a 25 0")].count(b"\n") + 1
    with pytest.raises(InputError, match=rf":{line}: expected 3 values for bone 'a'"):
        parse_amc(bad, SKEL)
