"""Stopping a render from outside: SIGTERM (a CI time-out, Kubernetes, systemd) or SIGKILL of the
main process, at start-up, in the middle and while it finishes. No process of the run may be left
behind, and the same command then resumes to the frames an uninterrupted run makes."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.outputs.video import probe_video

pytestmark = [
    pytest.mark.render,
    pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="finds a run's processes in /proc"),
]

FRAMES = 24
# big enough frames that finishing (the MP4's end at a slow preset, the GIF) takes a moment to hit
CONFIG = f"""
name: stop
warp: {{keys: ["110:80"], curve: smooth, fps: 30}}
render: {{resolution: [320, 180], spp: 1}}
frames: {{stop: {FRAMES}}}
outputs:
  video: {{preset: slow}}
  gif: {{width: 320}}
  contact_sheet: {{columns: 4, width: 200}}
  onion_skin: {{enabled: false}}
  figure_formats: [png]
"""


def _render(cfg: Path, out: Path, **popen) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipeline",
            "-v",
            "render",
            str(cfg),
            "--out-dir",
            str(out),
            "--workers",
            "2",
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        **popen,
    )


def _frames(out: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (out / "stop" / "frames").glob("frame_*.png")}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The config and the frames of an uninterrupted run."""
    folder = tmp_path_factory.mktemp("stop")
    cfg = folder / "stop.yaml"
    cfg.write_text(CONFIG)
    proc = _render(cfg, folder / "ref")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return cfg, _frames(folder / "ref")


def session_processes(sid: int) -> list[int]:
    """Processes of session ``sid`` that still run (zombies are dead; only their reaping is left)."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # it ended while we looked
            continue
        if fields[0] != "Z" and int(fields[3]) == sid:
            alive.append(int(stat.parent.name))
    return alive


def _wait_until(what, timeout: float = 120.0, step: float = 0.002):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        got = what()
        if got:
            return got
        time.sleep(step)
    raise AssertionError(f"timed out waiting for {what.__doc__}")


def _stop_at(moment: str, proc: subprocess.Popen, out: Path) -> None:
    """Hold the run's whole process group (SIGSTOP) at ``moment``, so that it cannot move on
    before the test acts."""
    frames = out / "stop" / "frames"
    if moment == "start-up":

        def starting():
            """the log line said before the workers start"""
            line = proc.stderr.readline()
            assert line or proc.poll() is None, "the run ended before it started its workers"
            return "to render with 2 worker(s)" in line

        _wait_until(starting, step=0)
    else:
        want = 3 if moment == "mid-run" else FRAMES

        def rendered():
            """the frames"""
            return len(list(frames.glob("frame_*.png"))) >= want

        _wait_until(rendered)
    os.killpg(proc.pid, signal.SIGSTOP)
    assert not (out / "stop" / "manifest.json").exists(), "the run finished before the test could stop it"


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "sigterm"])
@pytest.mark.parametrize("moment", ["start-up", "mid-run", "finishing"])
def test_a_stopped_run_leaves_no_process_and_resumes_to_the_same_frames(tmp_path, variant, reference, moment, signum):
    cfg, want = reference
    out = tmp_path / "out"
    proc = _render(cfg, out)
    try:
        _stop_at(moment, proc, out)
        os.kill(proc.pid, signum)  # the main process only, as a service manager or a time-out does
        os.killpg(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=60)
        deadline = time.monotonic() + 3.0
        while session_processes(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not session_processes(proc.pid), "processes of the run left behind after 3 s"
    finally:
        for pid in session_processes(proc.pid):
            os.kill(pid, signal.SIGKILL)
    if signum == signal.SIGTERM:
        assert proc.returncode == 143, err
        assert "stopped by SIGTERM" in err and "Traceback" not in err
        if moment != "start-up":
            assert "run the same command again to resume" in err
    else:
        assert proc.returncode == -signal.SIGKILL
    if signum == signal.SIGTERM:  # handled: nothing half-written is left
        assert not list(out.rglob(".partial-*"))
    assert not (out / "stop" / "manifest.json").exists()
    again = _render(cfg, out)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert _frames(out) == want
    assert probe_video(out / "stop" / "stop.mp4")["frames"] == FRAMES
    assert not list(out.rglob(".partial-*"))
