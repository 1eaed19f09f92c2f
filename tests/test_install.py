"""The package as a user installs it: a wheel in a fresh virtual environment, outside the checkout,
renders the built-in demo from an empty folder; and the command exits as a Python program should."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_listed_in_pyproject():
    """The list is explicit (mapped folders are not found by packages.find): a new subpackage
    left out of it would be missing from every wheel."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "pipeline").rglob("__init__.py")}
    assert listed == found | {"pipeline.scenes", "pipeline.configs"}


ATEXIT = """
import atexit, sys
atexit.register(print, "atexit ran")
sys.argv = ["mocap", "validate"]
from pipeline.cli import run
run()
"""


def test_the_command_exits_through_the_interpreter_so_atexit_hooks_run(tmp_path):
    r = subprocess.run([sys.executable, "-c", ATEXIT], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "atexit ran"


def test_coverage_run_of_the_command_records_its_lines(tmp_path):
    pytest.importorskip("coverage")
    r = subprocess.run(
        [sys.executable, "-m", "coverage", "run", "--source=pipeline", "-m", "pipeline", "validate"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    report = subprocess.run(
        [sys.executable, "-m", "coverage", "report", "--include=*/cli/app.py"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert report.returncode == 0 and "app.py" in report.stdout, report.stdout + report.stderr


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A fresh virtual environment with the wheel built from this checkout installed in it."""
    folder = tmp_path_factory.mktemp("wheel")
    # from a copy of the tracked files: pip builds in the source tree, and a build/ folder left
    # there by an older tree would put its modules into the wheel
    source = folder / "source"
    tracked = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for rel in filter(None, tracked.decode().split("\0")):
        if (ROOT / rel).is_file():
            (source / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, source / rel)
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(folder / "dist"), str(source)],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = (folder / "dist").glob("mocap_pipeline-*.whl")
    env_dir = folder / "venv"
    venv.create(env_dir, with_pip=True)
    pip = subprocess.run(
        [str(env_dir / "bin" / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check", str(wheel)],
        capture_output=True,
        text=True,
    )
    assert pip.returncode == 0, pip.stdout + pip.stderr
    return env_dir


def _clean_env() -> dict[str, str]:
    """This environment without anything that would lead the installed package back here."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MOCAP_DATA", "VIRTUAL_ENV")}


@pytest.mark.render
def test_the_installed_wheel_renders_the_demo_from_an_empty_folder(installed, tmp_path):
    where = subprocess.run(
        [str(installed / "bin" / "python"), "-c", "import pipeline; print(pipeline.__file__)"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=_clean_env(),
    )
    assert Path(where.stdout.strip()).is_relative_to(installed), where.stdout + where.stderr
    r = subprocess.run(
        [
            str(installed / "bin" / "mocap"),
            "-q",
            "render",
            "--out-dir",
            "out",
            "--no-progress",
            "--set",
            "render.resolution=[64,36]",
            "--set",
            "render.spp=1",
            "--set",
            "frames.stop=6",
            "--set",
            "outputs.onion_skin.enabled=false",
            "--set",
            "camera.preset=side",
            "--set",
            "scene.template=grid",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=_clean_env(),
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    from pipeline.outputs.video import probe_video

    assert probe_video(tmp_path / "out" / "demo" / "demo.mp4")["frames"] == 6
