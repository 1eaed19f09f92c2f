"""Acclaim motion files (AMC) to :class:`~pipeline.mocap.motion.Motion`.

The whole file is read at once and numbers are converted in bulk with numpy: token boundaries,
line structure and bone names are found with array operations on the bytes, and all values are
parsed by one call. There is no Python loop over lines or values except to locate an error.

What the reader accepts, and what it means:

- Header lines before the first frame number: ``#`` comments, ``:FULLY-SPECIFIED``,
  ``:DEGREES`` / ``:RADIANS`` (without either, the ASF's ``angle`` unit applies) and
  ``:FORCE-ALL-JOINTS-BE-3DOF``; other ``:`` keywords are logged and ignored. Comment and blank
  lines may appear anywhere.
- A frame is a line holding one integer (its frame number, kept in ``Motion.frame_ids``) and the
  bone lines after it, ``name v1 v2 ...``, in any order. Values fill the bone's ``dof`` tokens in
  the order the ASF lists them. Frame numbers must increase strictly.
- ``:FORCE-ALL-JOINTS-BE-3DOF`` (written by the USC mocapPlayer) makes every bone that rotates a
  full three-axis joint, as that reader does: each of its lines carries the bone's own dofs first,
  then its missing axes in x, y, z order, and the three rotations compose about x, then y, then z.
  The returned motion's ``skeleton`` is the given one with those bones widened to ``rx ry rz``.
- A bone without dofs may be listed with values (MotionData writes ``0 0 0`` for its dummy
  bones). Those values must be zero (within 1e-3 degrees): the skeleton says the bone cannot
  move, so a non-zero value is an error rather than a motion we would silently drop.
- A bone with dofs that no frame mentions keeps its rest pose (zeros), with a warning. Under
  ``:FULLY-SPECIFIED`` a bone that some frames give and others omit is an error (the file is
  incomplete, e.g. truncated mid-frame); without it, an omitted bone holds its last value
  (zero before its first line), as in a file that only writes what changed.

Everything else (a wrong number of values, an unknown bone, a non-numeric value, duplicate or
decreasing frame numbers, a bone listed twice in a frame, data before the first frame number)
raises :class:`~pipeline.errors.InputError` naming the file, line and what was expected.
"""

from __future__ import annotations

import hashlib
import logging
import re
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline import limits
from pipeline.errors import InputError
from pipeline.mocap.motion import DEFAULT_FPS, Motion
from pipeline.mocap.skeleton import ROTATION_DOFS, Skeleton
from pipeline.mocap.text import decode, parse_float, text_bytes

log = logging.getLogger(__name__)

KNOWN_KEYWORDS = (":FULLY-SPECIFIED", ":DEGREES", ":RADIANS", ":FORCE-ALL-JOINTS-BE-3DOF")
PAD_TOLERANCE_DEG = 1e-3
"""Largest value accepted (degrees) on a line for a bone that has no dofs."""

_NAME_START = np.zeros(256, dtype=bool)
_NAME_START[[*range(ord("a"), ord("z") + 1), *range(ord("A"), ord("Z") + 1), ord("_"), *range(128, 256)]] = True
_MASKS = np.array([(1 << (8 * k)) - 1 for k in range(8)] + [(1 << 64) - 1], dtype=np.uint64)
_SPACES = np.uint64(0x2020202020202020)
_PAD = 16  # zero bytes after the text, so 16-byte reads at any name start stay in the buffer
LONG_NAME = np.uint64(1 << 63)  # marks the second word of a name of 16 bytes or more


def name_key(name: bytes) -> tuple[int, int, int]:
    """A bone name as the bulk parser compares it: two little-endian 64-bit words and a length.
    A name of up to 15 bytes is its bytes, zero-padded; a longer one keeps its first 8 bytes and
    a 63-bit hash of the rest, with the top bit set (a short name's 16th byte is 0, so the two
    kinds never meet)."""
    if len(name) <= 15:
        k0, k1 = np.frombuffer(name.ljust(16, b"\0"), dtype="<u8")
        return int(k0), int(k1), len(name)
    k0 = int(np.frombuffer(name[:8], dtype="<u8")[0])
    rest = int.from_bytes(hashlib.blake2b(name[8:], digest_size=8).digest(), "little")
    return k0, rest | int(LONG_NAME), len(name)


