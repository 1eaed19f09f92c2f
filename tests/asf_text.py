"""Small ASF/AMC texts for tests, written out in full so each test shows what it reads."""

from __future__ import annotations


def bone(name, direction="0 1 0", length="1", axis="0 0 0 XYZ", dof=None, limits=None, bid=None, extra=""):
    lines = ["  begin"]
    if bid is not None:
        lines.append(f"    id {bid}")
    lines += [f"    name {name}", f"    direction {direction}", f"    length {length}", f"    axis {axis}"]
    if dof:
        lines.append(f"    dof {dof}")
    if limits:
        lines.append("    limits " + "\n           ".join(limits))
    if extra:
        lines.append(extra)
    lines.append("  end")
    return "\n".join(lines)


def asf(
    bones,
    hierarchy,
    units="  mass 1.0\n  length 1.0\n  angle deg",
    root_order="TX TY TZ RX RY RZ",
    root_axis="XYZ",
    position="0 0 0",
    orientation="0 0 0",
    header=":version 1.10\n:name test",
):
    """An ASF with the given bone blocks and hierarchy lines ("parent child ...")."""
    body = [
        header,
        ":units",
        units,
        ":documentation",
        "  a test skeleton",
        ":root",
        f"  order {root_order}",
        f"  axis {root_axis}",
        f"  position {position}",
        f"  orientation {orientation}",
        ":bonedata",
        *bones,
        ":hierarchy",
        "  begin",
        *[f"    {h}" for h in hierarchy],
        "  end",
    ]
    return "\n".join(body) + "\n"


def chain_asf(**kw):
    """root -> a (up 1, dof rx ry rz) -> b (along +x 2, dof rx rz)."""
    return asf(
        [bone("a", "0 1 0", "1", dof="rx ry rz", bid=1), bone("b", "1 0 0", "2", dof="rx rz", bid=2)],
        ["root a", "a b"],
        **kw,
    )


def amc(frames, header=":FULLY-SPECIFIED\n:DEGREES"):
    """Frames as ``[(frame_number, ["bone v1 v2", ...]), ...]``."""
    out = [header] if header else []
    for n, lines in frames:
        out.append(str(n))
        out.extend(lines)
    return "\n".join(out) + "\n"
