"""Mutations of real files: the ASF, AMC and config readers read each one, or refuse it with an
InputError that names a line; never another exception, a hang, or a value that is not finite.

Hypothesis draws 2500 edits (bytes cut, doubled or inserted, tokens swapped for odd
numbers and words, lines swapped or truncated) of the files in ``../shared/mocap`` and of the
shipped configs. Derandomized, so CI sees the same cases on every run.
"""

from __future__ import annotations

import functools
import re
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
from conftest import mocap_data_dir
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_real_data import MOTIONS, SKELETONS

from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.amc import parse_amc
from pipeline.mocap.asf import parse_asf

ROOT = Path(__file__).resolve().parents[1]
FUZZ = settings(
    max_examples=1000,
    derandomize=True,
    database=None,
    deadline=timedelta(seconds=5),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
ODD_TOKENS = [
    b"1e308",
    b"-1e309",
    b"nan",
    b"inf",
    b"-",
    b"+",
    b".",
    b"1e",
    b"0x10",
    b"1_0",
    b"\xff",
    b"\x00",
    b"\t",
    b"\r",
    b"\r\n",
    b"root",
    b":root",
    b":bonedata",
    b"begin",
    b"end",
    b"dof",
    b"limits",
    b"(",
    b")",
    b"9999999999999999999999",
    b"-0",
    b"1.5.5",
    b"",
    b" ",
    b"#",
    b"\xef\xbb\xbf",
    b"\xc3\xa9",
]


@st.composite
def mutated(draw, data: bytes) -> bytes:
    """``data`` after one to three edits."""
    for _ in range(draw(st.integers(1, 3))):
        if not data:
            return draw(st.sampled_from(ODD_TOKENS))
        kind = draw(st.sampled_from(["cut", "double", "insert", "token", "swap lines", "truncate"]))
        at = draw(st.integers(0, len(data) - 1))
        size = draw(st.integers(1, 64))
        if kind == "cut":
            data = data[:at] + data[at + size :]
        elif kind == "double":
            data = data[:at] + data[at : at + size] + data[at:]
        elif kind == "insert":
            data = data[:at] + draw(st.sampled_from(ODD_TOKENS) | st.binary(max_size=8)) + data[at:]
        elif kind == "token":
            tokens = list(re.finditer(rb"\S+", data))
            if tokens:
                m = tokens[draw(st.integers(0, len(tokens) - 1))]
                data = data[: m.start()] + draw(st.sampled_from(ODD_TOKENS)) + data[m.end() :]
        elif kind == "swap lines":
            lines = data.split(b"\n")
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
            data = b"\n".join(lines)
        else:
            data = data[:at]
    return data


def _head(data: bytes, lines: int) -> bytes:
    """The first ``lines`` lines: a mutation of a short head says as much as one of the whole file."""
    cut = -1
    for _ in range(lines):
        cut = data.find(b"\n", cut + 1)
        if cut < 0:
            return data
    return data[: cut + 1]


def _refused_with_a_line(exc: InputError) -> None:
    assert exc.path is not None and exc.line is not None and exc.line >= 1, f"no line: {exc}"


@functools.cache
def _skeletons() -> dict[str, bytes]:
    root = mocap_data_dir()
    return {name: (root / name).read_bytes() for name in SKELETONS}


@functools.cache
def _motions() -> dict[str, tuple]:
    """AMC name -> its skeleton and the first 400 lines of the file (the readable pairs)."""
    root = mocap_data_dir()
    return {
        amc: (parse_asf((root / asf).read_bytes(), asf), _head((root / amc).read_bytes(), 400))
        for amc, asf, *_ in MOTIONS
        if SKELETONS.get(asf) is None
    }


needs_data = pytest.mark.skipif(
    mocap_data_dir() is None, reason="needs the real files (../shared/mocap or $MOCAP_DATA)"
)


@pytest.mark.realdata
@needs_data
@FUZZ
@given(data=st.data())
def test_a_mutated_skeleton_is_read_or_refused_with_its_line(data):
    name = data.draw(st.sampled_from(sorted(SKELETONS)))
    text = data.draw(mutated(_skeletons()[name]))
    try:
        skel = parse_asf(text, name)
    except InputError as exc:
        _refused_with_a_line(exc)
        return
    for field in ("directions", "lengths_m", "axis_angles", "root_position_m"):
        assert np.all(np.isfinite(getattr(skel, field))), field
    assert all(np.all(~np.isnan(lim)) for lim in skel.limits)  # limits may be infinite (open), never NaN


@pytest.mark.realdata
@needs_data
@FUZZ
@given(data=st.data())
def test_a_mutated_motion_is_read_or_refused_with_its_line(data):
    name = data.draw(st.sampled_from(sorted(_motions())))
    skel, original = _motions()[name]
    text = data.draw(mutated(original))
    try:
        motion = parse_amc(text, skel, "fuzz.amc")
    except InputError as exc:
        _refused_with_a_line(exc)
        return
    assert np.all(np.isfinite(motion.channels))
    if motion.n_frames:
        poses = forward_kinematics(motion)
        assert np.all(np.isfinite(poses.end)) and np.all(np.isfinite(poses.orientation))


CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))


