"""Where a run's time went, from the timings its manifest records (``timings_s``).

The job records seconds only; these shares are how the benchmark reads them.
"""

from __future__ import annotations

import os

NAN = float("nan")


def outside_render_share(timings: dict[str, float], workers: int, with_updates: bool = False) -> float:
    """Share of the run's wall time not spent inside Mitsuba's render calls, per worker (with
    ``with_updates``, nor in its scene updates: the per-frame rebuild of the acceleration
    structure for the moved meshes)."""
    t = timings
    inside = t.get("mitsuba_render_s", 0.0) + (t.get("mitsuba_update_s", 0.0) if with_updates else 0.0)
    inside /= max(workers, 1)
    return max(0.0, 1.0 - inside / t["total_s"]) if t.get("total_s") else NAN


def cpu_split(timings: dict[str, float], cores: int | None = None) -> dict[str, float]:
    """The machine's CPU time during the run (``cores`` over the whole wall time), in shares
    that add up to 1:

    - ``render``: Mitsuba's render calls (the frames' and the background plates');
    - ``mitsuba_other``: Mitsuba's other work, its scene updates (the acceleration structure
      rebuilt for the moved meshes) and each worker's set-up (import, variant, scene build);
    - ``pipeline``: everything else the job's processes did (parse, FK, warp, capsule geometry,
      sRGB and labels, PNG, H.264 and GIF encoding, figures, files, Python itself), and the cores
      it left idle while it ran alone (before the workers start, after the last frame);
    - ``idle``: the cores idle the rest of the time (the last frames' imbalance, hand-overs).

    Counting CPU rather than wall time charges this process's encoders and plots even while they
    overlap the renders: they take the renders' cores.
    """
    t = timings
    cores = cores or os.cpu_count() or 1
    capacity = cores * t.get("total_s", 0.0)
    if not capacity:
        return dict.fromkeys(("render", "mitsuba_other", "pipeline", "idle"), NAN)
    render = t.get("mitsuba_render_cpu_s", 0.0) + t.get("plate_cpu_s", 0.0)
    other = t.get("mitsuba_update_cpu_s", 0.0) + t.get("worker_setup_cpu_s", 0.0)
    used = t.get("cpu_this_process_s", 0.0) + t.get("cpu_workers_s", 0.0)
    alone = (cores - 1) * (t.get("startup_s", 0.0) + t.get("finish_s", 0.0))
    pipeline = max(0.0, used - render - other) + alone
    idle = max(0.0, capacity - render - other - pipeline)
    total = render + other + pipeline + idle  # = capacity unless the CPU counts overshoot a little
    return {
        "render": render / total,
        "mitsuba_other": other / total,
        "pipeline": pipeline / total,
        "idle": idle / total,
    }
