"""The README tells the truth: its config reference is the models', its pictures exist, the
commands it lists exist, and the configs it points to validate."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.cli.app import cli
from pipeline.config.load import load_config
from pipeline.config.reference import END, START, markdown_reference

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_config_reference_is_generated_from_the_models():
    block = README[README.index(START): README.index(END) + len(END)]
    assert block + "\n" == markdown_reference(), "run: .venv/bin/python scripts/sync_readme.py"


def test_every_key_of_the_models_is_in_the_reference():
    from pipeline.config.models import Config

    def keys(model, prefix=""):
        for name, field in model.model_fields.items():
            yield prefix + name
            for arg in (getattr(field.annotation, "__args__", None) or (field.annotation,)):
                if isinstance(arg, type) and hasattr(arg, "model_fields"):
                    yield from keys(arg, f"{prefix}{name}.")

    ref = markdown_reference()
    missing = [k for k in keys(Config) if f"`{k}`" not in ref]
    assert not missing


def test_sync_script_rewrites_a_stale_reference(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import sync_readme
    finally:
        sys.path.pop(0)
    stale = README.replace("| `render.spp` |", "| `render.samples` |")
    assert stale != README
    assert sync_readme.synced(stale) == README


def test_pictures_exist_and_are_small():
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)|<img src=\"([^\"]+)\"", README)
    paths = [a or b for a, b in images]
    assert len(paths) >= 8
    for rel in paths:
        p = ROOT / rel
        assert p.is_file(), rel
        assert p.stat().st_size < 600_000, f"{rel} is too big for a README"


def test_listed_commands_exist():
    listed = set(re.findall(r"^\| `mocap ([a-z-]+)", README, flags=re.M))
    assert listed == set(cli.commands)


@pytest.mark.parametrize("cfg", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_configs_validate(cfg, request, capsys):
    args = ["validate", str(cfg)]
    if "data:" in cfg.read_text():
        args += ["--data-root", str(request.getfixturevalue("mocap_dir"))]
    assert main(args) == 0, capsys.readouterr().err
    assert load_config(cfg).config.name == cfg.stem


def test_python_api_example_runs(tmp_path, monkeypatch):
    """The README's Python API block, run as written (in a scratch folder), with the shapes it claims."""
    section = README[README.index("## Python API"):README.index("## Design")]
    code = section[section.index("```python\n") + 10: section.index("```", section.index("```python\n") + 10)]
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "README.md (Python API)", "exec"), ns)
    m, j = ns["timemap"].n_output, ns["skel"].n_bones
    assert ns["poses"].orientation.shape == (ns["motion"].n_frames, j, 4)
    assert ns["vertices"].shape == (m, ns["rig"].n_vertices, 3) and ns["vertices"].dtype.name == "float32"
    assert (tmp_path / "warped.amc").is_file()
    import numpy as np

    rest = ns["mp"].forward_kinematics(ns["mp"].Motion.rest(ns["skel"]))
    w_last = rest.orientation[0, 1:, 3]  # bones under the root at rest: scalar part last, as the README says
    assert np.all(np.abs(w_last) > 0.5)
