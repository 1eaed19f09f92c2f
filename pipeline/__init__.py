"""Motion capture to rendered comparison clips.

The Python API (``docs/api.md``): the names below, each loaded on first use, so that importing
the package costs nothing until a name is used (the command line and the pytest plugin start
fast); importing it never imports Mitsuba::

    import pipeline as mp
    skel, motion = mp.load_motion("walk.bvh")      # or ("02.asf", "02_01.amc")
    poses = mp.forward_kinematics(motion)          # Poses: start/end (F, J, 3) m, orientation (F, J, 4)
    warped, timemap = mp.warp_motion(motion, mp.warp_spec(keys=["110:80"], curve="smooth"))
    result = mp.render("my_walk.yaml")             # RunResult: out_dir, outputs, timings

Names not exported here may change between versions.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "InputError": "pipeline.errors",
    "Skeleton": "pipeline.mocap.skeleton",
    "Motion": "pipeline.mocap.motion",
    "DEFAULT_FPS": "pipeline.mocap.motion",
    "read_asf": "pipeline.mocap.asf",
    "parse_asf": "pipeline.mocap.asf",
    "read_amc": "pipeline.mocap.amc",
    "parse_amc": "pipeline.mocap.amc",
    "write_amc": "pipeline.mocap.amc_writer",
    "format_amc": "pipeline.mocap.amc_writer",
    "read_bvh": "pipeline.mocap.bvh",
    "write_bvh": "pipeline.outputs.bvh",
    "demo_paths": "pipeline.mocap.demo",
    "load_demo": "pipeline.mocap.demo",
    "Poses": "pipeline.kinematics.fk",
    "forward_kinematics": "pipeline.kinematics.fk",
    "motion_quats": "pipeline.kinematics.fk",
    "TimeMap": "pipeline.timewarp.timemap",
    "WarpSpec": "pipeline.timewarp.spec",
    "warp_motion": "pipeline.timewarp.spec",
    "warp_spec": "pipeline.config.warp_model",
    "load_motion": "pipeline.api",
    "load_config": "pipeline.api",
    "render": "pipeline.api",
    "render_batch": "pipeline.api",
    "RunResult": "pipeline.jobs.render_job",
    "BatchResult": "pipeline.jobs.batch",
}

__all__ = ["__version__", *sorted(_EXPORTS)]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # once: later look-ups are plain attributes
        return value
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
