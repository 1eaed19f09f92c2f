"""A start that is fast: ``mocap --help`` and each command's ``--help`` import no stage, and the
pytest plugin imports nothing of the pipeline until a test uses ``golden`` (docs/performance.md
has the times)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pipeline.cli.app import COMMANDS, cli

HEAVY = (
    "numpy",
    "pydantic",
    "ruamel.yaml",
    "matplotlib",
    "mitsuba",
    "drjit",
    "av",
    "OpenImageIO",
    "scipy",
    "PIL",
    "rich",
)


def loaded_after(code: str) -> list[str]:
    probe = f"import sys\n{code}\nprint('LOADED:', *(m for m in {HEAVY!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()[-1].split()[1:]


def test_the_programs_help_imports_no_command():
    assert (
        loaded_after("from pipeline.cli.app import cli\ntry:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass")
        == []
    )


@pytest.mark.parametrize("name", ["render", "validate", "render-frame", "schema", "diff", "check"])
def test_a_commands_help_imports_no_stage(name):
    assert (
        loaded_after(
            f"from pipeline.cli.app import cli\ntry:\n    cli.main([{name!r}, '--help'])\nexcept SystemExit:\n    pass"
        )
        == []
    )


def test_export_without_a_warp_loads_no_config_model(tmp_path):
    """The motion commands need numpy; the config's models (pydantic) only for warp flags."""
    from pipeline.mocap import demo_paths

    asf, amc = demo_paths()
    loaded = loaded_after(
        f"from pipeline.cli import main\nassert main(['-q', 'export', {str(asf)!r}, {str(amc)!r}, "
        f"'-o', {str(tmp_path / 'j.npz')!r}]) == 0"
    )
    assert "numpy" in loaded and "pydantic" not in loaded and "ruamel.yaml" not in loaded


def test_the_pytest_plugin_imports_nothing_of_the_pipeline_until_used():
    assert loaded_after("import pytest\nimport pipeline.checks.pytest_plugin") == []


def test_the_command_table_says_what_each_command_says_of_itself():
    for name, (_, _, short) in COMMANDS.items():
        command = cli.get_command(None, name)
        assert command.name == name and command.get_short_help_str(limit=1000) == short, name
