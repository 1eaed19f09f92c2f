"""Reading the motion files a config or a warp spec names: the motion (BVH, or ASF and AMC),
its units and up axis, and the reference a DTW warp aligns to. Config models only describe them;
this module reads them, and records the SHA-256 of every file read (they are part of the render
key)."""

from __future__ import annotations

from pathlib import Path

from pipeline.config.load import LoadedConfig, where
from pipeline.config.paths import resolve_input
from pipeline.config.warp_model import AlignTo, read_warp_file, to_spec
from pipeline.errors import InputError
from pipeline.kinematics.fk import forward_kinematics
from pipeline.kinematics.up import guess_up
from pipeline.memo import per_file
from pipeline.mocap.amc import read_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.bvh import UNITS_M, read_bvh
from pipeline.mocap.motion import DEFAULT_FPS, Motion
from pipeline.mocap.skeleton import Skeleton
from pipeline.outputs.manifest import sha256
from pipeline.timewarp.spec import WarpSpec


def load_motions(loaded: LoadedConfig) -> tuple[Skeleton, Motion, dict[str, str]]:
    """The config's skeleton and motion (from BVH, or ASF and AMC), and the SHA-256 of their files."""
    m = loaded.config.motion
    if m.is_bvh:
        bvh = resolve_input(m.bvh, "bvh", loaded.base, loaded.data_root, where(loaded, "motion", "bvh"))
        motion, files = _read_bvh(bvh, m.units, m.fps), [bvh]
    else:
        asf = resolve_input(m.asf, "asf", loaded.base, loaded.data_root, where(loaded, "motion", "asf"))
        amc = resolve_input(m.amc, "amc", loaded.base, loaded.data_root, where(loaded, "motion", "amc"))
        motion, files = _read_amc(amc, asf, m.fps or DEFAULT_FPS), [asf, amc]
    if motion.n_frames < 1:
        raise InputError("the motion has no frames: expected at least one to render", files[-1])
    return motion.skeleton, motion, {str(f): _sha256(f) for f in files}


# the clips of a sweep or a batch mostly share their take: each file is read and hashed once
_read_bvh = per_file(read_bvh)
_sha256 = per_file(sha256)


@per_file
def _read_amc(amc: Path, asf: Path, fps: float) -> Motion:
    return read_amc(amc, _read_asf(asf), fps=fps)


_read_asf = per_file(read_asf)


def display_scale(loaded: LoadedConfig, skel: Skeleton) -> float:
    """What turns the skeleton's metres into the metres the config's ``motion.units`` asks for
    (1 unless it overrides an ASF's own :units; a BVH's unit is applied as it is read)."""
    units = loaded.config.motion.units
    if units == "auto" or skel.bvh is not None:
        return 1.0
    return (UNITS_M[units] if isinstance(units, str) else float(units)) / skel.unit_m


def up_axis(loaded: LoadedConfig, motion: Motion) -> tuple[str, str]:
    """The motion's up axis (``y`` or ``z``) and how it was decided."""
    up = loaded.config.motion.up
    if up != "auto":
        return up, f"up: {up}, as given"
    if motion.skeleton.bvh is None:
        return "y", "up: y (ASF/AMC)"
    return guess_up(forward_kinematics(motion))


def read_reference(
    align: AlignTo, motion: Motion, base: Path | None, root: Path | None, located: dict
) -> tuple[Motion, dict[str, str]]:
    """The motion ``align_to`` names (with ``motion``'s skeleton and rate unless it names its
    own) and the SHA-256 of its files; ``located``: where an error about it points."""
    skel, hashes = motion.skeleton, {}
    if align.asf:
        asf = resolve_input(align.asf, "asf", base, root, located)
        skel, hashes[str(asf)] = read_asf(asf), sha256(asf)
    amc = resolve_input(align.amc, "amc", base, root, located)
    hashes[str(amc)] = sha256(amc)
    return read_amc(amc, skel, fps=align.fps or motion.fps), hashes


def warp_of(loaded: LoadedConfig, motion: Motion, up_axis: int = 1) -> tuple[WarpSpec, dict[str, str]]:
    """The config's warp of ``motion``, and the SHA-256 of any reference motion it reads."""
    cfg = loaded.config.warp
    if cfg.align is None:
        return to_spec(cfg, None, up_axis), {}
    ref, hashes = read_reference(cfg.align, motion, loaded.base, loaded.data_root, where(loaded, "warp", "align_to"))
    return to_spec(cfg, ref, up_axis), hashes


def warp_from_file(path: Path, motion: Motion, root: Path | None, up_axis: int = 1) -> WarpSpec:
    """The warp of a YAML file (``mocap warp --spec``); its relative paths are from its folder."""
    cfg, doc, prefix = read_warp_file(path)
    if cfg.align is None:
        return to_spec(cfg, None, up_axis)
    key = prefix + ("align_to",)
    located = {"path": doc.path, "line": doc.line_of(key), "key": ".".join(map(str, key))}
    return to_spec(cfg, read_reference(cfg.align, motion, path.parent, root, located)[0], up_axis)
