"""Caches, locks and other runs' files that a user (or a disk) has damaged, linked or poisoned:
nothing stale, poisoned or foreign reaches a frame or a page, nothing is written through a link."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.rendering import plate as pl
from pipeline.rendering.plate_store import encode


def cli_args(*sets: str) -> list[str]:
    """``mocap render`` with each of ``sets`` as ``--set``, one worker, no progress bar."""
    return ["render", *(arg for item in sets for arg in ("--set", item)), "--workers", "1", "--no-progress"]


QUIET = ("outputs.gif=false", "outputs.onion_skin=false", "outputs.contact_sheet=false")
PLATED = cli_args("render.resolution=[320,120]", "render.spp=1", "frames.stop=3", "camera.preset=three_quarter", *QUIET)


def frames_of(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "demo" / "frames").glob("*.png"))}


def render(tmp_path: Path, out: str, monkeypatch, *more: str) -> tuple[int, dict]:
    monkeypatch.setenv("MOCAP_CACHE_DIR", str(tmp_path / "cache"))
    status = main([*PLATED, "--out-dir", str(tmp_path / out), *more])
    manifest = json.loads((tmp_path / out / "demo" / "manifest.json").read_text()) if status == 0 else {}
    return status, manifest


@pytest.fixture
def clean(tmp_path_factory, variant):
    """The frames of a run with an empty plate cache, and the cache it filled."""
    root = tmp_path_factory.mktemp("clean")
    mp = pytest.MonkeyPatch()
    try:
        status, manifest = render(root, "out", mp)
    finally:
        mp.undo()
    assert status == 0 and manifest["plate"]["used"]
    return frames_of(root / "out"), root / "cache" / "plates"


@pytest.mark.render
@pytest.mark.parametrize("poison", ["nan", "ones"])
def test_a_poisoned_plate_in_the_cache_is_rendered_again_not_used(tmp_path, monkeypatch, clean, capsys, poison):
    """A right-shaped strip of NaN (or of 1.0) over a cached one: the run warns once, renders
    the strip again and makes the clean run's frames."""
    frames, cached = clean
    plates = tmp_path / "cache" / "plates"
    plates.mkdir(parents=True)
    for f in cached.glob("*.plate"):
        (plates / f.name).write_bytes(f.read_bytes())
    victim = sorted(plates.glob("*-0.plate"))[0]
    rows = np.load(io.BytesIO(victim.read_bytes().partition(b"\n")[2])).shape
    bad = np.full(rows, np.nan if poison == "nan" else 1.0, np.float32)
    victim.write_bytes(_npy(bad))  # a plain .npy, as a hand-made file would be
    status, manifest = render(tmp_path, "out", monkeypatch)
    assert status == 0
    assert manifest["plate"]["strips_rendered"] == 1
    assert frames_of(tmp_path / "out") == frames
    assert capsys.readouterr().err.count("cannot be used") == 1


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


@pytest.mark.render
def test_frames_made_on_a_plate_that_is_not_the_stored_one_are_rendered_again(tmp_path, monkeypatch, clean):
    """Frames composited on a plate that passed every check but was not this scene's (all 1.0
    under a right checksum) are not reused once the store holds the real plate: their resume
    key covers the plate."""
    frames, cached = clean
    plates = tmp_path / "cache" / "plates"
    plates.mkdir(parents=True)
    for f in cached.glob("*.plate"):
        rows = np.load(io.BytesIO(f.read_bytes().partition(b"\n")[2])).shape
        (plates / f.name).write_bytes(encode(np.ones(rows, np.float32)))
    status, manifest = render(tmp_path, "out", monkeypatch)
    assert status == 0 and manifest["plate"]["strips_rendered"] == 0  # the crafted plate was used
    assert frames_of(tmp_path / "out") != frames
    for f in cached.glob("*.plate"):  # the cache is put right
        (plates / f.name).write_bytes(f.read_bytes())
    status, manifest = render(tmp_path, "out", monkeypatch)
    assert status == 0 and manifest["frames"]["rendered"] == len(frames)
    assert frames_of(tmp_path / "out") == frames
    status, manifest = render(tmp_path, "out", monkeypatch)  # and now they are reused
    assert status == 0 and manifest["frames"]["rendered"] == 0 and frames_of(tmp_path / "out") == frames


