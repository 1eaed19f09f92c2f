"""BioVision Hierarchy (BVH) files, read into the same :class:`Skeleton` and :class:`Motion`
as ASF/AMC, so that FK, warps, DTW, geometry and rendering need nothing of their own.

How a BVH joint becomes bones (the Acclaim model has a bone per segment, BVH a frame per joint):

- each ROOT or JOINT is a **joint bone** of length zero named after it (the ROOT is bone 0,
  ``"root"``; its own name is in :attr:`BvhLayout.joint_names`). It carries the joint's channels:
  rotations compose in the order the file lists them, about the joint's own (intrinsic) axes,
  which is the Acclaim order reversed (``Zrotation Xrotation Yrotation`` is R = Rz Rx Ry);
- each child (a JOINT or the End Site) hangs from a **segment bone** ``"<joint>><child>"``
  (``"<joint>>End"`` for the End Site) without channels, from the joint to the child's OFFSET;
  it turns with its joint, so it is what a capsule is drawn along.

Position channels **replace** the joint's OFFSET: the joint's origin in its parent's frame is
the channel values (the OFFSET is only its rest position). The motion stores them as their
difference from the OFFSET, which the Acclaim model adds to the segment's end. Files whose
OFFSETs are zero where channels are read the same either way.

Lengths are converted to metres by ``unit_m`` (metres per file unit; BVH states none, see
:func:`guess_unit`); angles are degrees in the file, radians in the motion.
"""

from __future__ import annotations

import dataclasses
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline import limits
from pipeline.errors import InputError
from pipeline.mocap.motion import Motion
from pipeline.mocap.skeleton import INCH_M, Skeleton
from pipeline.mocap.text import text_bytes

CHANNEL_DOF = {
    "Xposition": "tx",
    "Yposition": "ty",
    "Zposition": "tz",
    "Xrotation": "rx",
    "Yrotation": "ry",
    "Zrotation": "rz",
}
END = "End"  # the child name of an End Site's segment bone
CMU_UNIT_M = INCH_M / 0.45  # the CMU ASF length unit

_FRAMES = re.compile(rb"^[ \t]*Frames[ \t]*:[ \t]*(\S*)[ \t]*$")
_FRAME_TIME = re.compile(rb"^[ \t]*Frame[ \t]+Time[ \t]*:[ \t]*(\S*)[ \t]*$")


@dataclass(frozen=True)
class BvhJoint:
    """One ROOT or JOINT as the file gives it (file units, degrees)."""

    name: str
    parent: int  # index of the parent joint, -1 for the ROOT
    offset: tuple[float, float, float]
    channels: tuple[str, ...]  # as listed, e.g. ("Xposition", ..., "Zrotation", "Xrotation", "Yrotation")
    end_site: tuple[float, float, float] | None  # the End Site's OFFSET, if it has one
    line: int


@dataclass(frozen=True)
class BvhFile:
    """A parsed BVH file: its joints in file order and its frames of channel values."""

    joints: tuple[BvhJoint, ...]
    frame_time: float  # seconds
    values: NDArray[np.float64]  # (F, C) in file order: each joint's channels in turn
    source: str

    @property
    def fps(self) -> float:
        """1 / Frame Time, snapped to a whole rate when the file wrote it rounded (0.0333333)."""
        fps = 1.0 / self.frame_time
        return float(round(fps)) if abs(fps - round(fps)) < 1e-4 * fps else fps


