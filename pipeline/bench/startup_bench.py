"""How fast a command starts: whole processes, each against a plain Python process doing the
least the same job needs, timed in the same run (interleaved, medians)."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipeline.bench.timing import Result, median

HELP_TARGET = 1.5  # mocap --help, in python -c "import numpy" processes
EXPORT_TARGET = 0.6  # mocap export, in processes that parse the same AMC plainly and run FK

# A plain reading of the same file: the AMC line by line into numpy (bench/baselines.py, the parse
# baseline of the parse case), then FK; what a script written without this package's parser does.
PLAIN_EXPORT = """
import sys
import numpy as np
from pipeline.bench.baselines import parse_amc_per_line
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.asf import read_asf
from pathlib import Path
motion = parse_amc_per_line(Path(sys.argv[2]).read_bytes(), read_asf(sys.argv[1]))
poses = forward_kinematics(motion)
np.savez(sys.argv[3], end=poses.end)
"""


def _seconds(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True)
    if done.returncode:
        raise RuntimeError(f"{' '.join(cmd[:4])} ... failed: {done.stderr.decode(errors='replace')[-300:]}")
    return time.perf_counter() - t0


def _timed(commands: dict[str, list[str]], repeat: int) -> dict[str, float]:
    """The median wall seconds of each command, run in turn ``repeat`` times after one warm-up."""
    times: dict[str, list[float]] = {k: [] for k in commands}
    for k, cmd in commands.items():
        _seconds(cmd)
    for _ in range(repeat):
        for k, cmd in commands.items():
            times[k].append(_seconds(cmd))
    return {k: median(v) for k, v in times.items()}


def bench_startup(asf: Path, amc: Path, repeat: int = 5) -> list[Result]:
    py = sys.executable
    with tempfile.TemporaryDirectory(prefix="mocap-bench-") as tmp:
        t = _timed(
            {
                "numpy": [py, "-c", "import numpy"],
                "help": [py, "-m", "pipeline", "--help"],
                "pytest": [py, "-c", "import pytest"],
                "plugin": [py, "-c", "import pipeline.checks.pytest_plugin"],
                "export": [py, "-m", "pipeline", "-q", "export", str(asf), str(amc), "-o", f"{tmp}/a.npz"],
                "plain": [py, "-c", PLAIN_EXPORT, str(asf), str(amc), f"{tmp}/b.npz"],
            },
            max(repeat, 5),
        )
    help_ratio, plugin_ratio, export_ratio = t["help"] / t["numpy"], t["plugin"] / t["pytest"], t["export"] / t["plain"]
    return [
        Result(
            "startup",
            "mocap --help, whole process",
            t["help"],
            t["numpy"],
            "s",
            f"<= {HELP_TARGET:g}x numpy's",
            help_ratio <= HELP_TARGET,
            f"{help_ratio:.2f}x python -c 'import numpy' ({t['numpy']:.3f} s)",
        ),
        Result(
            "startup",
            "import pipeline.checks.pytest_plugin, whole process",
            t["plugin"],
            t["pytest"],
            "s",
            "pytest's own + 10 %",
            plugin_ratio <= 1.1,
            f"{plugin_ratio:.2f}x python -c 'import pytest' ({t['pytest']:.3f} s), which any pytest session pays "
            f"anyway; {t['plugin'] / t['numpy']:.2f}x numpy's import",
        ),
        Result(
            "startup",
            f"mocap export {Path(amc).name}, whole process",
            t["export"],
            t["plain"],
            "s",
            f"<= {EXPORT_TARGET:g}x the plain process",
            export_ratio <= EXPORT_TARGET,
            f"{export_ratio:.2f}x a process that parses the AMC line by line and runs FK ({t['plain']:.3f} s)",
        ),
    ]