@pytest.mark.render
def test_a_resumed_run_whose_plate_was_pruned_renders_its_frames_again(tmp_path, monkeypatch, clean):
    """Without the plate on disk the frames cannot be shown to be on the plate the run would
    use: rendered again (the same bytes, since plates render the same on one machine)."""
    frames, _ = clean
    assert render(tmp_path, "out", monkeypatch)[0] == 0
    for f in (tmp_path / "cache" / "plates").glob("*.plate"):
        f.unlink()
    status, manifest = render(tmp_path, "out", monkeypatch)
    assert status == 0 and manifest["frames"]["rendered"] == len(frames) and frames_of(tmp_path / "out") == frames
    assert manifest["plate"]["strips_rendered"] == pl.PLATE_STRIPS


TINY = cli_args("render.resolution=[32,16]", "render.spp=1", "frames.stop=2", *QUIET)


@pytest.mark.render
@pytest.mark.parametrize("target", ["file", "missing", "fifo"])
def test_a_run_lock_that_is_a_link_or_a_pipe_is_refused_not_written_through(tmp_path, capsys, variant, target):
    victim = tmp_path / "victim.txt"
    if target == "file":
        victim.write_text("keep me")
    elif target == "fifo":
        os.mkfifo(victim)
    run = tmp_path / "out" / "demo"
    run.mkdir(parents=True)
    (run / ".mocap-run.lock").symlink_to(victim)
    assert main([*TINY, "--out-dir", str(tmp_path / "out")]) == 3
    err = capsys.readouterr().err
    assert ".mocap-run.lock" in err and "symbolic link" in err
    if target == "file":
        assert victim.read_text() == "keep me"
    else:
        assert not victim.exists() or not victim.is_file()
    assert not (run / "frames").exists() or not list((run / "frames").iterdir())


@pytest.mark.render
def test_a_batch_fails_only_the_clip_whose_lock_is_a_link(tmp_path, capsys, variant):
    (tmp_path / "a.yaml").write_text("name: a\nrender: {resolution: [32, 16], spp: 1}\nframes: {stop: 2}\n")
    (tmp_path / "b.yaml").write_text("name: b\nrender: {resolution: [32, 16], spp: 1}\nframes: {stop: 2}\n")
    (tmp_path / "out" / "a").mkdir(parents=True)
    (tmp_path / "out" / "a" / ".mocap-run.lock").symlink_to(tmp_path / "elsewhere")
    status = main(
        [
            "render",
            str(tmp_path / "a.yaml"),
            str(tmp_path / "b.yaml"),
            "--out-dir",
            str(tmp_path / "out"),
            "--workers",
            "1",
            "--no-progress",
        ]
    )
    assert status == 2  # a failed clip, as for a bad config
    clips = {c["name"]: c for c in json.loads((tmp_path / "out" / "index.json").read_text())["clips"]}
    assert clips["a"]["status"] == "failed" and "symbolic link" in clips["a"]["error"]
    assert clips["b"]["status"] == "done" and not (tmp_path / "elsewhere").exists()


@pytest.mark.render
def test_two_configs_of_one_name_in_a_batch_are_said_to_clash(tmp_path, capsys, variant):
    for stem in ("one", "two"):
        (tmp_path / f"{stem}.yaml").write_text(
            "name: same\nrender: {resolution: [32, 16], spp: 1}\nframes: {stop: 2}\n"
        )
    main(
        [
            "render",
            str(tmp_path / "one.yaml"),
            str(tmp_path / "two.yaml"),
            "--out-dir",
            str(tmp_path / "out"),
            "--workers",
            "1",
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert "two.yaml renders into" in err and "one.yaml" in err and "another run (PID" not in err


@pytest.mark.render
def test_a_bad_strip_warns_once_with_two_workers(tmp_path, monkeypatch, clean, capsys):
    """The run checks the store before its workers start: one warning, not one per worker."""
    frames, cached = clean
    plates = tmp_path / "cache" / "plates"
    plates.mkdir(parents=True)
    for f in cached.glob("*.plate"):
        (plates / f.name).write_bytes(f.read_bytes()[: len(f.read_bytes()) // 2])  # every strip cut short
    monkeypatch.setenv("MOCAP_CACHE_DIR", str(tmp_path / "cache"))
    args = [a if a != "1" else "2" for a in PLATED]  # --workers 2
    assert main([*args, "--out-dir", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert err.count("cannot be used") == len(list(cached.glob("*.plate"))), err  # one line per strip, once each
    assert frames_of(tmp_path / "out") == frames