@dataclass(frozen=True)
class BvhLayout:
    """How a skeleton read from BVH maps back to the file's joints and channels (for export and
    for writing BVH again)."""

    joint_names: tuple[str, ...]  # the file's names, ROOT first
    parents: tuple[int, ...]  # each joint's parent joint, -1 for the ROOT
    joint_bones: tuple[int, ...]  # the joint bone of each joint
    channels: tuple[tuple[str, ...], ...]  # each joint's channels as the file lists them
    offsets: NDArray[np.float64]  # (n_joints, 3) file units
    end_sites: tuple[tuple[float, float, float] | None, ...]
    unit_m: float  # metres per file unit
    unit_note: str  # how the unit was chosen, for the log and the manifest
    columns: NDArray[np.int64]  # (C,) the motion channel of each file column
    shift: NDArray[np.float64]  # (C,) subtracted from each file column before scaling (a position's OFFSET)

    def file_values(self, channels: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(F, C)`` file columns (degrees, file units) of a motion's ``(F, C)`` channels."""
        is_rotation = np.array([c.endswith("rotation") for ch in self.channels for c in ch], dtype=bool)
        return channels[:, self.columns] / np.where(is_rotation, np.pi / 180.0, self.unit_m) + self.shift


# ------------------------------------------------------------------------------------ parsing
class _Tokens:
    """The HIERARCHY's words with their line numbers."""

    def __init__(self, lines: list[bytes], path: str) -> None:
        self.items = [(w.decode("utf-8", "replace"), i + 1) for i, line in enumerate(lines) for w in line.split()]
        self.pos, self.path = 0, path
        self.last_line = max(1, len(lines))
        self.names: set[str] = set()  # the joints' so far

    def peek(self) -> str | None:
        return self.items[self.pos][0] if self.pos < len(self.items) else None

    def line(self) -> int:
        return self.items[self.pos][1] if self.pos < len(self.items) else self.last_line

    def take(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            raise InputError(f"the hierarchy ends early: expected {what}", self.path, self.last_line)
        word, line = self.items[self.pos]
        self.pos += 1
        return word, line

    def expect(self, word: str) -> int:
        got, line = self.take(repr(word))
        if got != word:
            raise InputError(f"expected {word!r}, got {got!r}", self.path, line)
        return line

    def number(self, what: str) -> float:
        word, line = self.take(what)
        try:
            value = float(word)
        except ValueError:
            raise InputError(f"expected {what}, got {word!r}", self.path, line) from None
        if not np.isfinite(value) or abs(value) > limits.MOTION_VALUE:
            raise InputError(
                f"expected {what} (a finite number of at most {limits.MOTION_VALUE:g}), got {word!r}", self.path, line
            )
        return value

    def rest_of_line(self, line: int) -> str:
        words = []
        while self.pos < len(self.items) and self.items[self.pos][1] == line and self.items[self.pos][0] != "{":
            words.append(self.items[self.pos][0])
            self.pos += 1
        return " ".join(words)


def _offset(tokens: _Tokens) -> tuple[float, float, float]:
    tokens.expect("OFFSET")
    return tuple(tokens.number("an OFFSET coordinate") for _ in range(3))


def _channels(tokens: _Tokens) -> tuple[str, ...]:
    tokens.expect("CHANNELS")
    word, line = tokens.take("the number of channels")
    if not word.isdigit() or int(word) > 6:
        raise InputError(f"expected a channel count from 0 to 6, got {word!r}", tokens.path, line)
    names = tuple(tokens.take("a channel name")[0] for _ in range(int(word)))
    unknown = [n for n in names if n not in CHANNEL_DOF]
    if unknown:
        raise InputError(f"unknown channel {unknown[0]!r}; expected {', '.join(CHANNEL_DOF)}", tokens.path, line)
    if len(set(names)) != len(names):
        raise InputError(f"a channel is listed twice: {' '.join(names)}", tokens.path, line)
    return names


def _open_joint(tokens: _Tokens, parent: int, out: list[dict]) -> int:
    """A ROOT or JOINT's name, ``{``, OFFSET and CHANNELS (its keyword already taken)."""
    line = tokens.items[tokens.pos - 1][1]
    name = tokens.rest_of_line(line)
    if not name:
        raise InputError("expected a joint name after ROOT or JOINT", tokens.path, line)
    if name in tokens.names:
        raise InputError(f"joint name {name!r} is used twice: expected unique names", tokens.path, line)
    if len(out) >= limits.JOINTS:
        raise InputError(
            f"more than {limits.JOINTS} joints: expected a skeleton of at most that many", tokens.path, line
        )
    tokens.names.add(name)
    tokens.expect("{")
    offset = _offset(tokens)
    channels = _channels(tokens) if tokens.peek() == "CHANNELS" else ()
    out.append({"name": name, "parent": parent, "offset": offset, "channels": channels, "end_site": None, "line": line})
    return len(out) - 1


def _end_site(tokens: _Tokens, joint: dict, at: int) -> None:
    tokens.expect("Site")
    if joint["end_site"] is not None:
        raise InputError(f"joint {joint['name']!r} has a second End Site: expected at most one", tokens.path, at)
    tokens.expect("{")
    joint["end_site"] = _offset(tokens)
    tokens.expect("}")


def hierarchy(lines: list[bytes], path: str) -> list[BvhJoint]:
    """The joints of the HIERARCHY, read with a stack (a chain of any depth is no recursion)."""
    tokens = _Tokens(lines, path)
    if tokens.peek() != "HIERARCHY":
        raise InputError(f"expected a BVH file starting with HIERARCHY, got {tokens.peek()!r}", path, tokens.line())
    tokens.take("HIERARCHY")
    joints: list[dict] = []
    tokens.expect("ROOT")
    open_ = [_open_joint(tokens, -1, joints)]
    while open_:
        kw, at = tokens.take("'}'")
        if kw == "JOINT":
            open_.append(_open_joint(tokens, open_[-1], joints))
        elif kw == "End":
            _end_site(tokens, joints[open_[-1]], at)
        elif kw == "}":
            open_.pop()
        else:
            raise InputError(
                f"expected JOINT, End Site or '}}' in joint {joints[open_[-1]]['name']!r}, got {kw!r}", path, at
            )
    if tokens.peek() == "ROOT":
        raise InputError("a second ROOT: only one skeleton per file is supported", path, tokens.line())
    if tokens.peek() is not None:
        raise InputError(f"expected MOTION after the hierarchy, got {tokens.peek()!r}", path, tokens.line())
    return [BvhJoint(**j) for j in joints]


def _header_value(pattern: re.Pattern, line: bytes, path: str, at: int, what: str) -> str:
    m = pattern.match(line)
    if not m:
        raise InputError(f"expected {what}, got {line.decode('utf-8', 'replace').strip()!r}", path, at)
    return m.group(1).decode("ascii", "replace")


def motion_header(lines: list[bytes], start: int, path: str) -> tuple[int, float, int]:
    """Frames and Frame Time after ``MOTION`` (blank lines allowed), and the index of the first
    data line."""
    i = start
    found = []
    for what, pattern in (("'Frames: N'", _FRAMES), ("'Frame Time: SECONDS'", _FRAME_TIME)):
        while i < len(lines) and not lines[i].strip():
            i += 1
        if i >= len(lines):
            raise InputError(f"the file ends early: expected {what}", path, max(1, len(lines)))
        found.append((_header_value(pattern, lines[i], path, i + 1, what), i + 1))
        i += 1
    (frames, frames_line), (ft, ft_line) = found
    if not frames.isdigit() or not 1 <= int(frames) <= limits.FRAMES:
        raise InputError(f"expected a frame count from 1 to {limits.FRAMES}, got {frames!r}", path, frames_line)
    try:
        frame_time = float(ft)
    except ValueError:
        frame_time = float("nan")
    if not (np.isfinite(frame_time) and 1e-5 <= frame_time <= 10):
        raise InputError(f"expected a Frame Time in seconds (e.g. 0.0333333), got {ft!r}", path, ft_line)
    return int(frames), frame_time, i


def parse_bvh(data: bytes, path: str | Path = "<string>") -> BvhFile:
    """Parse BVH text (see the module docstring); :class:`InputError` with the line otherwise."""
    path = str(path)
    data = text_bytes(data, path)
    if not data.strip():
        raise InputError("the file is empty: expected a BVH file (HIERARCHY ... MOTION ...)", path, 1)
    lines = data.splitlines()
    try:
        motion_at = next(i for i, line in enumerate(lines) if line.strip() == b"MOTION")
    except StopIteration:
        raise InputError("no MOTION line: expected a BVH file (HIERARCHY ... MOTION ...)", path, len(lines)) from None
    joints = hierarchy(lines[:motion_at], path)
    n_frames, frame_time, first = motion_header(lines, motion_at + 1, path)
    n_channels = sum(len(j.channels) for j in joints)
    values = _frame_values(lines, first, n_frames, n_channels, path)
    return BvhFile(tuple(joints), frame_time, values, path)


def _frame_values(lines: list[bytes], first: int, n_frames: int, n_channels: int, path: str) -> NDArray[np.float64]:
    """``(F, C)`` from the data lines, read in one pass; any problem located by :func:`_locate`."""
    body = b"\n".join(lines[first:])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            values = np.fromstring(body, sep=" ") if body.strip() else np.zeros(0)
    except (ValueError, DeprecationWarning):
        values = None
    if (
        values is not None
        and values.size == n_frames * n_channels
        and np.all(np.abs(values) <= limits.MOTION_VALUE)
        and _every_line_holds(body, n_channels)
    ):
        return values.reshape(n_frames, n_channels)
    raise _locate(lines, first, n_frames, n_channels, path)


_BLANK = np.zeros(256, bool)
_BLANK[list(b" \t\r\n\v\f")] = True


def _every_line_holds(body: bytes, n_channels: int) -> bool:
    """Whether every line of ``body`` that is not blank holds ``n_channels`` words (a short line
    followed by a long one adds up to the right total, and would shift every later value)."""
    text = np.frombuffer(body, np.uint8)
    if text.size == 0:
        return True
    blank = _BLANK[text]
    starts = ~blank & np.concatenate(([True], blank[:-1]))  # the first byte of each word
    line_of = np.cumsum(text == ord("\n"))  # the line each byte is on
    words = np.bincount(line_of[starts], minlength=int(line_of[-1]) + 1)
    return bool(np.all((words == 0) | (words == n_channels)))


def _locate(lines: list[bytes], first: int, n_frames: int, n_channels: int, path: str) -> InputError:
    """The first thing wrong with the data lines (only called when something is)."""
    rows = 0
    for i in range(first, len(lines)):
        words = lines[i].split()
        if not words:
            continue
        rows += 1
        if len(words) != n_channels:
            side = "short" if len(words) < n_channels else "long"
            return InputError(
                f"frame line {rows} is too {side}: expected {n_channels} numbers (the hierarchy's "
                f"channels), got {len(words)}",
                path,
                i + 1,
            )
        for w in words:
            try:
                v = float(w)
            except ValueError:
                return InputError(f"expected a number, got {w.decode('utf-8', 'replace')!r}", path, i + 1)
            if not np.isfinite(v) or abs(v) > limits.MOTION_VALUE:
                return InputError(
                    f"expected a finite channel value of at most {limits.MOTION_VALUE:g}, "
                    f"got {w.decode('utf-8', 'replace')!r}",
                    path,
                    i + 1,
                )
        if rows > n_frames:
            return InputError(f"more frame lines than 'Frames: {n_frames}' says", path, i + 1)
    return InputError(f"'Frames: {n_frames}' but the file has {rows} frame lines", path, first - 1)


# ------------------------------------------------------------------------------ to the model
def to_motion(bvh: BvhFile, unit_m: float, unit_note: str = "") -> Motion:
    """The BVH as a :class:`Motion` on a :class:`Skeleton` (see the module docstring), lengths
    times ``unit_m`` metres."""
    skel, columns, shift = _skeleton(bvh, unit_m, unit_note)
    is_rotation = np.array([c.endswith("rotation") for j in bvh.joints for c in j.channels], dtype=bool)
    out = np.empty_like(bvh.values)
    out[:, columns] = (bvh.values - shift) * np.where(is_rotation, np.pi / 180.0, unit_m)
    return Motion(skel, out, np.arange(len(out)), bvh.fps, bvh.source)


def _skeleton(bvh: BvhFile, unit_m: float, unit_note: str) -> tuple[Skeleton, NDArray[np.int64], NDArray[np.float64]]:
    """The skeleton, where each file column goes in the motion's channels, and what to subtract
    from each column first (a position channel's OFFSET)."""
    names, parents, vectors, dofs, joint_bones = [], [], [], [], []
    file_dofs: list[list[tuple[int, str]]] = []  # per bone: (file column, dof)
    shift = np.zeros(sum(len(j.channels) for j in bvh.joints))
    segment_of: dict[int, int] = {}  # joint -> the segment bone it hangs from
    children_of: dict[int, list[int]] = {}
    for i, j in enumerate(bvh.joints):
        children_of.setdefault(j.parent, []).append(i)
    col = 0
    for k, joint in enumerate(bvh.joints):
        me = len(names)
        joint_bones.append(me)
        names.append("root" if k == 0 else joint.name)
        parents.append(-1 if k == 0 else segment_of[k])
        vectors.append((0.0, 0.0, 0.0))
        cols = list(range(col, col + len(joint.channels)))
        col += len(joint.channels)
        moves = [(c, CHANNEL_DOF[n]) for c, n in zip(cols, joint.channels) if n.endswith("position")]
        turns = [(c, CHANNEL_DOF[n]) for c, n in zip(cols, joint.channels) if n.endswith("rotation")]
        for c, dof in moves:
            shift[c] = joint.offset["xyz".index(dof[1])]
        file_dofs.append(moves + turns[::-1])
        children = children_of.get(k, [])
        for child in children + ([None] if joint.end_site is not None else []):
            segment_of[child] = len(names)
            names.append(f"{joint.name}>{END if child is None else bvh.joints[child].name}")
            parents.append(me)
            vectors.append(joint.end_site if child is None else bvh.joints[child].offset)
            file_dofs.append([])
    vectors = np.asarray(vectors, dtype=np.float64) * unit_m
    lengths = np.linalg.norm(vectors, axis=1)
    directions = np.divide(vectors, lengths[:, None], out=np.zeros_like(vectors), where=lengths[:, None] > 0)
    dofs = tuple(tuple(d for _, d in fd) for fd in file_dofs)
    columns = np.empty(len(shift), dtype=np.int64)
    at = 0
    for fd in file_dofs:
        for c, _ in fd:
            columns[c] = at
            at += 1
    n = len(names)
    layout = BvhLayout(
        tuple(j.name for j in bvh.joints),
        tuple(j.parent for j in bvh.joints),
        tuple(joint_bones),
        tuple(j.channels for j in bvh.joints),
        np.array([j.offset for j in bvh.joints], dtype=np.float64),
        tuple(j.end_site for j in bvh.joints),
        unit_m,
        unit_note,
        columns,
        shift,
    )
    skel = Skeleton(
        bone_names=tuple(names),
        parents=np.array(parents),
        directions=directions,
        lengths_m=lengths,
        axis_angles=np.zeros((n, 3)),
        axis_orders=("xyz",) * n,
        dofs=dofs,
        limits=tuple(np.tile([-np.inf, np.inf], (len(d), 1)) for d in dofs),
        root_position_m=np.asarray(bvh.joints[0].offset) * unit_m,
        unit_m=unit_m,
        angle_unit="deg",
        name=Path(bvh.source).stem,
        source=bvh.source,
        bvh=layout,
    )
    return skel, columns, shift


# ---------------------------------------------------------------------------------- units
UNITS_M = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "in": INCH_M, "cmu": CMU_UNIT_M}
"""Metres per unit of the length units a BVH file may be in (``cmu``: the CMU database's
ASF unit, 1/0.45 inch, which its BVH conversions keep)."""
PERSON_M = (1.4, 2.1)  # the height of a person, metres: what a guessed unit should give
TYPICAL_M = 1.75


def rest_size(bvh: BvhFile) -> float:
    """The largest extent, in file units, of the rest pose's joints and End Sites along any
    axis: the figure's height standing, its arm span in a T-pose, its length lying down."""
    origin = np.zeros((len(bvh.joints), 3))
    points = []
    for i, j in enumerate(bvh.joints):
        origin[i] = 0.0 if j.parent < 0 else origin[j.parent] + np.asarray(j.offset)
        points.append(origin[i])
        if j.end_site is not None:
            points.append(origin[i] + np.asarray(j.end_site))
    return float(np.ptp(np.asarray(points), axis=0).max())


def guess_unit(bvh: BvhFile) -> tuple[float, str]:
    """Metres per file unit for a file that does not say: the unit of :data:`UNITS_M` that
    makes the rest pose closest to a person's size, and a sentence saying so."""
    size = rest_size(bvh)
    if size <= 0:
        return 1.0, "units: the rest pose has no extent, so metres were assumed; set motion.units"
    name = min(UNITS_M, key=lambda u: abs(np.log(size * UNITS_M[u] / TYPICAL_M)))
    metres = size * UNITS_M[name]
    lo, hi = PERSON_M
    fits = "" if lo <= metres <= hi else f", outside a person's {lo:g}-{hi:g} m: set motion.units if that is wrong"
    return UNITS_M[name], f"units guessed: {name} (the rest pose is {size:.4g} units, {metres:.2f} m{fits})"


def unit_of(units: str | float, bvh: BvhFile) -> tuple[float, str]:
    """``units`` (``auto``, a name of :data:`UNITS_M` or metres per unit) as metres per unit,
    with a note of how it was chosen."""
    if units == "auto":
        return guess_unit(bvh)
    if isinstance(units, str):
        if units not in UNITS_M:
            raise InputError(f"unknown unit {units!r}; expected auto, {', '.join(UNITS_M)} or metres per unit")
        return UNITS_M[units], f"units: {units}, as given"
    return float(units), f"units: {float(units):g} m per unit, as given"


def read_bvh(path: str | Path, units: str | float = "auto", fps: float | None = None) -> Motion:
    """A BVH file as a :class:`Motion` (see the module docstring), lengths in metres by
    ``units``; ``fps`` overrides the file's Frame Time."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the BVH file: {exc.strerror or exc}", path) from None
    bvh = parse_bvh(data, path)
    unit_m, note = unit_of(units, bvh)
    motion = to_motion(bvh, unit_m, note)
    return motion if fps is None else dataclasses.replace(motion, fps=float(fps))