class _Located(Exception):
    """An error at a 0-based body line, turned into an InputError by the caller."""

    def __init__(self, body_line: int, message: str) -> None:
        self.body_line = body_line
        self.message = message


def _ramp(counts: NDArray[np.int64]) -> NDArray[np.int64]:
    """``concatenate([arange(c) for c in counts])`` without a Python loop."""
    starts = np.cumsum(counts) - counts
    return np.arange(int(counts.sum())) - np.repeat(starts, counts)


def _split_header(data: bytes, path: str) -> tuple[list[str], int, int]:
    """Header keywords, the byte offset where the frames start, and the header's line count."""
    keywords: list[str] = []
    pos = 0
    line_no = 0
    n = len(data)
    while pos < n:
        nl = data.find(b"\n", pos)
        end = n if nl < 0 else nl
        s = data[pos:end].strip()
        if s and not s.startswith(b"#"):
            if not s.startswith(b":"):
                break
            keyword = decode(s)[0].split()[0].upper()
            keywords.append(keyword)
            if keyword not in KNOWN_KEYWORDS:
                log.warning("%s:%d: unknown AMC keyword %s ignored", path, line_no + 1, keyword)
        pos = n if nl < 0 else nl + 1
        line_no += 1
    return keywords, pos, line_no


def parse_amc(
    data: bytes | str,
    skeleton: Skeleton,
    path: str | Path = "<string>",
    fps: float = DEFAULT_FPS,
) -> Motion:
    """Read an AMC file's bytes into a :class:`Motion` on ``skeleton``.

    Parameters
    ----------
    data : bytes or str
        The whole file.
    skeleton : Skeleton
        The skeleton whose bones the file names.
    path : str or Path
        For messages and ``Motion.source``.
    fps : float
        Frame rate to record (AMC files carry none; 120 Hz for CMU and HDM05).
    """
    path = str(path)
    data = text_bytes(data.encode("utf-8") if isinstance(data, str) else data, path)
    if b"\r" in data and b"\n" not in data:
        data = data.replace(b"\r", b"\n")  # classic Mac line ends
    keywords, body_start, header_lines = _split_header(data, path)
    if ":RADIANS" in keywords and ":DEGREES" in keywords:
        raise InputError("header says both :DEGREES and :RADIANS; expected one", path)
    file_skel = skeleton
    if ":FORCE-ALL-JOINTS-BE-3DOF" in keywords:
        file_skel, skeleton, columns = three_dof_layouts(skeleton, path)
    try:
        channels, frame_ids = _parse_body(data, body_start, file_skel, keywords)
    except _Located as exc:
        raise InputError(exc.message, path, header_lines + exc.body_line + 1) from None
    if file_skel is not skeleton:
        reordered = np.empty_like(channels)
        reordered[:, columns] = channels
        channels = reordered
    if channels.shape[0] == 0:
        log.warning("%s: the motion has no frames", path)
    return Motion(skeleton, channels, frame_ids, fps, path)


CHUNK_BYTES = 4 << 20  # the body is parsed in pieces of about this size, so its temporaries stay small
_FRAME_LINE = re.compile(rb"\n[ \t]*[0-9]+[ \t]*\r?\n")


def _chunks(data: bytes, start: int) -> list[tuple[int, int]]:
    """``(start, end)`` byte ranges of the body, each about :data:`CHUNK_BYTES` long and each
    after the first beginning at a frame-number line, so that every piece is a body of its own."""
    out = []
    while len(data) - start > 2 * CHUNK_BYTES:
        m = _FRAME_LINE.search(data, start + CHUNK_BYTES)
        if m is None:
            break
        out.append((start, m.start() + 1))
        start = m.start() + 1
    return out + [(start, len(data))]


