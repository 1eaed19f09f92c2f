"""Choosing Mitsuba's CPU variant: ``llvm_ad_rgb`` when a working libLLVM >= 16 is found, else
``scalar_rgb`` (several times slower, needs nothing).

Debian 12's own LLVM 15 aborts the llvm variant on its first render ("Cannot select ...
fminimum") and LLVM 14 is refused, so a candidate is only used after a tiny render succeeds in
a separate process; an abort there cannot take this process down. Candidates: the user's
``DRJIT_LIBLLVM_PATH``, then libLLVM.so.N found in the system library folders, newest first
(the set-up installs Debian's ``libllvm19``). A probe's answer is kept on disk under the
library's identity (:func:`probe_llvm`), so only the first command on a machine pays for it. The
choice, and why, is logged and recorded in every run's manifest.

The variant is global to a process: the CLI (or a test fixture) calls :func:`select_variant`
once, before any scene is built.
"""

from __future__ import annotations

import functools
import glob
import json
import logging
import os
import re
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from pipeline import atomic
from pipeline.errors import InputError
from pipeline.machine import package_versions

log = logging.getLogger(__name__)

VARIANTS = ("auto", "llvm_ad_rgb", "scalar_rgb")
MIN_LLVM = 16
_SEARCH = (
    "/usr/lib/*-linux-gnu/libLLVM.so.*",
    "/usr/lib/*-linux-gnu/libLLVM-*.so*",
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/lib64/libLLVM*.so*",
    "/usr/local/lib/libLLVM*.so*",
    "/opt/homebrew/opt/llvm/lib/libLLVM.dylib",
    "/usr/local/opt/llvm/lib/libLLVM.dylib",
)
_PROBE = """
import numpy as np, mitsuba as mi
mi.set_variant("llvm_ad_rgb")
scene = mi.load_dict({"type": "scene", "integrator": {"type": "direct"}, "e": {"type": "constant"},
    "s": {"type": "sphere"},
    "sensor": {"type": "perspective", "to_world": mi.ScalarTransform4f().look_at([0, 0, 4], [0, 0, 0], [0, 1, 0]),
               "film": {"type": "hdrfilm", "width": 8, "height": 8}}})
img = np.array(mi.render(scene, spp=2))
assert np.isfinite(img).all() and img.mean() > 0
print("ok")
"""


@dataclass(frozen=True)
class VariantChoice:
    """Which variant runs, with which libLLVM, and why."""

    variant: str
    llvm_path: str | None
    llvm_version: int | None
    reason: str

    def as_dict(self) -> dict:
        return asdict(self)


def _version(path: str) -> int | None:
    m = re.search(r"libLLVM[.-](?:so\.)?(\d+)", Path(path).name) or re.search(r"llvm-(\d+)", path)
    return int(m.group(1)) if m else None


def llvm_candidates() -> list[str]:
    """libLLVM files of version >= 16, newest first (duplicates by real path dropped)."""
    seen, out = set(), []
    for pattern in _SEARCH:
        for p in glob.glob(pattern):
            real = os.path.realpath(p)
            v = _version(p) or _version(real)
            if real in seen or v is None or v < MIN_LLVM or not os.path.isfile(real):
                continue
            seen.add(real)
            out.append(p)
    return sorted(out, key=lambda p: -(_version(p) or 0))


