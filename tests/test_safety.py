"""Bad input and hostile set-ups: nothing is written or deleted outside the output root, no
NaN passes an image check, every name goes through one check."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.names import check_name, from_stem

TINY = """
warp: {keys: ["110:80"], fps: 30}
render: {resolution: [32, 16], spp: 1}
frames: {stop: 2}
outputs: {gif: false, contact_sheet: false, onion_skin: false, warp_curve: false, joint_speed: false}
"""


def _config(folder: Path, name: str = "tiny.yaml", text: str = TINY) -> Path:
    cfg = folder / name
    cfg.write_text(text)
    return cfg


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("stem", ["..", ".", "...", "-", "__"])
def test_a_config_file_whose_name_is_no_folder_name_is_refused(stem):
    with pytest.raises(ValueError, match="makes no usable output name: set 'name:'"):
        from_stem(stem)


@pytest.mark.parametrize(
    "stem, name",
    [
        ("a\nb", "a_b"),
        ("my walk", "my_walk"),
        ("HW2 - Lee", "HW2_-_Lee"),
        ("punch_kick_course", "punch_kick_course"),
        (".hidden", "hidden"),
    ],
)
def test_a_config_file_name_is_made_into_one_folder_name(stem, name):
    assert from_stem(stem) == name == check_name(name)


@pytest.mark.parametrize("name", ["..", ".", "a/b", "../x", "a\nb", "", "-x", ".x", "x" * 101, "a\\b", "ä"])
def test_names_that_are_not_one_plain_folder_are_refused(name):
    with pytest.raises(ValueError, match="expected a name of letters"):
        check_name(name)


@pytest.mark.render
@pytest.mark.parametrize("filename", ["...yaml", "..yaml"])
def test_a_config_named_dots_writes_and_deletes_nothing_anywhere(tmp_path, capsys, variant, filename):
    """``...yaml`` (stem ``..``) rendered into the output root's parent and deleted a stranger's
    ``.partial-*`` file there; ``..yaml`` rendered into the output root itself."""
    work = tmp_path / "work"
    out = work / "out"
    out.mkdir(parents=True)
    for decoy in (work / ".partial-someone-else.png", out / ".partial-other-job.png", work / "manifest.json"):
        decoy.write_text("not ours")
    cfg = _config(work, filename)
    before = _tree(tmp_path)
    assert main(["render", str(cfg), "--out-dir", str(out), "--no-progress"]) == 2
    assert "makes no usable output name" in capsys.readouterr().err
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("how", ["name", "set"])
def test_a_dotted_name_in_the_config_or_on_the_command_line_is_refused(tmp_path, capsys, how):
    cfg = tmp_path / "ok.yaml"
    cfg.write_text(TINY + ("name: ../escape\n" if how == "name" else ""))
    sets = ["--set", "name=.."] if how == "set" else []
    assert main(["validate", str(cfg), *sets]) == 2
    err = capsys.readouterr().err
    assert "name: expected a name of letters" in err and ("(from --set)" in err) == (how == "set")


@pytest.mark.render
def test_a_run_folder_that_links_out_of_the_output_root_is_refused(tmp_path, capsys, variant):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / ".partial-keep.png").write_text("not ours")
    out = tmp_path / "out"
    out.mkdir()
    (out / "tiny").symlink_to(elsewhere, target_is_directory=True)
    cfg = _config(tmp_path)
    assert main(["render", str(cfg), "--out-dir", str(out), "--no-progress"]) == 2
    assert f"outside {out}" in capsys.readouterr().err
    assert _tree(elsewhere) == {".partial-keep.png": b"not ours"}


@pytest.mark.render
def test_a_run_cleans_up_only_its_own_folders(tmp_path, variant):
    """The start-up clean-up took every ``.partial-*`` file below the run's folder's parent."""
    out = tmp_path / "out"
    strangers = [
        out / ".partial-other-job.png",
        out / "other" / "frames" / ".partial-frame_00001-x.png",
        out / "tiny" / "mine" / ".partial-user-file.txt",
    ]
    ours = out / "tiny" / "frames" / ".partial-frame_00000-abc.png"
    for p in [*strangers, ours]:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("partial")
    cfg = _config(tmp_path)
    assert main(["-q", "render", str(cfg), "--out-dir", str(out), "--no-progress"]) == 0
    assert all(p.exists() for p in strangers) and not ours.exists()


@pytest.mark.render
def test_updating_goldens_of_a_dotted_config_touches_nothing(tmp_path, capsys, variant):
    gold = tmp_path / "gold"
    gold.mkdir()
    (tmp_path / "frame_00000.png").write_text("a user's file beside the golden root")
    cfg = _config(tmp_path, "...yaml")
    before = _tree(tmp_path)
    assert main(["check", str(cfg), "--golden", str(gold), "--update", "--report", str(tmp_path / "r")]) == 2
    assert _tree(tmp_path) == before


def _exr(path: Path, fill: float, hole=None) -> Path:
    from pipeline.outputs.images import write_exr

    img = np.full((6, 8, 3), 0.5, np.float32)
    if hole is not None:
        img[hole] = fill
    write_exr(path, img)
    return path


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
@pytest.mark.parametrize("side", ["reference", "candidate"])
def test_a_non_finite_pixel_in_either_image_fails_the_diff(tmp_path, capsys, bad, side):
    good = _exr(tmp_path / "good.exr", 0.5)
    broken = _exr(tmp_path / "broken.exr", float(bad), (slice(None), slice(None)) if bad == "nan" else (2, 3))
    ref, cand = (broken, good) if side == "reference" else (good, broken)
    report = tmp_path / "report"
    assert main(["diff", str(ref), str(cand), "--report", str(report)]) == 1
    out = capsys.readouterr().out
    assert f"of the {side} are not finite numbers (NaN or Inf)" in out and "0/1 images match" in out
    summary = json.loads((report / "summary.json").read_text(), parse_constant=_strict)
    n = summary["images"][0]["n_nonfinite"][side]
    assert summary["passed"] is False and n == (48 if bad == "nan" else 1)


def _strict(token: str):
    raise AssertionError(f"summary.json holds {token}, which JSON.parse cannot read")


def test_identical_images_are_reported_as_identical_in_strict_json(tmp_path, capsys):
    a = _exr(tmp_path / "a.exr", 0.5)
    report = tmp_path / "report"
    assert main(["diff", str(a), str(a), "--report", str(report)]) == 0
    entry = json.loads((report / "summary.json").read_text(), parse_constant=_strict)["images"][0]
    assert entry["identical"] is True and entry["psnr"] is None
    assert "identical" in (report / "index.html").read_text()


def test_the_summary_reads_in_a_javascript_json_parser(tmp_path):
    node = shutil.which("node")
    if node is None:
        pytest.skip("no node here")
    a, b = _exr(tmp_path / "a.exr", 0.5), _exr(tmp_path / "b.exr", float("nan"), (0, 0))
    main(["diff", str(a), str(b), "--report", str(tmp_path / "report")])
    r = subprocess.run(
        [
            node,
            "-e",
            "JSON.parse(require('fs').readFileSync(process.argv[1], 'utf8'))",
            str(tmp_path / "report" / "summary.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr


SLOW = TINY.replace("frames: {stop: 2}", "frames: {stop: 60}").replace("[32, 16], spp: 1", "[320, 180], spp: 4")


@pytest.mark.render
@pytest.mark.skipif(sys.platform == "win32", reason="runs are locked with flock")
def test_a_second_run_into_the_same_folder_stops_at_once_naming_the_first(tmp_path, variant):
    cfg = tmp_path / "busy.yaml"
    cfg.write_text(SLOW)
    out = tmp_path / "out"
    first = subprocess.Popen(
        [sys.executable, "-m", "pipeline", "render", str(cfg), "--out-dir", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        frames = out / "busy" / "frames"
        deadline = time.monotonic() + 120
        while not list(frames.glob("frame_*.png")) and time.monotonic() < deadline:
            time.sleep(0.02)
        os.killpg(first.pid, signal.SIGSTOP)  # held mid-run, lock and all, however fast this machine is
        second = subprocess.run(
            [sys.executable, "-m", "pipeline", "render", str(cfg), "--out-dir", str(out), "--no-progress"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert second.returncode == 3, second.stderr
        assert second.stderr.strip() == (
            f"error: {out / 'busy'}: another run (PID {first.pid}) is rendering into "
            "this folder: wait for it to finish, or choose another --out-dir or name"
        )
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # the lock goes with the process, however it ends
        first.wait()
    again = subprocess.run(
        [sys.executable, "-m", "pipeline", "-q", "render", str(cfg), "--out-dir", str(out), "--no-progress"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert again.returncode == 0, again.stderr


def _damage(png: Path, how: str) -> None:
    data = bytearray(png.read_bytes())
    if how == "truncated":
        png.write_bytes(bytes(data[: len(data) // 2]))
    else:  # one bit of the pixel data flipped
        at = data.index(b"IDAT") + 40
        data[at] ^= 0x10
        png.write_bytes(bytes(data))


@pytest.mark.render
def test_resume_renders_damaged_frames_again_and_keeps_whole_ones(tmp_path, capsys, variant):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(TINY.replace("frames: {stop: 2}", "frames: {stop: 6}"))
    out = tmp_path / "out"
    assert main(["-q", "render", str(cfg), "--out-dir", str(out), "--no-progress"]) == 0
    frames = out / "tiny" / "frames"
    want = {p.name: p.read_bytes() for p in frames.glob("*.png")}
    _damage(frames / "frame_00001.png", "truncated")
    _damage(frames / "frame_00004.png", "flipped")
    capsys.readouterr()
    assert main(["render", str(cfg), "--out-dir", str(out), "--no-progress"]) == 0
    assert "(2 rendered, 4 reused)" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in frames.glob("*.png")} == want


def test_a_png_is_whole_only_with_every_chunk_and_checksum():
    from pipeline.outputs.images import png_bytes
    from pipeline.outputs.integrity import png_is_whole

    data = png_bytes(np.full((4, 5, 3), 7, np.uint8), {"k": "v"})
    assert png_is_whole(data)
    assert not png_is_whole(data[:-1]) and not png_is_whole(data[:20]) and not png_is_whole(data + b"x")
    flipped = bytearray(data)
    flipped[data.index(b"IDAT") + 6] ^= 1
    assert not png_is_whole(bytes(flipped))


@pytest.mark.render
def test_a_run_with_another_config_first_removes_the_last_runs_video_and_manifest(tmp_path, variant):
    cfg = _config(tmp_path)
    out = tmp_path / "out"
    assert main(["-q", "render", str(cfg), "--out-dir", str(out), "--no-progress"]) == 0
    run = out / "tiny"
    assert (run / "manifest.json").is_file() and (run / "tiny.mp4").is_file()
    # another config whose run then fails: its predecessor's video and manifest must not stay behind
    (run / "frames" / "frame_00001.png").unlink()
    (run / "frames" / "frame_00001.png").mkdir()
    assert main(["-q", "render", str(cfg), "--out-dir", str(out), "--no-progress", "--set", "render.spp=2"]) == 3
    assert not (run / "manifest.json").exists() and not (run / "tiny.mp4").exists()


def test_an_empty_asf_is_no_skeleton(tmp_path, capsys):
    from pipeline.mocap.demo import demo_paths

    empty = tmp_path / "empty.asf"
    empty.write_bytes(b"")
    assert main(["export", str(empty), str(demo_paths()[1]), "-o", str(tmp_path / "j.csv")]) == 2
    assert (
        f"error: {empty}:1: expected an ASF skeleton with bones in a :bonedata section; the file is empty"
        in capsys.readouterr().err
    )


def test_warp_refuses_to_overwrite_its_own_input(tmp_path, capsys):
    from pipeline.mocap.demo import demo_paths

    asf, amc = demo_paths()
    mine = tmp_path / "A.amc"
    mine.write_bytes(amc.read_bytes())
    assert main(["warp", str(asf), str(mine), "--speed", "2", "-o", str(tmp_path / "." / "A.amc")]) == 2
    assert "is the same file as MOTION: expected another name" in capsys.readouterr().err
    assert mine.read_bytes() == amc.read_bytes()


def test_warp_checks_every_output_before_writing_any(tmp_path, capsys):
    from pipeline.mocap.demo import demo_paths

    asf, amc = demo_paths()
    assert (
        main(
            [
                "warp",
                str(asf),
                str(amc),
                "--speed",
                "2",
                "-o",
                str(tmp_path / "w2.amc"),
                "--map",
                str(tmp_path / "x.asf"),
            ]
        )
        == 2
    )
    assert "--map: expected a file ending in .csv or .json, got" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "text, line, key",
    [
        (
            "scene:\n  template: studio\n  overrides:\n    ground: {pattern: zigzag}\n",
            4,
            "scene.overrides.ground.pattern",
        ),
        ('warp:\n  keys:\n    - "100:90"\n    - "500:200"\n', 4, "warp.keys[1]"),
    ],
)
def test_errors_deep_in_a_config_name_their_own_line(tmp_path, capsys, text, line, key):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    assert main(["validate", str(cfg)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {cfg}:{line}: {key}: ")


def test_a_full_disk_names_the_file_that_could_not_be_written(tmp_path, monkeypatch):
    """A file object's write fails with ENOSPC but no file name; the message must still say which
    file (seen on a 600 KB tmpfs: 'error: No space left on device.')."""
    import errno
    import pathlib

    from pipeline import atomic

    def full(self, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pathlib.Path, "write_bytes", full)
    target = tmp_path / "frames" / "frame_00008.png"
    with pytest.raises(OSError) as caught:
        atomic.write_bytes(target, b"data")
    assert caught.value.filename == str(target) and caught.value.strerror == "No space left on device"
    assert not list(target.parent.iterdir())
