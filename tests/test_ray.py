"""`--backend ray`: the same batch as Ray tasks on an in-process cluster of this machine.

The traps of Ray on these machines, each handled here: the cluster listens on loopback only
(checked with `ss`), it is started with ray.init and ended with ray.shutdown (never `ray stop`,
which kills every Ray process of the machine), its session files go to a temp dir of the test's
own, the package is found as installed (not through sys.path), and the fixture, not a signal,
shuts it down.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = (
    "0"  # read when Ray is imported: the one setting that binds to 127.0.0.1
)
ray = pytest.importorskip("ray")

from pipeline.cli import main  # noqa: E402
from pipeline.config.sweep import expand  # noqa: E402
from pipeline.jobs.batch import run_batch  # noqa: E402

CLIP = """name: {name}
warp: {{keys: ["{key}"], curve: smooth, fps: 30}}
render: {{resolution: [96, 48], spp: 1}}
frames: {{stop: {frames}}}
outputs: {{gif: false, onion_skin: {{poses: 3, resolution: [64, 32], spp: 1}}, contact_sheet: {{width: 200}}}}
"""


def _listening() -> set[str]:
    out = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True, check=True).stdout
    return {line.split()[3] for line in out.splitlines() if line.strip()}


@pytest.fixture(scope="module")
def cluster():
    before = _listening()
    temp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")  # short: Ray's socket paths must fit in 107 bytes
    os.environ["RAY_TMPDIR"] = temp
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)  # RAY_TMPDIR: its session folder
    try:
        yield {"new_ports": _listening() - before}
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)


def _clips(tmp_path: Path, frames: int) -> list[Path]:
    paths = []
    for name, key in (("a", "110:80"), ("b", "100:90")):
        p = tmp_path / f"{name}.yaml"
        p.write_text(CLIP.format(name=name, key=key, frames=frames))
        paths.append(p)
    return paths


def _frames(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("frames/*.png"))}


def assert_same_video(a: Path, b: Path) -> None:
    """Two encodings of the same frames: equal bytes, or (x264 is not bit-reproducible at these
    tiny sizes even on one thread: 96x48 differed in 4 of 10 runs, 1280x360 in none of 8) the
    same number of frames, each within 3 levels on average."""
    if a.read_bytes() == b.read_bytes():
        return
    import av
    import numpy as np

    def frames(p):
        with av.open(str(p)) as c:
            return np.array([f.to_ndarray(format="rgb24") for f in c.decode(video=0)], dtype=np.int16)

    fa, fb = frames(a), frames(b)
    assert fa.shape == fb.shape
    assert np.abs(fa - fb).reshape(len(fa), -1).mean(axis=1).max() < 3.0


def test_the_cluster_listens_on_loopback_only(cluster):
    assert cluster["new_ports"], "ss saw no port of the cluster"
    outside = [a for a in cluster["new_ports"] if not a.startswith(("127.0.0.1:", "[::ffff:127.0.0.1]:", "[::1]:"))]
    assert not outside


def test_ray_renders_the_bytes_the_local_backend_renders(cluster, tmp_path, variant, capsys):
    configs = [str(p) for p in _clips(tmp_path, 24)]
    assert main(["render", *configs, "--out-dir", str(tmp_path / "ray"), "--backend", "ray", "--no-progress"]) == 0
    assert main(["render", *configs, "--out-dir", str(tmp_path / "local"), "--no-progress", "--workers", "2"]) == 0
    for name in ("a", "b"):
        ours, local = tmp_path / "ray" / name, tmp_path / "local" / name
        assert len(_frames(ours)) == 24 and _frames(ours) == _frames(local)
        assert_same_video(ours / f"{name}.mp4", local / f"{name}.mp4")
        assert (ours / "figures/onion_skin.png").read_bytes() == (local / "figures/onion_skin.png").read_bytes()
    import json

    index = json.loads((tmp_path / "ray" / "index.json").read_text())
    for c in index["clips"]:  # a scene per worker process and clip, never per frame
        assert c["status"] == "done" and 1 <= c["frames"]["scene_builds"] <= 2
    capsys.readouterr()
    assert main(["render", *configs, "--out-dir", str(tmp_path / "ray"), "--backend", "ray", "--no-progress"]) == 0
    assert "0 rendered, 24 reused" in capsys.readouterr().out


def _descends_from_us(pid: int) -> bool:
    """Whether ``pid`` is a process of this test's cluster (started by this process), not of
    another Ray on the machine."""
    while pid > 1:
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            return False
        if pid == os.getpid():
            return True
    return False


def _segment_workers() -> list[int]:
    """PIDs of this cluster's Ray workers rendering a segment now (Ray titles them by their task)."""
    out = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True).stdout
    pids = [int(line.split()[0]) for line in out.splitlines() if "ray::render_segment" in line]
    return [p for p in pids if _descends_from_us(p)]