@settings(FUZZ, max_examples=500)  # a config read is pydantic's and ruamel's work, 10 ms
@given(data=st.data())
def test_a_mutated_config_is_read_or_refused(tmp_path_factory, data):
    """A config refused names its file (and, where there is one, the line and key)."""
    from pipeline.config.load import load_config

    source = data.draw(st.sampled_from(CONFIGS))
    path = tmp_path_factory.getbasetemp() / "fuzz" / source.name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(data.draw(mutated(source.read_bytes())))
    try:
        loaded = load_config(path, root=ROOT)
    except InputError as exc:
        assert exc.path is not None or exc.key is not None, str(exc)
        return
    assert loaded.name


@functools.cache
def _bvh_heads() -> dict[str, bytes]:
    """BVH name -> its hierarchy and first 60 frame lines."""
    root = mocap_data_dir() / "bvh"
    out = {}
    for p in sorted(root.rglob("*.bvh")):
        data = p.read_bytes()
        motion = data.find(b"MOTION")
        head = _head(data[motion:], 63)
        frames = head.count(b"\n") - 3
        out[p.relative_to(root).as_posix()] = data[:motion] + re.sub(rb"Frames:\s*\d+", b"Frames: %d" % frames, head, 1)
    return out


@pytest.mark.realdata
@needs_data
@FUZZ
@given(data=st.data())
def test_a_mutated_bvh_is_read_or_refused_with_its_line(data):
    from pipeline.mocap.bvh import parse_bvh, to_motion

    name = data.draw(st.sampled_from(sorted(_bvh_heads())))
    text = data.draw(mutated(_bvh_heads()[name]))
    try:
        bvh = parse_bvh(text, "fuzz.bvh")
    except InputError as exc:
        _refused_with_a_line(exc)
        return
    assert np.all(np.isfinite(bvh.values))
    poses = forward_kinematics(to_motion(bvh, 0.01))
    assert np.all(np.isfinite(poses.end)) and np.all(np.isfinite(poses.orientation))


FUZZ_FILES = settings(
    max_examples=600,
    derandomize=True,
    database=None,
    deadline=timedelta(seconds=5),
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)  # files the tool writes itself


def _a_strip() -> bytes:
    from pipeline.rendering.plate_store import encode

    rng = np.random.default_rng(7)
    return encode(rng.random((5, 7, 3)).astype(np.float32))


@FUZZ_FILES
@given(data=st.data())
def test_a_mutated_plate_strip_is_used_only_if_it_is_the_stored_one(tmp_path_factory, data):
    """Whatever a plate file holds, the store gives back either exactly the pixels that were
    saved or nothing (and then has removed the file); it never raises or blocks."""
    from pipeline.rendering.plate_store import PlateStore, decode

    good = _a_strip()
    text = data.draw(mutated(good))
    folder = tmp_path_factory.mktemp("plates")
    (folder / "s.plate").write_bytes(text)
    got = PlateStore(folder).load("s")
    if got is None:
        assert not (folder / "s.plate").exists()
    else:
        assert np.array_equal(got[0], decode(good)[0]) and np.isfinite(got[0]).all()


_MANIFEST = (
    '{"config_hash": "abc", "frames": {"count": 3, "video_fps": 30.0, "files": [{"path": '
    '"frames/frame_00000.png"}, {"path": "frames/frame_00001.png"}]}, "config": {"warp": {"keys": '
    '[[110, 80]], "curve": "smooth", "align_to": null}}, "name": "demo"}'
).encode()


@FUZZ_FILES
@given(data=st.data())
def test_a_mutated_foreign_manifest_is_listed_or_called_unreadable(tmp_path_factory, data):
    """Whatever another folder's manifest holds, the index lists the run or calls it unreadable
    with a reason; it never raises, and every link it makes stays inside the root."""
    from pipeline.outputs import pages

    root = tmp_path_factory.mktemp("root")
    (root / "run" / "frames").mkdir(parents=True)
    (root / "run" / "frames" / "frame_00001.png").write_bytes(b"x")
    (root / "run" / "manifest.json").write_bytes(data.draw(mutated(_MANIFEST)))
    rows = pages.scan_runs(root)
    assert [r.name for r in rows] == ["run"] and rows[0].status in ("done", "unreadable")
    assert rows[0].status == "done" or rows[0].error.startswith("manifest.json: ")
    page = pages.index_html(rows)
    for link in re.findall(r'(?:src|href)="([^"]+)"', page):
        assert not link.startswith(("/", "..")) and ":" not in link and "/../" not in link, link
