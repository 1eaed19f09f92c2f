"""ASF reader: every section and convention, and a clear error for each kind of bad file."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from asf_text import asf, bone, chain_asf

from pipeline.errors import InputError
from pipeline.mocap.asf import parse_asf, read_asf


def test_reads_sections_and_converts_units_once():
    text = chain_asf(units="  mass 2.0\n  length 0.45\n  angle deg", position="1 2 3", orientation="0 90 0")
    s = parse_asf(text, "t.asf")
    unit = 0.0254 / 0.45
    assert s.unit_m == pytest.approx(unit)
    assert s.bone_names == ("root", "a", "b")
    assert list(s.parents) == [-1, 0, 1]
    np.testing.assert_allclose(s.lengths_m, [0, unit, 2 * unit])
    np.testing.assert_allclose(s.root_position_m, np.array([1, 2, 3]) * unit)
    np.testing.assert_allclose(s.axis_angles[0], [0, np.pi / 2, 0])
    assert s.dofs == (("tx", "ty", "tz", "rx", "ry", "rz"), ("rx", "ry", "rz"), ("rx", "rz"))
    assert s.name == "test" and s.version == "1.10" and s.documentation == "a test skeleton"
    assert s.units["mass"] == "2.0"
    assert s.channel_names[6:] == ("a.rx", "a.ry", "a.rz", "b.rx", "b.rz")


def test_angle_rad_and_limits():
    text = asf(
        [bone("a", dof="rz rx", axis="0.5 0 0 XYZ", limits=["(-1.0 1.0)", "(-inf inf)"])],
        ["root a"],
        units="  length 1\n  angle rad",
    )
    s = parse_asf(text)
    assert s.angle_unit == "rad"
    np.testing.assert_allclose(s.axis_angles[1], [0.5, 0, 0])
    np.testing.assert_array_equal(s.limits[1], [[-1.0, 1.0], [-np.inf, np.inf]])
    assert s.rotation_seqs[1] == "zx"


def test_limits_in_degrees_become_radians():
    s = parse_asf(asf([bone("a", dof="rx", limits=["(-90 45)"])], ["root a"]))
    np.testing.assert_allclose(s.limits[1], [[-np.pi / 2, np.pi / 4]])


def test_axis_order_tokens_any_case_and_permutation():
    s = parse_asf(asf([bone("a", axis="10 20 30 zyx"), bone("b", axis="1 2 3 YXZ")], ["root a b"]))
    assert s.axis_orders[1:] == ("zyx", "yxz")


def test_crlf_tabs_no_final_newline_and_latin1():
    text = chain_asf().replace("\n", "\r\n").replace("    name", "\tname").rstrip("\r\n")
    data = ("# caf\xe9 \xfc\r\n" + text).encode("latin-1")
    with pytest.raises(UnicodeDecodeError):
        data.decode("utf-8")
    s = parse_asf(data, "latin.asf")
    assert s.bone_names == ("root", "a", "b")


def test_bones_without_dof_and_with_zero_length():
    text = asf([bone("pad", "0 0 0", "0"), bone("a", "0 1 0", "1", dof="rx")], ["root pad", "pad a"])
    s = parse_asf(text)
    assert s.dofs[1] == () and s.lengths_m[1] == 0 and np.all(s.directions[1] == 0)


def test_hierarchy_may_list_children_on_several_lines_and_bones_in_any_order():
    text = asf([bone("c", bid=3), bone("a", bid=1), bone("b", bid=2)], ["root a", "a b", "a c"])
    s = parse_asf(text)
    assert s.bone_names == ("root", "c", "a", "b")  # file order kept
    assert s.parents[s.index["c"]] == s.index["a"]
    assert s.topological_order.index(s.index["a"]) < s.topological_order.index(s.index["c"])


def test_non_unit_direction_is_normalised(caplog):
    caplog.set_level(logging.WARNING)  # whatever level an earlier in-process command left
    s = parse_asf(asf([bone("a", "1 -1 0", "1.4")], ["root a"]))
    np.testing.assert_allclose(s.directions[1], np.array([1, -1, 0]) / np.sqrt(2))
    assert "normalised" in caplog.text


@pytest.mark.parametrize(
    "text, message",
    [
        (asf([bone("a", bid=1), bone("a", bid=2)], ["root a"]), r"t\.asf:\d+: duplicate bone name 'a'"),
        (asf([bone("a", bid=1), bone("b", bid=1)], ["root a b"]), r"duplicate bone id 1 for 'b'"),
        (asf([bone("a")], ["root a", "root x"]), r"unknown bone 'x' in :hierarchy"),
        (asf([bone("a"), bone("b")], ["root a"]), r"bone 'b' is not reachable from the root"),
        (
            asf([bone("a"), bone("b"), bone("c")], ["root a", "b c", "c b"]),
            r"cycle in :hierarchy: (b -> c -> b|c -> b -> c)",
        ),
        (asf([bone("a"), bone("b")], ["root a b", "a b"]), r"bone 'b' has two parents"),
        (asf([bone("a")], ["root a", "a a"]), r"listed as its own child"),
        (asf([bone("a", dof="rx rq")], ["root a"]), r"expected dof tokens .* got 'rq'"),
        (asf([bone("a", dof="rx rx")], ["root a"]), r"dof lists a channel twice"),
        (asf([bone("a", axis="0 0 0 XYY")], ["root a"]), r"permutation of XYZ, got 'XYY'"),
        (asf([bone("a", length="-1")], ["root a"]), r"expected a length >= 0"),
        (asf([bone("a", direction="0 1")], ["root a"]), r"expected 3 numbers for direction"),
        (asf([bone("a", direction="0 one 0")], ["root a"]), r"expected a number for direction, got 'one'"),
        (asf([bone("a", direction="0 0 0", length="2")], ["root a"]), r"has length 2.0 but direction 0 0 0"),
        (asf([bone("a", dof="rx ry", limits=["(-1 1)"])], ["root a"]), r"has 2 dof but 1 limit pairs"),
        (asf([bone("a", dof="rx", limits=["(1 -1)"])], ["root a"]), r"min <= max"),
        (asf([bone("a", extra="    colour red")], ["root a"]), r"unknown bone field 'colour'"),
        (asf([bone("a")], ["root a"], root_order="TX TY TQ"), r"expected root order tokens .* got 'TQ'"),
        (asf([bone("a")], ["root a"], units="  length 0"), r"expected a positive :units length"),
        (asf([bone("a")], ["root a"], units="  angle grad"), r"expected :units angle deg or rad, got 'grad'"),
        (chain_asf().replace(":hierarchy", ":skeleton"), r"unknown section ':skeleton'"),
        (chain_asf().replace("  end\n:hierarchy", ":hierarchy"), r"bone block has no 'end'"),
        (chain_asf() + ":root\n  order TX\n", r"section :root appears twice"),
    ],
)
def test_bad_files_are_rejected_with_file_line_and_reason(text, message):
    with pytest.raises(InputError, match=message) as exc:
        parse_asf(text, "t.asf")
    assert exc.value.path == "t.asf"
    assert exc.value.line is not None and exc.value.line > 0


def test_error_line_points_at_the_problem():
    text = asf([bone("a", bid=1), bone("b", bid=1)], ["root a b"])
    with pytest.raises(InputError) as exc:
        parse_asf(text, "t.asf")
    assert text.splitlines()[exc.value.line - 1].strip() == "id 1"
    assert exc.value.line == [i for i, s in enumerate(text.splitlines(), 1) if s.strip() == "id 1"][1]


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read skeleton file"):
        read_asf(tmp_path / "nope.asf")
