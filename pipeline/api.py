"""The Python API for notebooks and scripts: what :mod:`pipeline` exports, beside the stages'
own functions.

    import pipeline as mp
    skel, motion = mp.load_motion("walk.bvh")                 # or ("02.asf", "02_01.amc")
    poses = mp.forward_kinematics(motion)                     # start/end (F, J, 3) m
    result = mp.render("my_walk.yaml", out_dir="outputs")     # or a dict of sections
    result.outputs                                            # every file the run wrote

These are the command line's own paths (``mocap render``, ``mocap export``), so a script gets
the same files, errors (:class:`~pipeline.errors.InputError`, naming file, line and key) and
resumable runs; nothing here prints, but the log (``logging``) says what was guessed.
"""

from __future__ import annotations

from pathlib import Path

from pipeline.config import load
from pipeline.config.load import LoadedConfig, config_from_data
from pipeline.config.sweep import expand_config
from pipeline.errors import InputError
from pipeline.jobs.batch import BatchResult, run_batch
from pipeline.jobs.render_job import RunResult, run
from pipeline.mocap.amc import read_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.bvh import read_bvh
from pipeline.mocap.motion import DEFAULT_FPS, Motion
from pipeline.mocap.skeleton import Skeleton


def load_motion(
    path: str | Path, motion: str | Path | None = None, *, units: str | float = "auto", fps: float | None = None
) -> tuple[Skeleton, Motion]:
    """A skeleton and its motion from ``walk.bvh``, from ``("02.asf", "02_01.amc")``, or from an
    AMC alone when its folder holds exactly one ASF. ``units`` (BVH: ``auto``, ``m``, ``cm``,
    ``mm``, ``in``, ``cmu`` or metres per unit) and ``fps`` (AMC carries none: 120 by default;
    a BVH has its Frame Time) as in a config's ``motion`` section."""
    path = Path(path)
    kind = path.suffix.lower()
    if kind == ".bvh" and motion is None:
        m = read_bvh(path, units, fps)
        return m.skeleton, m
    if kind == ".asf" and motion is not None:
        asf, amc = path, Path(motion)
    elif kind == ".amc" and motion is None:
        found = sorted(path.parent.glob("*.asf")) + sorted(path.parent.glob("*.ASF"))
        if len(set(found)) != 1:
            raise InputError(
                f"the folder holds {len(set(found))} .asf files: pass the skeleton, "
                "load_motion('skeleton.asf', 'motion.amc')",
                path,
            )
        asf, amc = found[0], path
    else:
        raise InputError(
            "expected load_motion('walk.bvh'), load_motion('skeleton.asf', 'motion.amc') or "
            "load_motion('motion.amc') beside its only .asf",
            path,
        )
    m = read_amc(amc, read_asf(asf), fps=fps or DEFAULT_FPS)
    return m.skeleton, m


def load_config(
    source: str | Path | dict | None = None, sets: list[str] | tuple[str, ...] = (), data_root: str | Path | None = None
) -> LoadedConfig:
    """A validated config: a YAML file, a dict of sections (relative paths from the current
    folder), or None for the built-in demo; ``sets`` as ``--set`` (``["render.spp=2"]``)."""
    if isinstance(source, dict):
        return config_from_data(source, sets, data_root)
    return load.load_config(source, list(sets), data_root)


def render(
    source: str | Path | dict | None = None,
    out_dir: str | Path = "outputs",
    *,
    sets: list[str] | tuple[str, ...] = (),
    data_root: str | Path | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = False,
) -> RunResult:
    """Render one clip into ``out_dir/<name>/`` as ``mocap render`` does (resuming what is
    there unless ``force``) and return what it made. A config with a ``sweep:`` is many clips:
    :func:`render_batch`."""
    loaded = load_config(source, sets, data_root)
    if loaded.config.sweep:
        raise InputError(
            f"the config has a sweep ({', '.join(loaded.config.sweep)}): render its clips with pipeline.render_batch",
            loaded.path,
        )
    return run(loaded, Path(out_dir), n_workers=workers, force=force, show_progress=progress)


def render_batch(
    sources: list[str | Path | dict],
    out_dir: str | Path = "outputs",
    *,
    sets: list[str] | tuple[str, ...] = (),
    data_root: str | Path | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = False,
) -> BatchResult:
    """Render every clip of ``sources`` (files, dicts, sweeps) with one pool of workers, as
    ``mocap render a.yaml b.yaml`` does; a bad clip fails alone (see ``BatchResult.failed``)."""
    clips = [c for s in sources for c in expand_config(load_config(s, sets, data_root))]
    return run_batch(clips, Path(out_dir), n_workers=workers, force=force, show_progress=progress)