def test_a_killed_ray_worker_costs_a_retry_not_the_batch(cluster, tmp_path, variant):
    clips = [c for p in _clips(tmp_path, 60) for c in expand(p)]
    out = tmp_path / "out"
    done: dict = {}
    batch = threading.Thread(
        target=lambda: done.update(result=run_batch(clips, out, show_progress=False, backend="ray", segment_frames=6))
    )
    batch.start()
    killed, deadline = None, time.monotonic() + 60
    while killed is None and time.monotonic() < deadline and batch.is_alive():
        pids = _segment_workers()
        if pids and len(list(out.glob("a/frames/*.png"))) >= 3:
            os.kill(pids[0], signal.SIGKILL)
            killed = pids[0]
        time.sleep(0.05)
    batch.join(timeout=180)
    assert killed is not None, "no segment was running to kill"
    result = done["result"]
    assert [c.status for c in result.clips] == ["done", "done"], [c.error for c in result.clips]
    local = tmp_path / "local"
    assert main(["render", *[str(p) for p in _clips(tmp_path, 60)], "--out-dir", str(local), "--no-progress"]) == 0
    for name in ("a", "b"):
        assert _frames(out / name) == _frames(local / name) and len(_frames(out / name)) == 60
    again = run_batch(clips, out, show_progress=False, backend="ray", segment_frames=6)
    assert [c.status for c in again.clips] == ["reused", "reused"]


def test_the_local_backend_never_imports_ray(tmp_path):
    configs = [str(p) for p in _clips(tmp_path, 2)]
    code = (
        "import sys\nfrom pipeline.cli import main\n"
        f"code = main(['-q', 'render', *{configs!r}, '--out-dir', {str(tmp_path / 'out')!r}, '--no-progress'])\n"
        "assert code == 0, code\nassert 'ray' not in sys.modules, 'ray was imported'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def _with_tmpdir(folder: str) -> list[int]:
    from pipeline.jobs.ray_reaper import cluster_pids

    return cluster_pids(folder)


def test_a_killed_driver_leaves_no_task_writing_and_no_cluster_behind(tmp_path, variant):
    """``kill -9`` of ``mocap render --backend ray`` during a 3-clip batch: 73 frames were on
    disk at the kill and 105 later, written by a worker whose driver was gone, and the cluster
    lived a minute more. Now the run's reaper ends the cluster and removes its session folder,
    every task checks the run's lock before it writes, and a rerun completes the batch."""
    configs = []
    for name, key in (("a", "110:80"), ("b", "100:90"), ("c", "120:70")):
        p = tmp_path / f"{name}.yaml"
        p.write_text(CLIP.format(name=name, key=key, frames=60))
        configs.append(str(p))
    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if k != "RAY_TMPDIR"}  # the module's cluster is not this one's
    cmd = [
        sys.executable,
        "-m",
        "pipeline",
        "render",
        *configs,
        "--out-dir",
        str(out),
        "--backend",
        "ray",
        "--segment-frames",
        "6",
        "--no-progress",
    ]
    driver = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 180
    while len(list(out.glob("*/frames/*.png"))) < 12 and time.monotonic() < deadline and driver.poll() is None:
        time.sleep(0.05)
    folders = [str(p) for p in Path("/tmp").glob(f"mocap-ray-{driver.pid}-*")]
    assert driver.poll() is None and len(folders) == 1, "the batch ended before it could be killed"
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait()
    time.sleep(1.0)  # a frame being renamed into place as the driver died may land
    at_kill = len(list(out.glob("*/frames/*.png")))
    deadline = time.monotonic() + 30
    while (_with_tmpdir(folders[0]) or Path(folders[0]).exists()) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _with_tmpdir(folders[0]), "processes of the killed run's cluster are still there"
    assert not Path(folders[0]).exists(), "its session folder is still there"
    time.sleep(3.0)
    assert len(list(out.glob("*/frames/*.png"))) == at_kill < 180  # nothing wrote after the driver died
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert len(list(out.glob("*/frames/*.png"))) == 180
    assert not list(Path("/tmp").glob(f"mocap-ray-{driver.pid}-*"))


def test_a_task_whose_run_no_longer_holds_the_lock_writes_nothing(tmp_path):
    """What stops a task of a dead driver on another machine, where no reaper reaches: the
    lock's holder and token, checked before each write."""
    from pipeline.jobs.lock import DriverGone, run_lock

    with run_lock(tmp_path) as fence:
        fence.check()  # held by this run
    with pytest.raises(DriverGone, match="nobody holds"):
        fence.check()
    with run_lock(tmp_path) as newer:
        with pytest.raises(DriverGone, match="another run holds"):
            fence.check()
        newer.check()
