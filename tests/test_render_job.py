"""The render command end to end: outputs, manifest, resume after a kill, Ctrl-C, bad configs."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.outputs.video import probe_video

pytestmark = pytest.mark.render

TINY = """
name: tiny
warp: {keys: ["110:80"], curve: smooth, fps: 30}
render: {resolution: [48, 32], spp: 1}
frames: {stop: 8}
outputs:
  gif: {width: 64}
  contact_sheet: {columns: 4, width: 200}
  onion_skin: {poses: 3, resolution: [64, 32], spp: 1}
  figure_formats: [png, svg]
"""


def write_config(tmp_path: Path, text: str = TINY, name: str = "tiny.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline", *map(str, args)], capture_output=True, text=True)


def test_tiny_render_makes_every_output_and_an_honest_manifest(tmp_path, variant):
    cfg = write_config(tmp_path)
    out = tmp_path / "out"
    assert main(["-q", "render", str(cfg), "--out-dir", str(out), "--workers", "1", "--no-progress"]) == 0
    run = out / "tiny"
    frames = sorted((run / "frames").glob("frame_*.png"))
    assert [f.name for f in frames] == [f"frame_{j:05d}.png" for j in range(8)]
    video = probe_video(run / "tiny.mp4")
    assert video == {"frames": 8, "width": 48, "height": 32, "fps": 30.0, "codec": "h264", "pix_fmt": "yuv420p"}
    for rel in (
        "tiny.gif",
        "figures/contact_sheet.png",
        "figures/onion_skin.png",
        "figures/warp_curve.png",
        "figures/warp_curve.svg",
        "figures/joint_speed.png",
        "warp/timemap.csv",
        "warp/warped.amc",
    ):
        assert (run / rel).is_file() and (run / rel).stat().st_size > 0, rel
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["frames"]["count"] == 8 and manifest["frames"]["rendered"] == 8
    assert manifest["variant"]["variant"] == variant.variant
    assert manifest["config"]["render"]["spp"] == 1 and manifest["config_hash"]
    for entry in manifest["outputs"] + manifest["frames"]["files"]:
        assert sha(run / entry["path"]) == entry["sha256"], entry["path"]
    assert {"mitsuba", "drjit", "numpy", "OpenImageIO", "av"} <= set(manifest["versions"])
    assert not list(run.rglob(".partial-*"))
    # the GIF's memory estimate (dry run, warning) is what the GIF holds
    from PIL import Image

    from pipeline.config.load import load_config
    from pipeline.jobs.plan import make_plan
    from pipeline.jobs.sink import gif_frames_bytes, gif_palette_frames

    gif = Image.open(run / "tiny.gif")
    plan = make_plan(load_config(cfg))
    n, nbytes = gif_frames_bytes(plan)
    assert (gif.n_frames, nbytes) == (n, gif.size[0] * gif.size[1] * (n + 3 * gif_palette_frames(plan)))
    assert 1 <= gif_palette_frames(plan) < n


def test_a_second_run_reuses_frames_and_a_changed_config_rerenders(tmp_path, variant, capsys):
    cfg = write_config(tmp_path)
    out = tmp_path / "out"
    assert main(["render", str(cfg), "--out-dir", str(out), "--workers", "1", "--no-progress"]) == 0
    first = {p.name: sha(p) for p in (out / "tiny" / "frames").glob("*.png")}
    onion = out / "tiny" / "figures" / "onion_skin.png"
    onion_made = (onion.stat().st_mtime_ns, sha(onion))
    capsys.readouterr()
    assert main(["render", str(cfg), "--out-dir", str(out), "--workers", "1", "--no-progress"]) == 0
    assert "(0 rendered, 8 reused)" in capsys.readouterr().out
    assert (onion.stat().st_mtime_ns, sha(onion)) == onion_made  # the onion skin is reused too, not redrawn
    assert (
        main(
            [
                "render",
                str(cfg),
                "--out-dir",
                str(out),
                "--workers",
                "1",
                "--no-progress",
                "--set",
                "outputs.onion_skin.poses=4",
            ]
        )
        == 0
    )
    assert "(0 rendered, 8 reused)" in capsys.readouterr().out and sha(onion) != onion_made[1]  # its own setting
    four_poses = sha(onion)
    assert (
        main(
            [
                "render",
                str(cfg),
                "--out-dir",
                str(out),
                "--workers",
                "1",
                "--no-progress",
                "--set",
                "outputs.onion_skin.poses=4",
                "--set",
                "frames.stop=6",
            ]
        )
        == 0
    )
    assert "(0 rendered, 6 reused)" in capsys.readouterr().out and sha(onion) != four_poses  # the range it spans
    assert (
        main(["render", str(cfg), "--out-dir", str(out), "--workers", "1", "--no-progress", "--set", "render.seed=5"])
        == 0
    )
    assert "(8 rendered, 0 reused)" in capsys.readouterr().out
    assert {p.name: sha(p) for p in (out / "tiny" / "frames").glob("*.png")} != first


def test_two_workers_render_the_same_bytes(tmp_path, variant):
    cfg = write_config(tmp_path, TINY.replace("frames: {stop: 8}", "frames: {stop: 6}"))
    a, b = tmp_path / "a", tmp_path / "b"
    r1 = cli("-q", "render", cfg, "--out-dir", a, "--workers", "1", "--no-progress")
    r2 = cli("-q", "render", cfg, "--out-dir", b, "--workers", "2", "--no-progress")
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    fa = {p.name: sha(p) for p in (a / "tiny" / "frames").glob("*.png")}
    fb = {p.name: sha(p) for p in (b / "tiny" / "frames").glob("*.png")}
    assert len(fa) == 6 and fa == fb
    # where the time went, as the workers measured it: render + updates <= busy, shares consistent
    m = json.loads((b / "tiny" / "manifest.json").read_text())
    t = m["timings_s"]
    assert m["workers"] == 2
    # a CLI process has not loaded Mitsuba when its workers start: on Linux they are forked
    assert m["worker_start"] == ("fork" if sys.platform.startswith("linux") else "spawn")
    assert json.loads((a / "tiny" / "manifest.json").read_text())["worker_start"] == "none"
    assert 0 < t["mitsuba_render_s"] and 0 < t["mitsuba_update_s"] and 0 < t["worker_setup_s"]
    assert t["mitsuba_render_s"] + t["mitsuba_update_s"] <= t["worker_busy_s"] + 1e-3
    from pipeline.bench.accounting import cpu_split, outside_render_share

    assert 0 <= outside_render_share(t, 2, with_updates=True) <= outside_render_share(t, 2) <= 1
    # CPU time, measured in the workers around Mitsuba's calls and for whole processes here
    assert 0 < t["mitsuba_render_cpu_s"] and 0 < t["mitsuba_update_cpu_s"] and 0 < t["worker_setup_cpu_s"]
    assert t["cpu_workers_s"] >= t["mitsuba_render_cpu_s"] + t["mitsuba_update_cpu_s"] + t["worker_setup_cpu_s"]
    assert t["cpu_this_process_s"] > 0
    # ... shared out over every core of the run: the four parts add up to all of it
    for manifest in (m, json.loads((a / "tiny" / "manifest.json").read_text())):
        split = cpu_split(manifest["timings_s"])
        assert set(split) == {"render", "mitsuba_other", "pipeline", "idle"}
        assert all(v >= 0 for v in split.values()) and sum(split.values()) == pytest.approx(1, abs=1e-3)
        assert split["render"] > 0 and split["mitsuba_other"] > 0 and split["pipeline"] > 0


def test_workers_spawned_from_a_process_with_mitsuba_loaded_render_the_same_bytes(tmp_path, variant):
    """This test process has Dr.Jit running, which a fork would not carry: its workers are spawned
    (and get the plan pickled), and must make the frames a forked or in-process run makes."""
    from pipeline.config.load import load_config
    from pipeline.jobs import render_job

    cfg = write_config(tmp_path, TINY.replace("frames: {stop: 8}", "frames: {stop: 4}"))
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli("-q", "render", cfg, "--out-dir", a, "--workers", "2", "--no-progress").returncode == 0
    res = render_job.run(load_config(cfg), b, n_workers=2, show_progress=False)
    assert (res.workers, res.worker_start) == (2, "spawn")
    fa = {p.name: sha(p) for p in (a / "tiny" / "frames").glob("*.png")}
    fb = {p.name: sha(p) for p in (b / "tiny" / "frames").glob("*.png")}
    assert len(fa) == 4 and fa == fb


PESTERED = """
import signal
signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})  # a worker is born so, threads and all
import os, sys, threading, time
import numpy as np
from pipeline.config.load import load_config
from pipeline.jobs import pool, workers
from pipeline.jobs.plan import make_plan
from pipeline.rendering.variant import choose_variant