def _parse_body(data: bytes, body_start: int, skel: Skeleton, keywords: list[str]):
    """``(channels (F, C), frame_ids (F,))`` of the body, parsed piece by piece (its temporaries
    take several times the bytes they parse); then the bones some frames leave out hold their
    last value, across pieces."""
    pieces = _chunks(data, body_start)
    channels = frame_ids = present = frame_lines = None
    n = line = 0
    for start, end in pieces:
        body = _Body(data[start:end], skel, keywords)
        try:
            ch, ids, pres, lines = body.parse()
        except _Located as exc:
            raise _Located(line + exc.body_line, exc.message) from None
        if n and len(ids) and ids[0] <= frame_ids[n - 1]:
            what = "duplicate" if ids[0] == frame_ids[n - 1] else "decreasing"
            raise _Located(
                line + int(lines[0]),
                f"{what} frame number {ids[0]} after {frame_ids[n - 1]}; expected frame numbers that increase",
            )
        if len(pieces) == 1:
            channels, frame_ids, present, frame_lines = ch, ids, pres, lines
            n = len(ids)
            break
        if channels is None:  # room for the whole body at this piece's bytes per frame, a quarter more
            room = int(1.25 * len(ids) * (len(data) - body_start) / (end - start)) + 64
            channels, frame_ids = np.empty((room, ch.shape[1])), np.empty(room, dtype=np.int64)
            present, frame_lines = np.empty((room, pres.shape[1]), dtype=bool), np.empty(room, dtype=np.int64)
        if n + len(ids) > len(frame_ids):  # frames shorter than the first piece's: grow
            grow = n + len(ids) + len(frame_ids) // 2
            channels, frame_ids, present, frame_lines = (
                np.resize(a, (grow, *a.shape[1:])) for a in (channels, frame_ids, present, frame_lines)
            )
        for whole, part in ((channels, ch), (frame_ids, ids), (present, pres), (frame_lines, lines + line)):
            whole[n : n + len(ids)] = part
        n += len(ids)
        line += data.count(b"\n", start, end)
    for a in (channels, frame_ids, present, frame_lines):
        a.resize((n, *a.shape[1:]), refcheck=False)  # in place: no second copy of a long motion
    _hold_missing(channels, present, skel, ":FULLY-SPECIFIED" in keywords, frame_ids, frame_lines)
    channels.setflags(write=False)  # handed to the Motion as it is
    return channels, frame_ids


def _hold_missing(channels, present, skel: Skeleton, fully: bool, frame_ids, frame_lines) -> None:
    """Bones a frame leaves out hold their last value (zero before their first line), in place;
    under ``:FULLY-SPECIFIED`` a bone that some frames give and others omit is an error."""
    n_frames = len(frame_ids)
    movable = np.diff(skel.channel_offsets) > 0
    never = movable & ~present.any(axis=0)
    if n_frames and np.any(never):
        log.warning(
            "no frame gives bone(s) %s; they keep the rest pose",
            ", ".join(skel.bone_names[j] for j in np.flatnonzero(never)),
        )
    partial = movable & present.any(axis=0) & ~present.all(axis=0)
    if not np.any(partial):
        return
    j = int(np.flatnonzero(partial)[0])
    f = int(np.argmin(present[:, j]))
    if fully:
        raise _Located(
            int(frame_lines[f]),
            f"frame {frame_ids[f]} has no line for bone {skel.bone_names[j]!r}; "
            "expected every bone with dofs in every frame (the file says :FULLY-SPECIFIED)",
        )
    log.info(
        "some frames omit bones (first: %s in frame %d); they hold their last value", skel.bone_names[j], frame_ids[f]
    )
    for j in np.flatnonzero(partial):
        sl = skel.channel_slice(int(j))
        last = np.maximum.accumulate(np.where(present[:, j], np.arange(n_frames), -1))
        held = channels[np.maximum(last, 0), sl]
        held[last < 0] = 0.0
        channels[:, sl] = held


