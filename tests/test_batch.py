"""Batches: several configs and sweep points in one `mocap render`, one pool of workers."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.config.sweep import expand, point_name, points
from pipeline.errors import InputError

TINY = """
name: {name}
warp: {{keys: ["{key}"], curve: smooth, fps: 30}}
render: {{resolution: [48, 32], spp: 1}}
frames: {{stop: 4}}
outputs:
  gif: false
  contact_sheet: {{columns: 2, width: 200}}
  onion_skin: false
"""
RUN = ["--no-progress", "--workers", "2"]


def tiny(tmp_path: Path, name: str, key: str = "110:80", extra: str = "") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text(TINY.format(name=name, key=key) + extra)
    return p


def frames_of(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((folder / "frames").glob("*.png"))}


def test_a_batch_renders_what_separate_runs_render_and_lists_every_clip(tmp_path, variant, capsys):
    a, b = tiny(tmp_path, "a"), tiny(tmp_path, "b", "100:90")
    sweep = tiny(tmp_path, "s", extra="sweep:\n  camera.preset: [front, side]\n")
    out = tmp_path / "batch"
    assert main(["render", str(a), str(tmp_path / "[bs].yaml"), "--out-dir", str(out), *RUN]) == 0
    index = json.loads((out / "index.json").read_text())
    names = [c["name"] for c in index["clips"]]
    assert names == ["a", "b", "s/camera.preset-front", "s/camera.preset-side"]
    assert all(c["status"] == "done" and c["frames"]["rendered"] == 4 for c in index["clips"])
    for c in index["clips"]:
        assert 1 <= c["frames"]["scene_builds"] <= 2  # one per worker process that rendered the clip
        for o in c["outputs"]:
            assert (out / o["path"]).stat().st_size == o["bytes"] > 0
        kinds = {Path(o["path"]).suffix for o in c["outputs"]}
        assert {".mp4", ".png", ".csv", ".amc", ".json"} <= kinds
    # the same frames as one config at a time
    for name, cfg, sets in (("a", a, []), ("s/camera.preset-side", sweep, ["--set", "camera.preset=side"])):
        alone = tmp_path / "alone" / name
        assert (
            main(
                [
                    "render",
                    str(cfg),
                    "--out-dir",
                    str(alone.parent),
                    "--set",
                    f"name={alone.name}",
                    *sets,
                    "--set",
                    "sweep={}",
                    *RUN,
                ]
            )
            == 0
        )
        assert frames_of(out / name) == frames_of(alone)
    capsys.readouterr()
    # again: every clip reused, nothing rendered
    assert main(["render", str(a), str(b), str(sweep), "--out-dir", str(out), *RUN]) == 0
    again = json.loads((out / "index.json").read_text())
    assert [c["status"] for c in again["clips"]] == ["reused"] * 4
    assert sum(c["frames"]["rendered"] for c in again["clips"]) == 0


def test_a_bad_config_fails_its_clip_not_the_batch(tmp_path, variant, capsys):
    good = tiny(tmp_path, "good")
    bad = tiny(tmp_path, "bad", "9999:80")
    broken = tmp_path / "broken.yaml"
    broken.write_text("render: {spp: -1}\n")
    out = tmp_path / "out"
    assert main(["render", str(good), str(bad), str(broken), "--out-dir", str(out), *RUN]) == 2
    err = capsys.readouterr().err
    assert "2 clip(s) failed: bad, " in err
    clips = {c["name"]: c for c in json.loads((out / "index.json").read_text())["clips"]}
    assert clips["good"]["status"] == "done" and (out / "good" / "good.mp4").is_file()
    assert clips["bad"]["status"] == "failed" and "bad.yaml:3: warp.keys[0]" in clips["bad"]["error"]
    assert any(c["status"] == "failed" and "broken.yaml:1: render.spp" in c["error"] for c in clips.values())
    # --fail-fast: the first bad config stops the command before anything renders
    fresh = tmp_path / "fresh"
    assert main(["render", str(good), str(broken), "--out-dir", str(fresh), "--fail-fast", *RUN]) == 2
    assert "broken.yaml:1: render.spp" in capsys.readouterr().err
    assert not (fresh / "good").exists()


def test_sweep_points_are_named_from_their_values_and_validated_first(tmp_path):
    sweep = {"warp.keys": [["160:150"], ["175:135"]], "camera.preset": ["front", "side"]}
    assert [point_name(p) for p in points(sweep, "product")] == [
        "warp.keys-160-150_camera.preset-front",
        "warp.keys-160-150_camera.preset-side",
        "warp.keys-175-135_camera.preset-front",
        "warp.keys-175-135_camera.preset-side",
    ]
    assert [point_name(p) for p in points(sweep, "zip")] == [
        "warp.keys-160-150_camera.preset-front",
        "warp.keys-175-135_camera.preset-side",
    ]
    assert len(point_name({"warp.keys": [f"{i}:{i}" for i in range(100)]})) <= 100
    cfg = tiny(tmp_path, "s", extra="sweep:\n  render.spp: [1, 2]\n  warp.curve: [linear, wobbly]\n")
    with pytest.raises(InputError, match=r"sweep point render.spp-1_warp.curve-wobbly: ") as err:
        expand(cfg)
    line = cfg.read_text().splitlines().index("  warp.curve: [linear, wobbly]") + 1
    assert err.value.line == line and err.value.key == "sweep.warp.curve"  # the sweep's line, not the point's
    cfg.write_text(
        TINY.format(name="z", key="110:80") + "sweep_mode: zip\nsweep:\n  render.spp: [1, 2]\n  frames.stop: [3]\n"
    )
    with pytest.raises(InputError, match="sweep_mode zip: expected lists of one length"):
        expand(cfg)
    cfg.write_text(TINY.format(name="n", key="110:80") + "sweep:\n  name: [a, b]\n")
    with pytest.raises(InputError, match="'name' cannot be swept"):
        expand(cfg)


def test_a_stopped_batch_leaves_no_process_and_resumes(tmp_path, variant):
    """SIGTERM in the middle of a batch of two clips: exit 143 with the resume line, no worker
    left, no unfinished file; the same command then completes both clips."""
    import signal
    import subprocess
    import sys
    import time

    from test_stopping import session_processes

    configs = [tiny(tmp_path, "a"), tiny(tmp_path, "b", "100:90")]
    for c in configs:
        c.write_text(c.read_text().replace("frames: {stop: 4}", "frames: {stop: 60}"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pipeline", "render", *map(str, configs), "--out-dir", str(out), *RUN]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while len(list(out.glob("a/frames/*.png"))) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "stopped by SIGTERM" in err and "run the same command again to resume" in err
    time.sleep(1)
    assert not session_processes(proc.pid)
    assert not list(out.rglob(".partial-*"))
    assert subprocess.run(cmd, capture_output=True, text=True, timeout=300).returncode == 0
    index = json.loads((out / "index.json").read_text())
    assert [c["status"] for c in index["clips"]] == ["done", "done"]
    assert all(len(frames_of(out / n)) == 60 for n in ("a", "b"))


def test_points_whose_names_coincide_get_names_of_their_own(tmp_path):
    """``-30`` and ``30`` both read ``camera.azimuth-30``: refused before, now each is tagged."""
    from pipeline.config.sweep import point_names

    cfg = tiny(tmp_path, "s", extra="sweep:\n  camera.azimuth: [-30, 30, 45]\n")
    names = [c.loaded.name for c in expand(cfg)]
    assert len(set(names)) == 3 and names[2] == "camera.azimuth-45"
    assert all(n.startswith("camera.azimuth-30-") for n in names[:2])
    assert point_names([{"a": 1}, {"a": 2}]) == ["a-1", "a-2"]  # names that differ are kept as they were


def test_a_zip_sweep_counts_its_points_as_zipped(tmp_path):
    seeds, spps = list(range(100)), list(range(1, 101))
    cfg = tiny(tmp_path, "s", extra=f"sweep_mode: zip\nsweep:\n  render.seed: {seeds}\n  render.spp: {spps}\n")
    assert len(expand(cfg)) == 100  # not "10000 points"
    big = tiny(tmp_path, "b", extra=f"sweep:\n  render.seed: {list(range(40))}\n  render.spp: {list(range(1, 41))}\n")
    with pytest.raises(InputError, match=r"1600 points \(product\): expected at most 1000"):
        expand(big)


def test_a_sweep_reads_its_file_once_and_its_take_once(tmp_path, monkeypatch):
    """Each point re-read and re-parsed the whole config (601 reads for 200 points, 32 s) and
    planned poses and plates; now the file is read once and the take is read once."""
    from pipeline.config import load
    from pipeline.jobs import inputs
    from pipeline.jobs.plan import check_config

    reads, parses = [], []
    real_read, real_parse = load.read_yaml, inputs.read_amc
    monkeypatch.setattr(load, "read_yaml", lambda p: reads.append(p) or real_read(p))
    monkeypatch.setattr(inputs, "read_amc", lambda *a, **k: parses.append(a) or real_parse(*a, **k))
    inputs._read_amc.cache_clear()
    cfg = tiny(tmp_path, "s", extra=f"sweep:\n  render.seed: {list(range(200))}\n")
    clips = expand(cfg)
    assert len(clips) == 200 and len(reads) == 1
    for c in clips:
        check_config(c.loaded)
    assert len(parses) == 1


def test_validate_names_the_point_and_the_sweeps_line_for_an_error_found_against_the_motion(tmp_path, capsys):
    cfg = tiny(tmp_path, "s", extra="sweep:\n  warp.keys: [['110:80'], ['500:80']]\n")
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    line = cfg.read_text().splitlines().index("  warp.keys: [['110:80'], ['500:80']]") + 1
    assert f"s.yaml:{line}:" in err and "sweep point warp.keys-500-80" in err


def test_validate_takes_patterns_and_reports_every_bad_config(tmp_path, capsys):
    tiny(tmp_path, "a")
    tiny(tmp_path, "b", key="900:10")
    tiny(tmp_path, "c", key="950:10")
    assert main(["validate", str(tmp_path / "*.yaml")]) == 2
    out, err = capsys.readouterr()
    assert "ok: " in out and "a.yaml" in out
    assert "b.yaml" in err and "c.yaml" in err and "2 of 3 configs have errors" in err