def cache_dir() -> Path:
    """Where probe results are kept: ``$MOCAP_CACHE_DIR``, else ``$XDG_CACHE_HOME/mocap-pipeline``,
    else ``~/.cache/mocap-pipeline``."""
    if os.environ.get("MOCAP_CACHE_DIR"):
        return Path(os.environ["MOCAP_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mocap-pipeline"


def _probe_key(path: str) -> str:
    """What decides a probe's outcome: the library file (real path, size, mtime), the Mitsuba and
    Dr.Jit builds and this Python."""

    real = os.path.realpath(path)
    st = os.stat(real)
    v = package_versions()
    return f"{real}|{st.st_size}|{st.st_mtime_ns}|mitsuba {v.get('mitsuba')} drjit {v.get('drjit')}|{sys.executable}"


@functools.lru_cache(maxsize=None)
def probe_llvm(path: str, timeout: float = 120.0) -> tuple[bool, str]:
    """Whether Mitsuba's llvm variant renders with this libLLVM (tested in a child process).

    The answer is kept in :func:`cache_dir` under the library's identity (see :func:`_probe_key`),
    so later commands skip the child process; a new libLLVM, Mitsuba or Python probes again. Time-outs
    are not kept.
    """

    store = cache_dir() / "llvm-probe.json"
    try:
        key = _probe_key(path)
    except OSError as exc:
        return False, f"cannot read it: {exc.strerror}"
    try:
        known = json.loads(store.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        known = {}
    if isinstance(known, dict) and isinstance(known.get(key), list) and len(known[key]) == 2:
        return bool(known[key][0]), str(known[key][1])
    env = dict(os.environ, DRJIT_LIBLLVM_PATH=path)
    try:
        r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, f"probe timed out after {timeout:.0f} s"
    if r.returncode == 0 and r.stdout.strip().endswith("ok"):
        answer = (True, "probe render succeeded")
    else:
        answer = (False, (r.stderr.strip().splitlines() or [f"exit status {r.returncode}"])[-1][:200])
    known = known if isinstance(known, dict) else {}
    known[key] = list(answer)
    try:
        atomic.write_text(store, json.dumps(known, indent=1))
    except OSError as exc:  # a read-only home only costs the next command another probe
        log.debug("could not keep the probe result in %s: %s", store, exc)
    return answer


def choose_variant(requested: str = "auto") -> VariantChoice:
    """Decide the variant without setting it (see the module docstring)."""
    if requested not in VARIANTS:
        raise InputError(f"expected a Mitsuba variant auto, llvm_ad_rgb or scalar_rgb, got {requested!r}")
    if requested == "scalar_rgb":
        return VariantChoice("scalar_rgb", None, None, "requested")
    user = os.environ.get("DRJIT_LIBLLVM_PATH")
    candidates = ([user] if user else []) + [c for c in llvm_candidates() if c != user]
    failures = []
    for path in candidates:
        ok, why = probe_llvm(path)
        if ok:
            src = "DRJIT_LIBLLVM_PATH" if path == user else "found"
            return VariantChoice(
                "llvm_ad_rgb", path, _version(path) or _version(os.path.realpath(path)), f"{src} libLLVM works"
            )
        failures.append(f"{path}: {why}")
    reason = "no libLLVM >= 16 found" if not candidates else "no libLLVM worked (" + "; ".join(failures) + ")"
    if requested == "llvm_ad_rgb":
        raise InputError(
            f"the variant llvm_ad_rgb needs a working libLLVM >= {MIN_LLVM}: {reason}. "
            "On Debian: apt-get install libllvm19 (scripts/setup.sh does this as root)"
        )
    return VariantChoice("scalar_rgb", None, None, f"fallback: {reason}")


def select_variant(requested: str = "auto") -> VariantChoice:
    """Choose and set the variant for this process; returns the choice."""
    choice = choose_variant(requested)
    apply_variant(choice)
    return choice


def apply_variant(choice: VariantChoice) -> None:
    """Set a variant chosen before (e.g. by a parent process)."""
    if choice.llvm_path:
        os.environ["DRJIT_LIBLLVM_PATH"] = choice.llvm_path
    import mitsuba as mi  # Mitsuba loads only once the variant is decided

    if mi.variant() != choice.variant:
        mi.set_variant(choice.variant)
    log.info(
        "Mitsuba variant %s (%s%s)", choice.variant, choice.reason, f", {choice.llvm_path}" if choice.llvm_path else ""
    )
