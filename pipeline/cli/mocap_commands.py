"""Commands on motion data: ``export``, ``warp`` and ``align``."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import click
from pydantic import ValidationError

from pipeline import atomic
from pipeline.config.paths import data_root
from pipeline.config.base import validation_error
from pipeline.config.warp_model import WarpConfig, to_spec
from pipeline.jobs.inputs import warp_from_file
from pipeline.errors import InputError
from pipeline.mocap.amc import read_amc
from pipeline.mocap.amc_writer import write_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.motion import DEFAULT_FPS, Motion
from pipeline.outputs.joints import UNITS, write_joints
from pipeline.timewarp.dtw import align as dtw_align
from pipeline.timewarp.resample import resample
from pipeline.timewarp.spec import WarpSpec, warp_motion
from pipeline.timewarp.timemap import TimeMap

_file = click.Path(path_type=Path, dir_okay=False)
_positive = click.FloatRange(min=0, min_open=True)


def _about(key: str) -> str:
    """The help of a warp flag: the config key's own description and default (one schema)."""
    info = WarpConfig.model_fields[key]
    default = "" if info.default is None else f" [default: {info.default}]"
    return f"{info.description}{default} (warp.{key} in a config)"


def _choices(key: str) -> click.Choice:
    return click.Choice(typing.get_args(WarpConfig.model_fields[key].annotation))


# Each flag sets one key of the config's warp section and is validated by its model; unset flags
# (None) leave the model's defaults.
_WARP_OPTIONS = (
    click.option("--warp", "keys", multiple=True, metavar="OLD:NEW",
                 help="Show input frame OLD at output frame NEW (0-based rows); repeatable (warp.keys in a config)."),
    click.option("--frames", type=int, help=_about("frames")),
    click.option("--curve", type=_choices("curve"), help=_about("curve")),
    click.option("--speed", type=float, help=_about("speed")),
    click.option("--fps-out", type=float, help=_about("fps")),
    click.option("--no-pin-ends", is_flag=True, default=None, help="Do not pin first->first and last->last (warp.pin_ends: false)."),
    click.option("--interpolation", type=_choices("interpolation"), help=_about("interpolation")),
    click.option("--spec", type=_file, help="A YAML warp spec (a 'warp:' section or its contents) instead of the flags."),
    click.option("--data-root", type=click.Path(path_type=Path, file_okay=False),
                 help="Where 'data:' paths in a spec point (default: $MOCAP_DATA)."),
)


def check_outputs(inputs: dict[str, Path | None], outputs: dict[str, tuple[Path | None, tuple[str, ...]]]) -> None:
    """Refuse the command's outputs before anything is read or written: each must end in one of
    its suffixes, and none may be an input (a motion overwritten by its own warp) or another
    output. ``inputs``: option -> path; ``outputs``: option -> (path, allowed suffixes)."""
    seen: dict[Path, str] = {p.resolve(): name for name, p in inputs.items() if p is not None}
    for name, (path, suffixes) in outputs.items():
        if path is None:
            continue
        if path.suffix.lower() not in suffixes:
            raise InputError(f"{name}: expected a file ending in {' or '.join(suffixes)}, got {str(path)!r}")
        real = path.resolve()
        if real in seen:
            raise InputError(f"{name} {str(path)!r} is the same file as {seen[real]}: expected another name")
        seen[real] = name


def _warp_options(fn):
    """The flags that describe a warp (shared by ``export`` and ``warp``), in help order."""
    for option in reversed(_WARP_OPTIONS):
        fn = option(fn)
    return fn


def _load(skeleton: Path, motion: Path, fps: float) -> Motion:
    return read_amc(motion, read_asf(skeleton), fps=fps)


_FLAG_OF = {"keys": "--warp", "frames": "--frames", "curve": "--curve", "speed": "--speed", "fps": "--fps-out",
            "pin_ends": "--no-pin-ends", "interpolation": "--interpolation"}