plan = make_plan(load_config(sys.argv[1]))
pool.deaf_to_stop_signals()  # as a worker of the pool is
workers.init(plan, choose_variant("auto"), 1, False)
reference = workers.work(2).image
done = threading.Event()

def ctrl_c():  # Ctrl-C at the terminal reaches the workers too
    while not done.is_set():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.002)

threading.Thread(target=ctrl_c).start()
again = workers.work(2).image
done.set()
print("same" if np.array_equal(reference, again) else "differs")
"""


def test_ctrl_c_never_cuts_a_workers_render_short(tmp_path, variant):
    """Mitsuba installs a SIGINT handler of its own while it renders, which cancels the render
    and returns what it has: a worker must keep Ctrl-C blocked (its render threads with it), or a
    partial frame could reach the disk as a finished one. The parent handles Ctrl-C."""
    cfg = write_config(tmp_path, TINY.replace("[48, 32]", "[320, 180]").replace("spp: 1}", "spp: 16}", 1))
    r = subprocess.run([sys.executable, "-c", PESTERED, str(cfg)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].endswith("same") and "winding down" not in r.stdout + r.stderr


def test_the_start_method_follows_what_this_process_has_loaded(monkeypatch):
    from pipeline.jobs.workers import start_method

    monkeypatch.setitem(sys.modules, "drjit", sys)  # any module: Dr.Jit is loaded
    assert start_method() == "spawn"
    monkeypatch.delitem(sys.modules, "drjit")
    monkeypatch.setattr(sys, "platform", "linux")
    assert start_method() == "fork"
    monkeypatch.setattr(sys, "platform", "darwin")
    assert start_method() == "spawn"


def test_the_end_to_end_benchmark_reads_a_real_run(variant):
    """``mocap bench --case e2e`` on a tiny override of the demo: it runs ``mocap render`` as a
    user does (forked workers on Linux) and reads the shares back from the manifest."""
    from pipeline.bench.render_bench import bench_e2e

    r = bench_e2e(
        variant.variant,
        runs=2,
        sets=("render.resolution=[64,36]", "render.spp=1", "frames.stop=4", "outputs.onion_skin.enabled=false"),
    )
    assert r.case == "e2e" and r.ours > 0 and isinstance(r.passed, bool)
    assert 0 <= r.extra["outside_mitsuba"] <= r.extra["outside"] <= 1
    assert r.passed == (r.extra["split"]["pipeline"] <= 0.10) and "pipeline's own stages" in r.note
    assert r.extra["command_s"] > r.ours and "median of 2 runs" in r.note
    assert ("forked" if sys.platform.startswith("linux") else "spawned") in r.note


def answers_ctrl_c() -> None:
    """For a test's child process: SIGINT as a terminal's program has it. Started from a
    background job of a shell (``pytest &``, a CI runner's script), this process and its children
    inherit SIGINT ignored, and Python then rightly leaves it so: a Ctrl-C test would see it ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@contextlib.contextmanager
def running_render(cfg: Path, out: Path, workers: str, *flags: str):
    """``mocap [flags] render`` in a process group of its own, killed if the test leaves it running."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipeline",
            *flags,
            "render",
            str(cfg),
            "--out-dir",
            str(out),
            "--workers",
            workers,
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=answers_ctrl_c,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _stop_after_frames(folder: Path, n: int, proc: subprocess.Popen, total: int, timeout: float = 120.0) -> int:
    """Wait until the run ``proc`` has written ``n`` frames, then stop its whole process group
    (SIGSTOP: the parent and its workers) so it cannot finish before the test acts (the tiny
    runs take about a second); returns the frames on disk. SIGCONT the group to go on."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if len(list(folder.glob("frame_*.png"))) >= n:
            os.killpg(proc.pid, signal.SIGSTOP)
            done = len(list(folder.glob("frame_*.png")))
            assert done < total, "the run finished before the test could stop it"
            return done
        if proc.poll() is not None:
            raise AssertionError(f"render ended early: {proc.stderr.read()}")
        time.sleep(0.02)
    raise AssertionError("no frames appeared")


RESUME = (
    TINY.replace("frames: {stop: 8}", "frames: {stop: 40}")
    .replace("[48, 32]", "[96, 64]")
    .replace("spp: 1}", "spp: 4}", 1)
)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_killed_render_resumes_to_identical_frames(tmp_path, variant, workers):
    cfg = write_config(tmp_path, RESUME)
    ref, out = tmp_path / "ref", tmp_path / "out"
    r = cli("-q", "render", cfg, "--out-dir", ref, "--workers", "1", "--no-progress")
    assert r.returncode == 0, r.stderr
    with running_render(cfg, out, workers, "-q") as proc:
        _stop_after_frames(out / "tiny" / "frames", 5, proc, 40)
        os.killpg(proc.pid, signal.SIGKILL)  # the machine dies: workers included
        proc.wait()
    partial = len(list((out / "tiny" / "frames").glob("frame_*.png")))  # renamed into place: complete
    assert 5 <= partial < 40
    assert not (out / "tiny" / "manifest.json").exists()
    r = cli("render", cfg, "--out-dir", out, "--workers", workers, "--no-progress")
    assert r.returncode == 0, r.stderr
    assert f"({40 - partial} rendered, {partial} reused)" in r.stdout
    a = {p.name: sha(p) for p in (ref / "tiny" / "frames").glob("*.png")}
    b = {p.name: sha(p) for p in (out / "tiny" / "frames").glob("*.png")}
    assert len(a) == 40 and a == b
    assert not list((out / "tiny").rglob(".partial-*"))
    assert probe_video(out / "tiny" / "tiny.mp4")["frames"] == 40


def _render_workers(pid: int) -> list[int]:
    """The render worker processes of the run ``pid``: its children (forked, or spawned), not a
    resource tracker."""
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(c) for c in (task / "children").read_text().split()]
    return [k for k in kids if b"resource_tracker" not in Path(f"/proc/{k}/cmdline").read_bytes()]


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc to find the worker processes")
def test_a_killed_worker_ends_the_run_with_a_clear_error_not_a_hang(tmp_path, variant):
    """The out-of-memory killer takes one worker: the run must stop, say so, and resume later."""
    cfg = write_config(tmp_path, RESUME)
    out = tmp_path / "out"
    with running_render(cfg, out, "2") as proc:
        _stop_after_frames(out / "tiny" / "frames", 3, proc, 40)
        workers = _render_workers(proc.pid)
        assert len(workers) == 2
        os.kill(workers[0], signal.SIGKILL)
        os.killpg(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=60)  # a hang fails here
    assert proc.returncode == 3, err
    assert "render worker process stopped unexpectedly (killed by signal 9" in err
    assert "run the same command again to resume" in err and "Traceback" not in err
    assert not list((out / "tiny").rglob(".partial-*"))
    assert not (out / "tiny" / "tiny.mp4").exists() and not (out / "tiny" / "manifest.json").exists()
    r = cli("-q", "render", cfg, "--out-dir", out, "--workers", "2", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert probe_video(out / "tiny" / "tiny.mp4")["frames"] == 40


def test_a_frame_that_cannot_be_written_stops_the_run_with_its_name(tmp_path, variant):
    """A full disk or a taken name: one clear line, exit status 3, nothing half-written."""
    cfg = write_config(tmp_path)
    out = tmp_path / "out"
    blocked = out / "tiny" / "frames" / "frame_00003.png"
    blocked.mkdir(parents=True)  # a folder where the frame must go
    r = cli("render", cfg, "--out-dir", out, "--workers", "1", "--no-progress")
    assert r.returncode == 3, r.stderr
    assert f"error: {blocked}: Is a directory" in r.stderr and "Traceback" not in r.stderr
    assert "frames are in" in r.stderr and "run the same command again to resume" in r.stderr
    assert not list((out / "tiny").rglob(".partial-*")) and not (out / "tiny" / "tiny.mp4").exists()
    blocked.rmdir()
    r = cli("-q", "render", cfg, "--out-dir", out, "--workers", "1", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert probe_video(out / "tiny" / "tiny.mp4")["frames"] == 8


def test_an_output_that_cannot_be_written_is_one_clear_line_with_its_name(tmp_path):
    """Every command: the path the user gave and why, exit status 3, no traceback, nothing left."""
    from pipeline.mocap.demo import demo_paths

    asf, amc = demo_paths()
    blocker = tmp_path / "notes.txt"
    blocker.write_text("a file where a folder is expected")
    for args, target in (
        (["export", asf, amc, "-o"], blocker / "joints.csv"),
        (["warp", asf, amc, "--speed", "2", "-o"], blocker / "fast.amc"),
    ):
        r = cli(*args, target)
        assert r.returncode == 3, r.stderr
        assert r.stderr.strip() == f"error: {target}: {blocker} is a file, not a folder" and "Traceback" not in r.stderr
    assert not list(tmp_path.rglob(".partial-*"))


def test_ctrl_c_stops_cleanly_and_says_how_to_resume(tmp_path, variant):
    cfg = write_config(tmp_path, RESUME)
    out = tmp_path / "out"
    with running_render(cfg, out, "2") as proc:
        _stop_after_frames(out / "tiny" / "frames", 3, proc, 40)
        os.killpg(proc.pid, signal.SIGINT)  # delivered when the group goes on
        os.killpg(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "run the same command again to resume" in err
    assert "Traceback" not in err and "\ninterrupted\n" not in err  # one message, not two
    assert not list((out / "tiny").rglob(".partial-*"))
    assert not (out / "tiny" / "tiny.mp4").exists()


def test_a_closed_output_pipe_stops_the_run_and_it_resumes(tmp_path, variant):
    """``mocap render 2>&1 | head -1``: the progress lines meet a closed pipe. The run stops
    (without hanging: it once did for minutes), keeps its frames, leaves nothing half-written and
    exits 141 (128 + SIGPIPE, as a shell reports it); the same command resumes it."""
    cfg = write_config(tmp_path, RESUME)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pipeline", "render", str(cfg), "--out-dir", str(out), "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        preexec_fn=answers_ctrl_c,
    )
    try:
        assert proc.stdout.readline().startswith("rendering tiny: ")  # as head -1 reads it, then goes
        proc.stdout.close()
        assert proc.wait(timeout=60) == 141  # a hang fails here
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    done = len(list((out / "tiny" / "frames").glob("frame_*.png")))
    assert 0 < done < 40 and not list((out / "tiny").rglob(".partial-*"))
    assert not (out / "tiny" / "manifest.json").exists()
    r = cli("render", cfg, "--out-dir", out, "--workers", "2", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert f"({40 - done} rendered, {done} reused)" in r.stdout


@pytest.mark.parametrize(
    "text, message",
    [
        ("render: {spp: 8, colour: red}\n", r"bad\.yaml:1: render\.colour: unknown key"),
        ("render:\n  spp: lots\n", r":2: render\.spp: Input should be a valid integer"),
        ("motion: {amc: missing.amc}\n", r":1: motion\.amc: file not found: .*missing\.amc"),
        ("warp: {keys: ['160:150', '100:200']}\n", r":1: warp\.keys\[0\]: warp key 160:150 after 100:200"),
        ("warp: {keys: ['16o:150']}\n", r":1: warp\.keys\[0\]: expected a warp key OLD:NEW"),
        ("frames: {start: 500}\n", r":1: frames\.start: frames\.start 500 is past the last output frame"),
        ("frames: {start: 10, stop: 5}\n", r"frames: expected stop > start"),
        ("render: {resolution: [641, 360]}\n", r"render\.resolution: expected an even width and height"),
        ("view: {colors: {original: blueish}}\n", r"view\.colors\.original: expected a colour"),
        ("camera: {preset: dolly}\n", r"camera\.preset: unknown camera preset 'dolly'"),
        ("scene: {template: moon}\n", r"unknown scene template 'moon'"),
        ("render: [1, 2]\n", r"render: Input should be a valid dictionary"),
    ],
)
def test_bad_configs_are_rejected_with_key_and_line_and_write_nothing(tmp_path, capsys, text, message):
    import re

    cfg = write_config(tmp_path, text, "bad.yaml")
    out = tmp_path / "out"
    assert main(["render", str(cfg), "--out-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert "Traceback" not in err
    assert not out.exists()
    assert main(["validate", str(cfg)]) == 2


def test_several_problems_are_listed_together(tmp_path, capsys):
    cfg = write_config(tmp_path, "render: {spp: 0, sampler: fancy}\nview: {layout: grid}\n", "bad.yaml")
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "3 problems" in err and "render.spp" in err and "render.sampler" in err and "view.layout" in err


def test_set_overrides_and_their_errors(tmp_path, capsys):
    assert main(["validate", "--set", "render.spp=64", "--set", "view.layout=overlay"]) == 0
    assert "overlay" in capsys.readouterr().out
    assert main(["validate", "--set", "render.spp=many"]) == 2
    err = capsys.readouterr().err
    assert "render.spp: Input should be a valid integer" in err and "(from --set)" in err
    assert main(["validate", "--set", "renderspp"]) == 2


def test_dry_run_prints_the_plan_and_writes_nothing(tmp_path, capsys, variant):
    out = tmp_path / "out"
    assert main(["render", "--dry-run", "--out-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "# resolved config" in text and "spp: 8" in text
    assert "frames:     76 selected, 0 already rendered, 76 to render" in text
    assert "estimate:   about " in text and "memory:     the GIF holds 38 frames, at most 14 MB" in text
    assert "background: a plate at 256 spp (a fixed camera" in text
    assert not out.exists()


def test_the_estimate_counts_the_windows_samples_when_plates_are_used():
    from pipeline.config.load import load_config
    from pipeline.jobs.plan import make_plan

    plates, full = (make_plan(load_config(None, [f"render.plate={m}"])) for m in ("auto", "off"))
    w, h = full.resolution
    assert full.estimate_seconds(1e6) == pytest.approx(76 * w * h * 8 / 1e6)
    windows = sum(int((win.sizes[:, 0] * win.sizes[:, 1]).sum()) for win in plates.job.plate.windows)
    assert plates.estimate_seconds(1e6) == pytest.approx(windows * 8 / 1e6)
    assert plates.estimate_seconds(1e6) < 0.5 * full.estimate_seconds(1e6)


def test_schema_is_json_schema_of_every_section(capsys):
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert set(schema["properties"]) == {
        "name",
        "motion",
        "warp",
        "view",
        "camera",
        "scene",
        "render",
        "frames",
        "outputs",
        "check",
        "sweep",
        "sweep_mode",
    }
    assert schema["additionalProperties"] is False


def test_data_root_resolves_data_paths(tmp_path, mocap_dir, capsys):
    cfg = write_config(tmp_path, "motion: {asf: 'data:cmu_02/02.asf', amc: 'data:cmu_02/02_01.amc'}\n", "real.yaml")
    assert main(["validate", str(cfg), "--data-root", str(mocap_dir)]) == 0
    assert main(["validate", str(cfg), "--data-root", str(tmp_path)]) == 2
    assert "file not found" in capsys.readouterr().err


def test_the_dtw_reference_files_are_part_of_the_render_key(tmp_path):
    """Changing the reference skeleton of an align_to warp must re-render, like the motion's own files."""
    import shutil

    from pipeline.config.load import load_config
    from pipeline.jobs.plan import make_plan
    from pipeline.mocap.demo import demo_paths

    asf, amc = demo_paths()
    ref_asf, ref_amc = tmp_path / "ref.asf", tmp_path / "ref.amc"
    shutil.copy(asf, ref_asf)
    shutil.copy(amc, ref_amc)
    sets = ["warp.keys=[]", f"warp.align_to={{amc: '{ref_amc}', asf: '{ref_asf}'}}", "warp.fps=30"]
    plan = make_plan(load_config(None, sets))
    assert {str(ref_asf), str(ref_amc)} <= set(plan.inputs)
    ref_asf.write_text(ref_asf.read_text() + "\n# edited\n")
    assert make_plan(load_config(None, sets)).render_key != plan.render_key


def test_a_stopped_writer_keeps_every_frame_that_finished(tmp_path):
    """Frames are saved as they arrive, not when their turn in the video comes: stopped while
    busy (Ctrl-C, a dead worker), the writer still writes the frames queued for saving, ahead of
    earlier ones included, and feeds the encoders nothing more."""
    import threading

    import numpy as np

    from pipeline.jobs.workers import RENDER_KEY_ATTR, FrameFiles
    from pipeline.jobs.writer import FrameWriter
    from pipeline.outputs.images import read_metadata

    class SlowSink:  # stands in for the MP4/GIF/sheet: the first frame keeps it busy
        def __init__(self):
            self.fed, self.entered, self.release = [], threading.Event(), threading.Event()

        def add(self, k, j, image):
            self.fed.append(j)
            self.entered.set()
            self.release.wait(10)

    files = FrameFiles(tmp_path / "frames", exr=False)
    files.folder.mkdir()
    sink = SlowSink()
    writer = FrameWriter(files, "the-key", sink)
    img = np.full((32, 48, 3), 128, np.uint8)
    writer.save(0, img, None)
    writer.feed(0, 0, img)
    assert sink.entered.wait(10)  # the writer is now busy inside the sink
    for j in (7, 3):  # rendered ahead of frames 1 and 2
        writer.save(j, img, None)
    writer.feed(1, 1, img)
    threading.Timer(0.3, sink.release.set).start()
    writer.abort()
    assert not writer.thread.is_alive()
    for j in (0, 7, 3):
        assert read_metadata(files.png(j), RENDER_KEY_ATTR) == "the-key"
    assert sink.fed == [0]  # nothing fed after the stop
    assert sorted(p.name for p in files.folder.iterdir()) == ["frame_00000.png", "frame_00003.png", "frame_00007.png"]


def test_a_gif_too_large_for_memory_is_warned_about(tmp_path, variant, monkeypatch, capsys):
    from pipeline.jobs import prepare

    monkeypatch.setattr(prepare, "GIF_MEMORY_WARNING", 1000)  # bytes: the tiny GIF's 2 frames exceed it
    cfg = write_config(tmp_path, TINY.replace("frames: {stop: 8}", "frames: {stop: 4}"))  # every 2nd in the GIF
    assert main(["render", str(cfg), "--out-dir", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "WARNING: the GIF keeps its 2 frames in memory until the end" in err and "outputs.gif: false" in err


def test_the_cpu_split_shares_out_every_core_of_the_run(monkeypatch):
    """Four parts that add up to cores x wall time: Mitsuba's renders, its other work, ours
    (with the cores left idle while this process runs alone at the start and the end), idle."""
    from pipeline.bench.accounting import cpu_split

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    t = {
        "total_s": 10.0,
        "startup_s": 0.1,
        "finish_s": 0.2,
        "mitsuba_render_cpu_s": 14.0,
        "mitsuba_update_cpu_s": 1.0,
        "worker_setup_cpu_s": 1.0,
        "cpu_this_process_s": 1.5,
        "cpu_workers_s": 17.0,
    }
    split = cpu_split(t)
    # 20 CPU-s: 14 render, 2 Mitsuba's other, 18.5 - 16 = 2.5 ours + 0.3 s alone on 1 spare core, 1.2 idle
    assert split == pytest.approx({"render": 0.70, "mitsuba_other": 0.10, "pipeline": 0.14, "idle": 0.06})
    assert all(v != v for v in cpu_split({}).values())  # no run, no shares: NaN


def test_the_dry_runs_estimate_comes_from_this_machine_measured_once(tmp_path, monkeypatch, variant):
    """The estimate divided by a throughput measured on the project's own machine; it is now
    measured here (in a child process) and kept under what decides it."""
    from pipeline.jobs import throughput

    monkeypatch.setenv("MOCAP_CACHE_DIR", str(tmp_path))
    rate = throughput.samples_per_second(variant)
    assert rate is not None and 1e5 < rate < 1e10  # samples a second: pixels x spp
    monkeypatch.setattr(throughput.subprocess, "run", None)  # a second measurement would fail here
    assert throughput.samples_per_second(variant) == rate
    assert json.loads((tmp_path / "throughput.json").read_text()) == {throughput._key(variant): rate}


def test_set_reaches_into_a_section_switched_off_with_false(tmp_path):
    """``onion_skin: false`` is the shorthand for ``{enabled: false}``; ``--set`` into it sets the key
    and leaves it off, where it said "'onion_skin' is not a section"."""
    from pipeline.config.load import load_config

    cfg = write_config(tmp_path, "outputs: {onion_skin: false}\n", "off.yaml")
    o = load_config(cfg, ["outputs.onion_skin.spp=2"]).config.outputs.onion_skin
    assert (o.enabled, o.spp) == (False, 2)
    o = load_config(cfg, ["outputs.onion_skin.enabled=true"]).config.outputs.onion_skin
    assert o.enabled


def test_a_faster_warp_shortens_a_single_clip_and_holds_in_side_by_side():
    """warp.speed 2: in single layout the clip ends with the warped motion; side by side, the
    warped figure holds its last pose (the counter says so) while the original plays on."""
    from pipeline.config.load import load_config
    from pipeline.jobs.plan import make_plan

    fast = ["warp.keys=[]", "warp.speed=2"]
    single = make_plan(load_config(None, [*fast, "view.layout=single", "view.show=warped"]))
    both = make_plan(load_config(None, fast))
    assert single.n_output == single.timemap.n_output < both.n_output == 76
    warped = both.scenes[1][0]
    assert not warped.held[: single.n_output].any() and warped.held[single.n_output :].all()
    assert warped.shown[-1] == warped.shown[single.n_output - 1] == 299  # the last input frame, held
    assert not both.scenes[0][0].held.any()


def test_a_one_frame_motion_renders_as_a_still(tmp_path, mocap_dir, variant, capsys):
    """IK.amc has one frame: a frame PNG and the figures that make sense, no MP4 or GIF, and
    the demo config's warp is not applied (it says so)."""
    out = tmp_path / "out"
    asf, amc = mocap_dir / "nycu_ca2024_lab2/skeleton.asf", mocap_dir / "nycu_ca2024_lab2/IK.amc"
    assert (
        main(
            [
                "render",
                "--skeleton",
                str(asf),
                "--motion",
                str(amc),
                "--set",
                "name=ik",
                "--set",
                "outputs.joint_speed.joint=null",
                "--set",
                "render.resolution=[96,48]",
                "--set",
                "render.spp=1",
                "--out-dir",
                str(out),
                "--workers",
                "1",
                "--no-progress",
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "one frame (a still); the warp is not applied" in err and "no MP4 or GIF" in err
    run = out / "ik"
    assert [p.name for p in (run / "frames").glob("*.png")] == ["frame_00000.png"]
    assert (run / "figures/contact_sheet.png").is_file() and not list(run.glob("*.mp4")) and not list(run.glob("*.gif"))
    assert json.loads((run / "manifest.json").read_text())["frames"]["count"] == 1
