"""What decides a render's exact pixels, so that a check can say why bytes differ, and the
library versions a run's files record.

Mitsuba's llvm variant compiles its kernels for the CPU it runs on: another CPU model or
instruction set (AVX2 against AVX-512), another libLLVM or another Mitsuba/Dr.Jit makes other
machine code, and the same seeded render then differs by a level or two in a few pixels. Exact
pixels are only reproducible where all of these agree; elsewhere goldens are compared with
thresholds (:mod:`pipeline.checks.compare`), which is what every check does anyway.
"""

from __future__ import annotations

import functools
import platform
import re
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

PACKAGES = (
    "mocap-pipeline",
    "mitsuba",
    "drjit",
    "numpy",
    "scipy",
    "OpenImageIO",
    "av",
    "Pillow",
    "matplotlib",
    "pydantic",
    "ruamel.yaml",
    "click",
    "rich",
    "mitsuba-oidn",
    "isal",
)

# the instruction-set extensions LLVM's code generation chooses from
_ISA = re.compile(r"^(sse\d?\w*|ssse3|avx\w*|fma\w*|f16c|bmi\d|amx\w*|neon|sve\w*|asimd\w*)$")


def package_versions() -> dict[str, str]:
    """Python's version and every installed library's that the run's files depend on."""
    return dict(_versions())


@functools.cache
def _versions() -> tuple[tuple[str, str], ...]:
    """Read once per process: importlib.metadata parses every package's METADATA file each time."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            pass
    return tuple(out.items())


def cpu() -> tuple[str, list[str]]:
    """This CPU's model name and its SIMD extensions (from ``/proc/cpuinfo`` on Linux; the
    extensions are empty where it is not there)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or platform.machine(), []
    model = re.search(r"^(?:model name|Model|Hardware)\s*:\s*(.+)$", text, re.M)
    flags = re.search(r"^(?:flags|Features)\s*:\s*(.+)$", text, re.M)
    isa = sorted({f for f in (flags.group(1).split() if flags else []) if _ISA.match(f)})
    return (model.group(1).strip() if model else platform.machine()), isa


def pixel_identity(variant: str, llvm_version: int | None, versions: dict[str, str]) -> dict:
    """Everything that decides exact pixels for renders with ``variant`` (``versions``: the
    installed packages, :func:`pipeline.outputs.manifest.package_versions`)."""
    model, isa = cpu()
    return {
        "cpu": model,
        "isa": isa,
        "machine": platform.machine(),
        "variant": variant,
        "libllvm": llvm_version if variant.startswith("llvm") else None,
        "mitsuba": versions.get("mitsuba"),
        "drjit": versions.get("drjit"),
    }


def differences(made: dict | None, here: dict) -> list[str]:
    """How the machine that made some renders (``made``, from :func:`pixel_identity`) differs
    from this one, in words; empty when exact pixels are to be expected."""
    if not made:
        return ["the goldens do not say where they were made"]
    out = []
    for key, what in (
        ("variant", "variant"),
        ("mitsuba", "Mitsuba"),
        ("drjit", "Dr.Jit"),
        ("libllvm", "libLLVM"),
        ("machine", "architecture"),
        ("cpu", "CPU"),
    ):
        if made.get(key) != here.get(key):
            out.append(f"{what} {made.get(key)} there, {here.get(key)} here")
    if made.get("isa") != here.get("isa"):
        only_there = sorted(set(made.get("isa") or []) - set(here.get("isa")))
        only_here = sorted(set(here.get("isa")) - set(made.get("isa") or []))
        out.append(
            "instruction sets differ ("
            + "; ".join(
                part
                for part in (
                    only_there and "only there: " + " ".join(only_there),
                    only_here and "only here: " + " ".join(only_here),
                )
                if part
            )
            + ")"
        )
    return out
