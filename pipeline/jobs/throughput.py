"""How many samples a second this machine renders in full frames, for ``--dry-run``'s estimate.

Found on this machine, not assumed: a child process renders the built-in demo's first frame, small, a
few times, and the answer is kept in the same cache as the libLLVM probe under what decides it
(the CPU, its SIMD extensions, the variant, libLLVM, Mitsuba, Dr.Jit and the cores), so only
the first dry run on a machine pays for it (a few seconds). Taken while other work loads the
machine, the rate is low and so is every estimate after it: delete ``throughput.json`` in the
cache folder (``$MOCAP_CACHE_DIR``, else ``~/.cache/mocap-pipeline``) to measure again.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys

from pipeline import atomic
from pipeline.machine import package_versions, pixel_identity
from pipeline.rendering.variant import VariantChoice, cache_dir

log = logging.getLogger(__name__)

CALIBRATION = 2  # raise when CALIBRATE measures something else (2: full frames, plates off)

CALIBRATE = """
import json, sys, time
from pipeline.config.load import load_config
from pipeline.jobs.plan import make_plan
from pipeline.rendering.variant import VariantChoice, apply_variant
from pipeline.rendering.views import FrameRenderer
apply_variant(VariantChoice(**json.loads(sys.argv[1])))
plan = make_plan(load_config(None, ["render.resolution=[320,96]", "render.spp=8", "frames.stop=2", "render.plate=off"]))
renderer = FrameRenderer(plan.job, denoise=False)
renderer.render_panels(0, 0)  # compiles the kernels
best = min(renderer.render_panels(0, 0)[1].wall for _ in range(3))
print(320 * 96 * 8 / best)
"""


def _key(choice: VariantChoice) -> str:
    who = pixel_identity(choice.variant, choice.llvm_version, package_versions())
    return json.dumps({**who, "cores": os.cpu_count(), "calibration": CALIBRATION}, sort_keys=True)


def samples_per_second(choice: VariantChoice, timeout: float = 120.0) -> float | None:
    """Samples (pixels x spp) a second that ``choice`` renders on this machine, or None when
    the calibration cannot run (then the estimate is left out)."""
    store = cache_dir() / "throughput.json"
    key = _key(choice)
    try:
        known = json.loads(store.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        known = {}
    if isinstance(known, dict) and isinstance(known.get(key), (int, float)):
        return float(known[key])
    try:
        r = subprocess.run(
            [sys.executable, "-c", CALIBRATE, json.dumps(choice.as_dict())],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        rate = float(r.stdout.strip().splitlines()[-1]) if r.returncode == 0 else None
    except (subprocess.TimeoutExpired, ValueError, IndexError):
        rate = None
    if rate is None:
        log.warning("could not measure this machine's render speed; no estimate")
        return None
    known = known if isinstance(known, dict) else {}
    known[key] = rate
    try:
        atomic.write_text(store, json.dumps(known, indent=1))
    except OSError as exc:  # a read-only home only costs the next dry run another measurement
        log.debug("could not keep the throughput in %s: %s", store, exc)
    return rate