def _spec(motion: Motion, keys, frames, curve, speed, fps_out, no_pin_ends, interpolation, spec, data_root_dir) -> WarpSpec:
    """The warp the flags (or ``--spec``) describe, validated by the config's warp model."""
    given = {"keys": list(keys) or None, "frames": frames, "curve": curve, "speed": speed, "fps": fps_out,
             "pin_ends": False if no_pin_ends else None, "interpolation": interpolation}
    given = {k: v for k, v in given.items() if v is not None}
    if spec is not None:
        if given:
            raise click.UsageError("give either --spec or warp flags, not both")
        return warp_from_file(spec, motion, data_root(data_root_dir))
    try:
        cfg = WarpConfig.model_validate(given)
    except ValidationError as exc:
        err = validation_error(exc, None)
        flag = _FLAG_OF.get((err.key or "").split(".")[0].split("[")[0], "a warp flag")
        raise InputError(f"{flag}: {err.message}") from None
    return to_spec(cfg, None)


def write_timemap(tm: TimeMap, path: Path) -> Path:
    """Write a time map as ``.csv`` (one row per output frame) or ``.json``, atomically."""
    suffix = path.suffix.lower()
    if suffix == ".csv":
        atomic.write_text(path, tm.to_csv())
    elif suffix == ".json":
        atomic.write_text(path, tm.to_json())
    else:
        raise InputError(f"expected a time-map file ending in .csv or .json, got {str(path)!r}")
    return path


def _describe(tm: TimeMap) -> str:
    keys = ", ".join(f"{o}:{n}" for o, n in tm.keys) if len(tm.keys) else "none"
    return (f"{tm.n_input} frames at {tm.fps_in:g} fps -> {tm.n_output} frames at {tm.fps_out:g} fps "
            f"({tm.curve}; keys {keys})")


@click.command()
@click.argument("skeleton", type=_file)
@click.argument("motion", type=_file)
@click.option("-o", "--output", type=_file, required=True, help="Output file, .npz or .csv.")
@click.option("--units", type=click.Choice(UNITS), default="file", show_default=True,
              help="Length units: the ASF's own ('file') or metres.")
@click.option("--fps", type=_positive, default=DEFAULT_FPS, show_default=True,
              help="Frame rate of the motion (AMC files carry none).")
@_warp_options
def export(skeleton, motion, output, units, fps, keys, frames, curve, speed, fps_out, no_pin_ends, interpolation,
           spec, data_root):
    """World position of every bone's end point (the root: its position), every frame.

    SKELETON is an ASF file, MOTION an AMC file that uses it. With warp options the warped
    motion is exported instead (same layout).
    """
    check_outputs({"SKELETON": skeleton, "MOTION": motion, "--spec": spec}, {"--output": (output, (".npz", ".csv"))})
    mot = _load(skeleton, motion, fps)
    warp = _spec(mot, keys, frames, curve, speed, fps_out, no_pin_ends, interpolation, spec, data_root)
    note = ""
    if not warp.is_identity:
        mot, tm = warp_motion(mot, warp)
        note = f", warped: {_describe(tm)}"
    path = write_joints(mot, output, units)
    click.echo(f"wrote {path} ({mot.n_frames} frames, {mot.skeleton.n_bones} bones, units {units}{note})")


