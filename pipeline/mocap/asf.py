"""Acclaim skeleton files (ASF) to :class:`~pipeline.mocap.skeleton.Skeleton`.

Every section of the format is read: ``:version``, ``:name``, ``:units`` (``mass``, ``length``,
``angle deg|rad``), ``:documentation``, ``:root`` (``order``, ``axis``, ``position``,
``orientation``), ``:bonedata`` (``id``, ``name``, ``direction``, ``length``, ``axis`` with any
order token, ``dof`` in any order and subset, ``limits``, ``bodymass``, ``cofmass``) and
``:hierarchy``; ``:skin`` is accepted and skipped. Lengths become metres
(``value / (:units length) * 0.0254``) and angles radians, once, here.

The tree is checked: every name in ``:hierarchy`` must be a bone, every bone must hang from the
root by exactly one parent, and names and ids must be unique. Problems raise
:class:`~pipeline.errors.InputError` with the file and line.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline import limits
from pipeline.errors import InputError
from pipeline.mocap.skeleton import DOF_TOKENS, INCH_M, ROTATION_DOFS, Skeleton
from pipeline.mocap.text import decode, parse_float, split_lines, text_bytes

log = logging.getLogger(__name__)

ROOT_ORDER_TOKENS = ("TX", "TY", "TZ", "RX", "RY", "RZ")
_LIMIT_PAIR = re.compile(r"\(\s*([^\s()]+)\s+([^\s()]+)\s*\)")
_SECTIONS = (":version", ":name", ":units", ":documentation", ":root", ":bonedata", ":hierarchy", ":skin")


@dataclass
class _Bone:
    line: int
    id: int | None = None
    id_line: int | None = None
    name: str | None = None
    direction: tuple[float, float, float] | None = None
    length: float | None = None
    axis: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis_order: str = "xyz"
    dof: tuple[str, ...] = ()
    dof_line: int | None = None
    limits: list[tuple[float, float]] = field(default_factory=list)
    limits_line: int | None = None
    bodymass: float = float("nan")
    cofmass: float = float("nan")


class _Reader:
    """Lines with their 1-based numbers, comments and blank lines dropped."""

    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.items: list[tuple[int, str]] = []
        for n, raw in enumerate(split_lines(text), start=1):
            s = raw.strip()
            if s and not s.startswith("#"):
                self.items.append((n, s))
        self.pos = 0

    def error(self, line: int, message: str) -> InputError:
        return InputError(message, self.path, line)

    def peek(self) -> tuple[int, str] | None:
        return self.items[self.pos] if self.pos < len(self.items) else None

    def next(self) -> tuple[int, str]:
        item = self.items[self.pos]
        self.pos += 1
        return item

    def floats(self, line: int, tokens: list[str], n: int, what: str) -> list[float]:
        if len(tokens) < n:
            raise self.error(line, f"expected {n} numbers for {what}, got {len(tokens)}: {' '.join(tokens)!r}")
        out = []
        for t in tokens[:n]:
            v = parse_float(t)
            if v is None:
                raise self.error(line, f"expected a number for {what}, got {t!r}")
            if not abs(v) <= limits.MOTION_VALUE:  # inf, or beyond what FK can square
                raise self.error(line, f"expected a number within ±{limits.MOTION_VALUE:g} for {what}, got {t!r}")
            out.append(v)
        return out


def _axis_order(reader: _Reader, line: int, token: str) -> str:
    order = token.lower()
    if sorted(order) != ["x", "y", "z"]:
        raise reader.error(line, f"expected an axis order that is a permutation of XYZ, got {token!r}")
    return order


def _section_body(reader: _Reader) -> list[tuple[int, str]]:
    """Lines up to the next ``:section`` keyword."""
    body = []
    while (item := reader.peek()) is not None and not item[1].startswith(":"):
        body.append(reader.next())
    return body


def _parse_units(reader: _Reader, header_tokens: list[str], line0: int) -> dict[str, str]:
    units: dict[str, str] = {}
    lines = [(line0, " ".join(header_tokens))] if header_tokens else []
    for line, s in lines + _section_body(reader):
        tok = s.split()
        for i in range(0, len(tok) - 1, 2):  # allow several "key value" pairs on one line
            units[tok[i].lower()] = tok[i + 1]
            units[f"_{tok[i].lower()}_line"] = str(line)
        if len(tok) % 2:
            raise reader.error(line, f"expected 'key value' pairs in :units, got {s!r}")
    return units


def _parse_root(reader: _Reader) -> dict:
    root: dict = {}
    for line, s in _section_body(reader):
        key, *rest = s.split()
        key = key.lower()
        if key == "order":
            toks = [t.upper() for t in rest]
            bad = [t for t in toks if t not in ROOT_ORDER_TOKENS]
            if bad:
                raise reader.error(
                    line, f"expected root order tokens from {' '.join(ROOT_ORDER_TOKENS)}, got {bad[0]!r}"
                )
            if len(set(toks)) != len(toks):
                raise reader.error(line, f"root order lists a channel twice: {' '.join(rest)!r}")
            root["order"] = tuple(t.lower() for t in toks)
        elif key == "axis":
            if len(rest) != 1:
                raise reader.error(
                    line, f"expected one axis order token for the root (e.g. XYZ), got {' '.join(rest)!r}"
                )
            root["axis"] = _axis_order(reader, line, rest[0])
        elif key == "position":
            root["position"] = reader.floats(line, rest, 3, "root position")
        elif key == "orientation":
            root["orientation"] = reader.floats(line, rest, 3, "root orientation")
        else:
            raise reader.error(line, f"unknown :root field {key!r} (expected order, axis, position or orientation)")
    return root


def _parse_bone(reader: _Reader, begin_line: int) -> _Bone:
    bone = _Bone(line=begin_line)
    while True:
        item = reader.peek()
        if item is None or item[1].startswith(":"):
            raise reader.error(begin_line, "bone block has no 'end'")
        line, s = reader.next()
        key, *rest = s.split()
        key_l = key.lower()
        if key_l == "end":
            break
        if key_l == "begin":
            raise reader.error(line, f"expected 'end' of the bone block opened at line {begin_line}, got 'begin'")
        if key_l == "id":
            if len(rest) != 1 or not re.fullmatch(r"[+-]?\d+", rest[0]):
                raise reader.error(line, f"expected an integer bone id, got {' '.join(rest)!r}")
            bone.id, bone.id_line = int(rest[0]), line
        elif key_l == "name":
            if len(rest) != 1:
                raise reader.error(line, f"expected one bone name without spaces, got {' '.join(rest)!r}")
            bone.name = rest[0]
        elif key_l == "direction":
            bone.direction = tuple(reader.floats(line, rest, 3, "direction"))  # type: ignore[assignment]
        elif key_l == "length":
            (length,) = reader.floats(line, rest, 1, "length")
            if length < 0:
                raise reader.error(line, f"expected a length >= 0, got {length}")
            bone.length = length
        elif key_l == "axis":
            bone.axis = tuple(reader.floats(line, rest, 3, "axis"))  # type: ignore[assignment]
            if len(rest) >= 4:
                bone.axis_order = _axis_order(reader, line, rest[3])
            else:
                log.warning("%s:%d: axis has no order token; using XYZ", reader.path, line)
        elif key_l == "dof":
            toks = [t.lower() for t in rest]
            bad = [t for t in toks if t not in DOF_TOKENS]
            if bad:
                raise reader.error(line, f"expected dof tokens from {' '.join(DOF_TOKENS)}, got {bad[0]!r}")
            if len(set(toks)) != len(toks):
                raise reader.error(line, f"dof lists a channel twice: {' '.join(rest)!r}")
            bone.dof, bone.dof_line = tuple(toks), line
        elif key_l == "limits":
            text = " ".join(rest)
            bone.limits_line = line
            # continuation lines hold one "(min max)" each
            while (nxt := reader.peek()) is not None and nxt[1].startswith("("):
                text += " " + reader.next()[1]
            pairs = _LIMIT_PAIR.findall(text)
            if not pairs or _LIMIT_PAIR.sub("", text).strip():
                raise reader.error(line, f"expected limits as '(min max)' pairs, got {text!r}")
            for lo, hi in pairs:
                vlo, vhi = parse_float(lo), parse_float(hi)
                if vlo is None or vhi is None:
                    raise reader.error(line, f"expected numbers in limits, got ({lo} {hi})")
                if vlo > vhi:
                    raise reader.error(line, f"expected limits with min <= max, got ({lo} {hi})")
                bone.limits.append((vlo, vhi))
        elif key_l == "bodymass":
            (bone.bodymass,) = reader.floats(line, rest, 1, "bodymass")
        elif key_l == "cofmass":
            (bone.cofmass,) = reader.floats(line, rest, 1, "cofmass")
        else:
            raise reader.error(
                line,
                f"unknown bone field {key!r} (expected id, name, direction, length, axis, dof, limits, bodymass, "
                "cofmass)",
            )
    if bone.name is None:
        raise reader.error(begin_line, "bone block has no 'name'")
    for attr in ("direction", "length"):
        if getattr(bone, attr) is None:
            raise reader.error(begin_line, f"bone {bone.name!r} has no '{attr}'")
    if bone.limits and len(bone.limits) != len(bone.dof):
        raise reader.error(
            bone.limits_line or begin_line,
            f"bone {bone.name!r} has {len(bone.dof)} dof but {len(bone.limits)} limit pairs",
        )
    return bone


def _parse_bonedata(reader: _Reader) -> list[_Bone]:
    bones = []
    while (item := reader.peek()) is not None and not item[1].startswith(":"):
        line, s = reader.next()
        if s.lower() != "begin":
            raise reader.error(line, f"expected 'begin' of a bone block, got {s!r}")
        if len(bones) >= limits.JOINTS:
            raise reader.error(line, f"more than {limits.JOINTS} bones: expected a skeleton of at most that many")
        bones.append(_parse_bone(reader, line))
    return bones


def _parse_hierarchy(reader: _Reader) -> list[tuple[int, str, list[str]]]:
    edges = []
    body = _section_body(reader)
    opened = False
    for line, s in body:
        low = s.lower()
        if low == "begin":
            opened = True
            continue
        if low == "end":
            opened = False
            continue
        if not opened:
            raise reader.error(line, f"expected 'begin' before hierarchy lines, got {s!r}")
        parent, *kids = s.split()
        if not kids:
            raise reader.error(line, f"expected 'parent child [child ...]', got {s!r}")
        edges.append((line, parent, kids))
    if opened:
        raise reader.error(body[-1][0] if body else 0, ":hierarchy has no 'end'")
    return edges


def _check_reachable(parent: list[int], parent_line: list[int], order: list[str], names: dict, reader) -> None:
    """Every bone's chain of parents must reach the root without a cycle. Each bone is walked
    over once (a chain stops at a bone already known to reach the root), so a 10 000-bone chain
    costs no more than 10 000 bones."""
    reaches = [False] * len(order)
    reaches[0] = True
    walk = [-1] * len(order)  # the bone whose walk last passed here
    for j in range(1, len(order)):
        chain, p = [], j
        while p > 0 and not reaches[p]:
            if walk[p] == j:
                cycle = " -> ".join(order[i] for i in chain[chain.index(p) :] + [p])
                raise reader.error(parent_line[p], f"cycle in :hierarchy: {cycle}")
            walk[p] = j
            chain.append(p)
            p = parent[p]
        if p == -1:
            raise reader.error(names[order[j]].line, f"bone {order[j]!r} is not reachable from the root in :hierarchy")
        for i in chain:
            reaches[i] = True


def parse_asf(data: bytes | str, path: str | Path = "<string>") -> Skeleton:
    """Read an ASF file's bytes (or text) into a :class:`Skeleton`.

    Parameters
    ----------
    data : bytes or str
        The whole file. Bytes are decoded as UTF-8, or as Latin-1 when they are not UTF-8.
    path : str or Path
        Used in error messages and recorded as ``Skeleton.source``.
    """
    path = str(path)
    text = decode(text_bytes(data, path))[0] if isinstance(data, bytes) else data
    reader = _Reader(text, path)
    header: dict[str, str] = {}
    units: dict[str, str] = {}
    documentation: list[str] = []
    root: dict = {}
    bones: list[_Bone] = []
    edges: list[tuple[int, str, list[str]]] = []
    seen: dict[str, int] = {}
    while reader.peek() is not None:
        line, s = reader.next()
        if not s.startswith(":"):
            raise reader.error(line, f"expected a section keyword such as :version or :bonedata, got {s!r}")
        keyword, *rest = s.split(None, 1)
        keyword = keyword.lower()
        if keyword not in _SECTIONS:
            raise reader.error(line, f"unknown section {keyword!r} (expected one of {', '.join(_SECTIONS)})")
        if keyword in seen:
            raise reader.error(line, f"section {keyword} appears twice (first at line {seen[keyword]})")
        seen[keyword] = line
        value = rest[0].strip() if rest else ""
        if keyword in (":version", ":name"):
            header[keyword[1:]] = value
            extra = _section_body(reader)
            if extra:
                raise reader.error(extra[0][0], f"expected a section keyword after {keyword}, got {extra[0][1]!r}")
        elif keyword == ":units":
            units = _parse_units(reader, value.split(), line)
        elif keyword == ":documentation":
            documentation = ([value] if value else []) + [s for _, s in _section_body(reader)]
        elif keyword == ":root":
            root = _parse_root(reader)
        elif keyword == ":bonedata":
            bones = _parse_bonedata(reader)
        elif keyword == ":hierarchy":
            edges = _parse_hierarchy(reader)
        elif keyword == ":skin":
            _section_body(reader)
    return _build(reader, header, units, documentation, root, bones, edges)


def _units(reader: _Reader, units: dict[str, str]) -> tuple[float, str, float]:
    def line_of(key: str) -> int:
        return int(units.get(f"_{key}_line", 0))

    length_unit = 1.0
    if "length" in units:
        v = parse_float(units["length"])
        if v is None or not 1 / limits.MOTION_VALUE <= v <= limits.MOTION_VALUE:
            raise reader.error(
                line_of("length"),
                f"expected a positive :units length from {1 / limits.MOTION_VALUE:g} "
                f"to {limits.MOTION_VALUE:g}, got {units['length']!r}",
            )
        length_unit = v
    angle = units.get("angle", "deg").lower()
    if angle in ("degree", "degrees"):
        angle = "deg"
    if angle in ("radian", "radians"):
        angle = "rad"
    if angle not in ("deg", "rad"):
        raise reader.error(line_of("angle"), f"expected :units angle deg or rad, got {units['angle']!r}")
    mass = parse_float(units.get("mass", "1")) or 1.0
    return length_unit, angle, mass


def _build(reader: _Reader, header, units, documentation, root, bones, edges) -> Skeleton:
    path = reader.path
    if not bones:
        empty = not (header or units or root or edges)
        raise reader.error(
            1,
            "expected an ASF skeleton with bones in a :bonedata section; "
            + ("the file is empty" if empty else "it has none"),
        )
    length_unit, angle_unit, _ = _units(reader, units)
    unit_m = INCH_M / length_unit
    to_rad = np.pi / 180.0 if angle_unit == "deg" else 1.0

    # unique names and ids
    names: dict[str, _Bone] = {}
    ids: dict[int, _Bone] = {}
    for b in bones:
        if b.name == "root" or b.name in names:
            first = "the :root section" if b.name == "root" else f"line {names[b.name].line}"
            raise reader.error(b.line, f"duplicate bone name {b.name!r} (also at {first})")
        names[b.name] = b
        if b.id is not None:
            if b.id in ids:
                raise reader.error(
                    b.id_line or b.line,
                    f"duplicate bone id {b.id} for {b.name!r} (bone {ids[b.id].name!r} at line {ids[b.id].line} has "
                    "it too)",
                )
            ids[b.id] = b

    # directions: unit length, or zero for zero-length bones
    for b in bones:
        d = np.asarray(b.direction, dtype=np.float64)
        n = float(np.linalg.norm(d))
        if n == 0.0:
            if b.length:
                raise reader.error(b.line, f"bone {b.name!r} has length {b.length} but direction 0 0 0")
            continue
        if abs(n - 1.0) > 1e-4:
            log.warning("%s:%d: direction of %r has length %.6g; normalised", path, b.line, b.name, n)
        b.direction = tuple(d / n)

    # tree
    order = ["root"] + [b.name for b in bones]
    index = {n: i for i, n in enumerate(order)}
    parent = [-1] * len(order)
    parent_line = [0] * len(order)
    for line, p, kids in edges:
        if p not in index:
            raise reader.error(line, f"unknown bone {p!r} in :hierarchy (not in :bonedata)")
        for k in kids:
            if k not in index:
                raise reader.error(line, f"unknown bone {k!r} in :hierarchy (not in :bonedata)")
            if k == "root":
                raise reader.error(line, "the root cannot be a child in :hierarchy")
            if k == p:
                raise reader.error(line, f"bone {k!r} is listed as its own child")
            if parent[index[k]] != -1:
                raise reader.error(
                    line,
                    f"bone {k!r} has two parents: {order[parent[index[k]]]!r} (line {parent_line[index[k]]}) and {p!r}",
                )
            parent[index[k]] = index[p]
            parent_line[index[k]] = line
    _check_reachable(parent, parent_line, order, names, reader)

    # root
    root_order = root.get("order")
    if root_order is None:
        log.warning("%s: :root has no order; using TX TY TZ RX RY RZ", path)
        root_order = tuple(t.lower() for t in ROOT_ORDER_TOKENS)
    root_axis = root.get("axis", "xyz")

    def limits_of(b: _Bone) -> np.ndarray:
        if not b.limits:
            return np.tile([-np.inf, np.inf], (len(b.dof), 1))
        lim = np.array(b.limits, dtype=np.float64)
        scale = np.array([to_rad if d in ROTATION_DOFS else unit_m for d in b.dof])
        return lim * scale[:, None]

    return Skeleton(
        bone_names=tuple(order),
        parents=np.array(parent),
        directions=np.array([[0.0, 0.0, 0.0]] + [b.direction for b in bones]),
        lengths_m=np.array([0.0] + [b.length for b in bones]) * unit_m,
        axis_angles=np.array([root.get("orientation", [0.0, 0.0, 0.0])] + [b.axis for b in bones]) * to_rad,
        axis_orders=(root_axis,) + tuple(b.axis_order for b in bones),
        dofs=(root_order,) + tuple(b.dof for b in bones),
        limits=(np.tile([-np.inf, np.inf], (len(root_order), 1)),) + tuple(limits_of(b) for b in bones),
        root_position_m=np.array(root.get("position", [0.0, 0.0, 0.0])) * unit_m,
        unit_m=unit_m,
        angle_unit=angle_unit,
        name=header.get("name", ""),
        version=header.get("version", ""),
        documentation="\n".join(documentation),
        bodymass=np.array([np.nan] + [b.bodymass for b in bones]),
        cofmass=np.array([np.nan] + [b.cofmass for b in bones]),
        ids=np.array([0] + [(-1 if b.id is None else b.id) for b in bones]),
        source=path,
        units={k: v for k, v in units.items() if not k.startswith("_")},
    )


def read_asf(path: str | Path) -> Skeleton:
    """Read an ASF file from disk (see :func:`parse_asf`)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read skeleton file: {exc.strerror}", path) from None
    return parse_asf(data, path)
