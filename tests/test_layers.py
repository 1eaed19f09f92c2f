"""The package's layers, as pyproject.toml's import-linter contract states them: each stage of
the pipeline imports only earlier stages (function-level imports count)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_stage_imports_only_earlier_stages():
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or shutil.which("lint-imports")
    assert lint, "import-linter is a dev dependency: scripts/setup.sh installs it"
    r = subprocess.run([lint, "--config", str(ROOT / "pyproject.toml")], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr
    assert "Contracts: 1 kept, 0 broken." in r.stdout


def test_every_function_of_the_jobs_layer_reads_at_a_glance():
    """The orchestration stays in small pieces: no function of pipeline/jobs over 40 lines."""
    import ast

    long = []
    for path in sorted((ROOT / "pipeline" / "jobs").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 40:
                long.append(f"{path.name}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)")
    assert not long