def three_dof_layouts(skel: Skeleton, path: str) -> tuple[Skeleton, Skeleton, NDArray[np.int64]]:
    """Skeletons for :FORCE-ALL-JOINTS-BE-3DOF: as the file lays values out, and as they compose.

    Every bone with at least one rotation gets the missing ones appended in x, y, z order (the
    file's layout); in the composing skeleton its rotation tokens are put in x, y, z order, which
    is how the USC reader composes them. ``columns[i]`` is where file channel ``i`` goes.
    """
    file_dofs, canon_dofs, file_limits, canon_limits = [], [], [], []
    for j, dofs in enumerate(skel.dofs):
        rot = [d for d in dofs if d in ROTATION_DOFS]
        if j == 0 or not rot or len(rot) == 3:
            file_dofs.append(dofs)
            canon_dofs.append(dofs)
            file_limits.append(skel.limits[j])
            canon_limits.append(skel.limits[j])
            continue
        if rot != sorted(rot):
            raise InputError(
                f"bone {skel.bone_names[j]!r} has dof order {' '.join(dofs)}; :FORCE-ALL-JOINTS-BE-3DOF "
                "needs rotations listed in x, y, z order to widen them",
                path,
            )
        missing = [d for d in ROTATION_DOFS if d not in rot]
        fd = tuple(dofs) + tuple(missing)
        it = iter(sorted(d for d in fd if d in ROTATION_DOFS))
        cd = tuple(next(it) if d in ROTATION_DOFS else d for d in fd)
        lim = np.vstack([skel.limits[j], np.tile([-np.inf, np.inf], (len(missing), 1))])
        file_dofs.append(fd)
        canon_dofs.append(cd)
        file_limits.append(lim)
        canon_limits.append(lim[[fd.index(d) for d in cd]])
    file_skel = skel.replace(dofs=tuple(file_dofs), limits=tuple(file_limits))
    canon_skel = skel.replace(dofs=tuple(canon_dofs), limits=tuple(canon_limits))
    columns = (
        np.concatenate(
            [
                canon_skel.channel_offsets[j] + np.array([cd.index(d) for d in fd], dtype=np.int64)
                for j, (fd, cd) in enumerate(zip(file_dofs, canon_dofs))
            ]
        )
        if file_dofs
        else np.zeros(0, dtype=np.int64)
    )
    return file_skel, canon_skel, columns