@click.command()
@click.argument("skeleton", type=_file)
@click.argument("motion", type=_file)
@click.option("-o", "--output", type=_file, required=True, help="The warped motion, an AMC file.")
@click.option("--map", "map_path", type=_file, help="Also write the time map (output frame -> input time), .csv or .json.")
@click.option("--fps", type=_positive, default=DEFAULT_FPS, show_default=True, help="Frame rate of the input motion.")
@click.option("--align-to", type=_file, help="Align to this reference AMC by DTW instead of keys.")
@click.option("--align-skeleton", type=_file, help="The reference's ASF, if not SKELETON.")
@_warp_options
def warp(skeleton, motion, output, map_path, fps, align_to, align_skeleton, keys, frames, curve, speed, fps_out,
         no_pin_ends, interpolation, spec, data_root):
    """Retime a motion and write it as AMC (rotations in each bone's own dof order).

    Keys move poses in time: --warp 160:150 shows input frame 160 at output frame 150, with the
    first and last frames pinned. The written file loads with SKELETON in any Acclaim reader.
    """
    check_outputs({"SKELETON": skeleton, "MOTION": motion, "--align-to": align_to, "--align-skeleton": align_skeleton,
                   "--spec": spec}, {"--output": (output, (".amc",)), "--map": (map_path, (".csv", ".json"))})
    mot = _load(skeleton, motion, fps)
    ws = _spec(mot, keys, frames, curve, speed, fps_out, no_pin_ends, interpolation, spec, data_root)
    if align_to is not None:
        if ws.keys or ws.frames is not None:
            raise click.UsageError("give either --align-to or keys/--frames, not both")
        ref_skel = read_asf(align_skeleton) if align_skeleton else mot.skeleton
        reference = read_amc(align_to, ref_skel, fps=fps)
        ws = dataclasses.replace(ws, align_to=reference)
    warped, tm = warp_motion(mot, ws)
    write_amc(warped, output, comment=f"warped by mocap-pipeline from {motion.name}: {_describe(tm)}")
    click.echo(f"wrote {output}: {_describe(tm)}")
    if map_path:
        write_timemap(tm, map_path)
        click.echo(f"wrote {map_path}")


@click.command()
@click.argument("skeleton", type=_file)
@click.argument("motion", type=_file)
@click.argument("reference", type=_file)
@click.option("--reference-skeleton", type=_file, help="The reference's ASF, if not SKELETON.")
@click.option("-o", "--output", type=_file, required=True, help="The time map, .csv or .json.")
@click.option("--amc", "amc_out", type=_file, help="Also write MOTION resampled onto the reference's timing (AMC).")
@click.option("--fps", type=_positive, default=DEFAULT_FPS, show_default=True, help="Frame rate of both motions.")
@click.option("--band", type=click.IntRange(min=1), help="Sakoe-Chiba radius in frames (default: automatic).")
@click.option("--max-slope", type=click.IntRange(min=2, max=8), default=2, show_default=True,
              help="Largest local speed ratio either way.")
@click.option("--heading-invariant", is_flag=True, help="Compare poses in the root's heading frame.")
@click.option("--weight", "weights", multiple=True, metavar="BONE=W", help="Weight of a bone in the pose feature; repeatable.")
def align(skeleton, motion, reference, reference_skeleton, output, amc_out, fps, band, max_slope, heading_invariant, weights):
    """Find by dynamic time warping when each REFERENCE frame happens in MOTION.

    The time map has one row per reference frame; resampling MOTION with it (--amc) plays it in
    step with REFERENCE.
    """
    w = {}
    for item in weights:
        name, _, value = item.partition("=")
        try:
            w[name] = float(value)
        except ValueError:
            raise click.UsageError(f"expected --weight BONE=NUMBER, got {item!r}") from None
    check_outputs({"SKELETON": skeleton, "MOTION": motion, "REFERENCE": reference,
                   "--reference-skeleton": reference_skeleton},
                  {"--output": (output, (".csv", ".json")), "--amc": (amc_out, (".amc",))})
    mot = _load(skeleton, motion, fps)
    ref = read_amc(reference, read_asf(reference_skeleton) if reference_skeleton else mot.skeleton, fps=fps)
    result = dtw_align(mot, ref, band, max_slope, w, heading_invariant)
    write_timemap(result.timemap, output)
    click.echo(f"wrote {output}: {_describe(result.timemap)}, mean pose distance {result.cost:.4g} m")
    if amc_out:
        warped = resample(mot, result.timemap)  # the alignment just found, not a second DTW run
        write_amc(warped, amc_out, comment=f"{motion.name} aligned to {reference.name} by DTW")
        click.echo(f"wrote {amc_out}")


__all__ = ["align", "export", "warp", "write_timemap"]
