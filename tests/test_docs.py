"""The README and docs/ tell the truth: the config reference is the models', the pictures exist,
the commands listed exist, the links lead somewhere, and the configs they point to validate."""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.cli.app import cli
from pipeline.config.load import load_config
from pipeline.config.reference import END, START, markdown_reference

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
DOCS = {p.name: p.read_text(encoding="utf-8") for p in sorted((ROOT / "docs").glob("*.md"))}
REFERENCE = DOCS["configs.md"]


def test_config_reference_is_generated_from_the_models():
    block = REFERENCE[REFERENCE.index(START) : REFERENCE.index(END) + len(END)]
    assert block + "\n" == markdown_reference(), "run: .venv/bin/python scripts/sync_docs.py"


def test_every_key_of_the_models_is_in_the_reference():
    from pipeline.config.models import Config

    def keys(model, prefix=""):
        for name, field in model.model_fields.items():
            yield prefix + name
            for arg in getattr(field.annotation, "__args__", None) or (field.annotation,):
                if isinstance(arg, type) and hasattr(arg, "model_fields"):
                    yield from keys(arg, f"{prefix}{name}.")

    ref = markdown_reference()
    missing = [k for k in keys(Config) if f"`{k}`" not in ref]
    assert not missing


def test_sync_script_rewrites_a_stale_reference(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import sync_docs
    finally:
        sys.path.pop(0)
    stale = REFERENCE.replace("| `render.spp` |", "| `render.samples` |")
    assert stale != REFERENCE
    assert sync_docs.synced(stale) == REFERENCE


@pytest.mark.parametrize("doc", ["README.md", *(f"docs/{name}" for name in DOCS)])
def test_pictures_and_links_exist_and_pictures_are_small(doc):
    text = (ROOT / doc).read_text(encoding="utf-8")
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)|<img src=\"([^\"]+)\"", text)
    for rel in (a or b for a, b in images):
        p = (ROOT / doc).parent / rel
        assert p.is_file(), rel
        assert p.stat().st_size < 600_000, f"{rel} is too big for a page"
    for rel in re.findall(r"\]\(((?!https?:)[^)#]+)(?:#[^)]*)?\)", text):
        assert ((ROOT / doc).parent / rel).exists(), f"{doc} links to {rel}, which is not there"


def test_the_readme_is_a_short_guide_with_pictures():
    assert len(README.encode()) <= 15 * 1024
    assert len(re.findall(r"!\[|<img ", README)) >= 4


def test_listed_commands_exist():
    listed = set(re.findall(r"^\| `mocap ([a-z-]+)", README, flags=re.M))
    assert listed == set(cli.list_commands(None))


@pytest.mark.parametrize("cfg", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_configs_validate(cfg, request, capsys):
    args = ["validate", str(cfg)]
    if "data:" in cfg.read_text():
        args += ["--data-root", str(request.getfixturevalue("mocap_dir"))]
    assert main(args) == 0, capsys.readouterr().err
    assert load_config(cfg).config.name == cfg.stem


@pytest.mark.render
def test_python_api_example_runs(tmp_path, monkeypatch, variant):
    """The README's Python API block, run as written (in a scratch folder holding a small
    ``my_walk.yaml``), with the shapes it claims."""
    section = README[README.index("## Python API") : README.index("## Documentation")]
    code = section[section.index("```python\n") + 10 : section.index("```", section.index("```python\n") + 10)]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my_walk.yaml").write_text(
        "render: {resolution: [64, 32], spp: 1}\nframes: {stop: 2}\noutputs: {gif: false, onion_skin: false}\n"
    )
    ns: dict = {}
    exec(compile(code, "README.md (Python API)", "exec"), ns)
    j = ns["skel"].n_bones
    assert ns["poses"].orientation.shape == (ns["motion"].n_frames, j, 4)
    assert ns["warped"].n_frames == ns["timemap"].n_output
    assert ns["result"].frames_total == 2 and ns["result"].manifest.is_file()
    import numpy as np

    rest = ns["mp"].forward_kinematics(ns["mp"].Motion.rest(ns["skel"]))
    w_last = rest.orientation[0, 1:, 3]  # bones under the root at rest: scalar part last, as the README says
    assert np.all(np.abs(w_last) > 0.5)


QUICK = [
    "--set",
    "frames.stop=2",
    "--set",
    "render.spp=1",
    "--set",
    "render.resolution=[64,32]",
    "--set",
    "outputs.gif=false",
    "--set",
    "outputs.onion_skin=false",
    "--workers",
    "1",
    "--no-progress",
]


def test_every_mocap_command_in_the_readme_runs(tmp_path, monkeypatch, request, variant, capsys):
    """The README's shell blocks, run as written from a scratch folder: its example files are
    the real clips they stand for, and renders are cut to two tiny frames."""
    mocap_dir = request.getfixturevalue("mocap_dir")
    files = {
        "02.asf": mocap_dir / "cmu_02/02.asf",
        "02_01.amc": mocap_dir / "cmu_02/02_01.amc",
        "walk.bvh": mocap_dir / "bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh",
        "../shared/mocap": mocap_dir,
        "configs/bvh_walk.yaml": ROOT / "configs/bvh_walk.yaml",
    }
    yaml_block = re.search(r"```yaml\n# my_walk\.yaml\n(.*?)```", README, flags=re.S).group(1)
    (tmp_path / "my_walk.yaml").write_text(yaml_block)
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```bash\n(.*?)```", README, flags=re.S)
    commands = [line.split("  #")[0].strip() for b in blocks for line in b.splitlines() if line.startswith("mocap ")]
    assert len(commands) >= 6
    for command in commands:
        args = [str(files.get(a, a)) for a in shlex.split(command)[1:]]
        if args[0] == "render":
            args += ["--out-dir", str(tmp_path / "out"), *QUICK]
        assert main(args) == 0, f"{command}: {capsys.readouterr().err}"