class _Body:
    """The frames of one AMC file, parsed with array operations on its bytes."""

    def __init__(self, body: bytes, skel: Skeleton, keywords: list[str]) -> None:
        self.body = body
        self.skel = skel
        self.degrees = ":DEGREES" in keywords or (":RADIANS" not in keywords and skel.angle_unit == "deg")
        buf = bytearray(body)
        buf += b"\n" + b"\0" * _PAD
        self.arr = np.frombuffer(buf, dtype=np.uint8)  # writable: names get blanked in place
        self.n = len(body) + 1

    # ------------------------------------------------------------ helpers
    def token_text(self, pos: int) -> str:
        end = pos
        while end < len(self.body) and self.body[end] > 32:
            end += 1
        return self.body[pos:end].decode("latin-1")

    def line_of(self, pos: int) -> int:
        return int(np.searchsorted(self.newlines, pos))

    def _tokens(self) -> None:
        text = self.arr[: self.n]
        nonspace = text > 32
        start = np.empty_like(nonspace)
        start[0] = nonspace[0]
        np.greater(nonspace[1:], nonspace[:-1], out=start[1:])
        self.tok_s = np.flatnonzero(start)
        self.newlines = np.flatnonzero(text == 10)
        is_hash = text[self.tok_s] == ord("#")
        if np.any(is_hash):
            self._drop_comments(np.flatnonzero(is_hash))
        before_nl = np.searchsorted(self.tok_s, self.newlines)  # tokens before each line end
        self.line_first = np.empty_like(before_nl)
        self.line_first[:1] = 0
        self.line_first[1:] = before_nl[:-1]
        self.per_line = before_nl - self.line_first

    def _drop_comments(self, hash_tok: NDArray[np.int64]) -> None:
        """Blank '#' to the end of its line and forget those tokens."""
        pos = self.tok_s[hash_tok]
        line = np.searchsorted(self.newlines, pos)
        first = np.unique(line, return_index=True)[1]
        pos, line = pos[first], line[first]
        counts = self.newlines[line] - pos
        self.arr[np.repeat(pos, counts) + _ramp(counts)] = 32
        self.tok_s = np.flatnonzero(np.diff((self.arr[: self.n] > 32).view(np.int8), prepend=np.int8(0)) == 1)

    # -------------------------------------------------------------- parse
    def parse(self) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64]]:
        """``(channels (F, C), frame ids (F,), which bones each frame gives (F, J), the body line of
        each frame (F,))``; bones a frame leaves out are zero (see :func:`_hold_missing`)."""
        skel = self.skel
        self._tokens()
        text = self.arr[: self.n]
        used = np.flatnonzero(self.per_line)
        lead_pos = self.tok_s[self.line_first[used]]
        lead_byte = text[lead_pos]
        is_keyword = lead_byte == ord(":")
        if np.any(is_keyword):
            raise _Located(
                int(used[np.argmax(is_keyword)]),
                "unexpected keyword among the frames; expected it before the first frame",
            )
        is_name_line = _NAME_START[lead_byte]
        frame_lines = used[~is_name_line]
        bone_lines = used[is_name_line]
        multi = self.per_line[frame_lines] != 1
        if np.any(multi):
            raise _Located(
                int(frame_lines[np.argmax(multi)]),
                "expected a frame number alone on its line, or a bone name followed by its values",
            )
        if len(bone_lines) and (not len(frame_lines) or bone_lines[0] < frame_lines[0]):
            raise _Located(int(bone_lines[0]), "expected a frame number before the first bone line")
        name_tok = self.line_first[bone_lines]
        n_names = int(_NAME_START[text[self.tok_s]].sum())
        if n_names != len(bone_lines):  # a word where a number belongs
            is_name_tok = np.zeros(len(self.tok_s), dtype=bool)
            is_name_tok[name_tok] = True
            k = int(np.argmax(_NAME_START[text[self.tok_s]] & ~is_name_tok))
            raise _Located(
                self.line_of(self.tok_s[k]), f"expected a number, got {self.token_text(int(self.tok_s[k]))!r}"
            )

        ns = self.tok_s[name_tok]
        w0, w1, lengths = self._name_words(ns, bone_lines)
        self._blank_names(ns, w0, w1, lengths)
        values = self._numbers(len(self.tok_s) - len(bone_lines))

        # frame numbers
        fidx = self.line_first[frame_lines] - np.searchsorted(bone_lines, frame_lines)
        fvals = values[fidx]
        frac = fvals != np.round(fvals)
        if np.any(frac):
            k = int(np.argmax(frac))
            raise _Located(int(frame_lines[k]), f"expected an integer frame number, got {fvals[k]:g}")
        frame_ids = fvals.astype(np.int64)
        step = np.diff(frame_ids)
        if np.any(step <= 0):
            k = int(np.argmax(step <= 0))
            what = "duplicate" if step[k] == 0 else "decreasing"
            raise _Located(
                int(frame_lines[k + 1]),
                f"{what} frame number {frame_ids[k + 1]} after {frame_ids[k]}; expected frame numbers that increase",
            )

        n_vals = self.per_line[bone_lines] - 1
        per_frame = self._uniform_frames(w0, w1, lengths, frame_lines, bone_lines)
        filled = None
        if per_frame is not None:
            filled = self._fill_uniform(values, len(frame_ids), per_frame, n_vals)
        if filled is None:
            row = np.searchsorted(frame_lines, bone_lines) - 1
            first_val = self.line_first[bone_lines] - np.arange(len(bone_lines))
            bone_id = self._lookup(w0, w1, lengths, bone_lines)
            filled = self._fill(values, frame_ids, bone_lines, row, bone_id, n_vals, first_val)
        channels, present = filled
        scale = np.where(skel.is_angle_channel, np.pi / 180.0 if self.degrees else 1.0, skel.unit_m)
        channels *= scale
        return channels, frame_ids, present, frame_lines

    def _name_words(self, ns, bone_lines):
        """Each name's bytes as two little-endian 64-bit words (zero past its end) and its length."""
        u64 = np.ndarray(shape=(len(self.arr) - 7,), dtype="<u8", buffer=self.arr, offset=0, strides=(1,))
        w0 = u64[ns]
        w1 = u64[ns + 8]
        raw = np.stack([w0, w1], axis=1).view(np.uint8).reshape(-1, 16)
        ends = raw <= 32
        lengths = np.argmax(ends, axis=1)
        long = ~ends.any(axis=1)
        lengths[long] = 16
        w0 = w0 & _MASKS[np.minimum(lengths, 8)]
        w1 = w1 & _MASKS[np.clip(lengths - 8, 0, 8)]
        for k in np.flatnonzero(long):  # rare: names of 16 bytes or more, keyed one by one
            _, w1[k], lengths[k] = name_key(self.token_text(int(ns[k])).encode("latin-1"))
        return w0, w1, lengths

    def _blank_names(self, ns, w0, w1, lengths) -> None:
        """Overwrite the names with spaces so the rest of the text is only numbers."""
        if len(ns) == 0:
            return
        if np.min(np.diff(ns), initial=1 << 30) < 8 or lengths.max() > 16:  # words would overlap, or not cover it
            self.arr[np.repeat(ns, lengths) + _ramp(lengths)] = 32
            return
        u64 = np.ndarray(shape=(len(self.arr) - 7,), dtype="<u8", buffer=self.arr, offset=0, strides=(1,))
        m0 = _MASKS[np.minimum(lengths, 8)]
        u64[ns] = (u64[ns] & ~m0) | (_SPACES & m0)
        long = lengths > 8
        if np.any(long):
            at = ns[long] + 8
            m1 = _MASKS[lengths[long] - 8]
            u64[at] = (u64[at] & ~m1) | (_SPACES & m1)

    def _numbers(self, n_numbers: int) -> NDArray[np.float64]:
        if n_numbers:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error")
                    values = np.fromstring(self.arr[: self.n].tobytes(), sep=" ")
                if len(values) == n_numbers and np.all(np.abs(values) <= limits.MOTION_VALUE):  # NaN fails it too
                    return values
            except (ValueError, DeprecationWarning):
                pass
            self._locate_bad_number()
        return np.zeros(0)

    def _locate_bad_number(self) -> None:
        """Raise for the first token that is not a finite number (error path only)."""
        text = self.arr[: self.n]
        for pos in self.tok_s:
            if text[pos] == 32:  # a blanked name
                continue
            token = self.token_text(int(pos))
            value = parse_float(token)
            if value is None or not np.isfinite(value) or not all(c in "0123456789+-.eE" for c in token):
                raise _Located(self.line_of(int(pos)), f"expected a finite number, got {token!r}")
            if abs(value) > limits.MOTION_VALUE:
                raise _Located(
                    self.line_of(int(pos)), f"expected a value within ±{limits.MOTION_VALUE:g}, got {token!r}"
                )
        raise AssertionError("bulk number parse disagreed with per-token parse")  # a bug, not bad input

    def _uniform_frames(self, w0, w1, lengths, frame_lines, bone_lines) -> NDArray[np.int64] | None:
        """The bones of one frame when every frame names the same bones in the same order on the
        lines right after its frame number (true of real files); else ``None``."""
        n_frames, n_bl = len(frame_lines), len(bone_lines)
        if not (n_bl and n_frames and n_bl % n_frames == 0):
            return None
        nb = n_bl // n_frames
        lines = bone_lines.reshape(n_frames, nb)
        if not (
            np.array_equal(lines, frame_lines[:, None] + np.arange(1, nb + 1))
            and np.all(w0.reshape(n_frames, nb) == w0[:nb])
            and np.all(w1.reshape(n_frames, nb) == w1[:nb])
        ):
            return None
        return self._lookup(w0[:nb], w1[:nb], lengths[:nb], bone_lines[:nb])

    def _fill_uniform(self, values, n_frames, per_frame, n_vals) -> NDArray[np.float64] | None:
        """Channels of a file whose frames all list ``per_frame`` bones with exactly their dofs.

        Then each frame is one block of values (frame number first) and the whole motion one
        reshape; anything else returns ``None`` for the general path, which also reports errors.
        """
        skel = self.skel
        n_dof = np.diff(skel.channel_offsets)
        want = n_dof[per_frame]
        if len(np.unique(per_frame)) != len(per_frame) or not np.array_equal(n_vals, np.tile(want, n_frames)):
            return None
        block = values.reshape(n_frames, 1 + int(want.sum()))
        cols = np.concatenate([np.arange(skel.channel_offsets[j], skel.channel_offsets[j + 1]) for j in per_frame])
        channels = np.zeros((n_frames, skel.n_channels))
        channels[:, cols] = block[:, 1:]
        present = np.zeros((n_frames, skel.n_bones), dtype=bool)
        present[:, per_frame] = True
        return channels, present

    def _lookup(self, w0, w1, lengths, bone_lines) -> NDArray[np.int64]:
        skel = self.skel
        keys = {name_key(name.encode("utf-8")): j for j, name in enumerate(skel.bone_names)}
        uniq, inverse = np.unique(np.stack([w0, w1, lengths.astype(np.uint64)], axis=1), axis=0, return_inverse=True)
        ids = np.empty(len(uniq), dtype=np.int64)
        for u, (k0, k1, n) in enumerate(uniq):
            j = keys.get((int(k0), int(k1), int(n)))
            if j is None:
                k = int(np.argmax(inverse.reshape(-1) == u))
                if int(k1) & int(LONG_NAME):
                    name = self.token_text(int(self.tok_s[self.line_first[bone_lines[k]]]))
                else:
                    name = bytes(np.array([k0, k1], dtype="<u8").view(np.uint8)[: int(n)]).decode("utf-8", "replace")
                hint = " (the root is written 'root')" if name.lower() == "root" else ""
                raise _Located(int(bone_lines[k]), f"unknown bone {name!r}: not in the skeleton {skel.source}{hint}")
            ids[u] = j
        return ids[inverse.reshape(-1)]

    def _fill(self, values, frame_ids, bone_lines, row, bone_id, n_vals, first_val):
        """Check value counts and scatter the values into the ``(F, C)`` channel array; also which
        bones each frame gives ``(F, J)``."""
        skel = self.skel
        n_frames, n_bones = len(frame_ids), skel.n_bones
        n_dof = np.diff(skel.channel_offsets)
        want = n_dof[bone_id]
        dofless_ok = (want == 0) & (n_vals <= 6)
        wrong = (n_vals != want) & ~dofless_ok
        if np.any(wrong):
            k = int(np.argmax(wrong))
            j = int(bone_id[k])
            raise _Located(
                int(bone_lines[k]),
                f"expected {want[k]} values for bone {skel.bone_names[j]!r} "
                f"(dof {' '.join(skel.dofs[j]) or 'none'}), got {n_vals[k]}",
            )
        extra = n_vals - want
        if np.any(extra > 0):
            self._check_padding(values, bone_lines, bone_id, first_val + want, extra)

        key = row * n_bones + bone_id
        seen = np.bincount(key, minlength=n_frames * n_bones)
        if np.any(seen > 1):
            twice = np.flatnonzero(seen[key] > 1)
            k = int(twice[1])
            raise _Located(
                int(bone_lines[k]),
                f"bone {skel.bone_names[int(bone_id[k])]!r} appears twice in frame {frame_ids[row[k]]}",
            )

        channels = np.zeros((n_frames, skel.n_channels))
        src = np.repeat(first_val, want) + _ramp(want)
        dst = np.repeat(row * skel.n_channels + skel.channel_offsets[bone_id], want) + _ramp(want)
        channels.reshape(-1)[dst] = values[src]
        return channels, seen.reshape(n_frames, n_bones) > 0

    def _check_padding(self, values, bone_lines, bone_id, pad_start, extra) -> None:
        """Values given for a bone without dofs must be zero."""
        lines_x = np.flatnonzero(extra > 0)
        idx = np.repeat(pad_start[lines_x], extra[lines_x]) + _ramp(extra[lines_x])
        limit = PAD_TOLERANCE_DEG if self.degrees else np.deg2rad(PAD_TOLERANCE_DEG)
        over = np.abs(values[idx]) > limit
        if np.any(over):
            i = int(np.argmax(over))
            k = int(np.repeat(lines_x, extra[lines_x])[i])
            j = int(bone_id[k])
            raise _Located(
                int(bone_lines[k]),
                f"bone {self.skel.bone_names[j]!r} has dof {' '.join(self.skel.dofs[j]) or 'none'} "
                f"but its line moves it by {values[idx][i]:g}; expected zeros for a bone "
                "that cannot move",
            )
        log.info(
            "%d lines give values for bones without dofs (all zero within %g deg)", len(lines_x), PAD_TOLERANCE_DEG
        )


def read_amc(path: str | Path, skeleton: Skeleton, fps: float = DEFAULT_FPS) -> Motion:
    """Read an AMC file from disk (see :func:`parse_amc`)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read motion file: {exc.strerror}", path) from None
    return parse_amc(data, skeleton, path, fps)
