"""Commands on motion data: ``export``, ``warp`` and ``align``."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import click

from pipeline.errors import InputError
from pipeline.mocap.bvh import UNITS_M
from pipeline.mocap.motion import DEFAULT_FPS
from pipeline.outputs.joints import UNITS

if typing.TYPE_CHECKING:
    from pipeline.mocap.motion import Motion
    from pipeline.timewarp.spec import WarpSpec
    from pipeline.timewarp.timemap import TimeMap

# Beyond the readers' constants above (numpy), the stages load when a command runs, not for
# --help: each function imports what it uses.
_file = click.Path(path_type=Path, dir_okay=False)
_positive = click.FloatRange(min=0, min_open=True)


def _warp_field(key: str):
    from pipeline.config.warp_model import WarpConfig  # pydantic: only when a warp flag's help is shown

    return WarpConfig.model_fields[key]


class _WarpFlag(click.Option):
    """A flag of one key of the config's warp section: its help (the key's own description and
    default) read from the warp model when shown (one schema, and no pydantic for a command's run)."""

    def __init__(self, *decls, key: str, **attrs) -> None:
        self.key = key
        super().__init__(*decls, **attrs)

    @property
    def help(self) -> str:
        info = _warp_field(self.key)
        default = "" if info.default is None else f" [default: {info.default}]"
        return f"{info.description}{default} (warp.{self.key} in a config)"

    @help.setter
    def help(self, _value) -> None:  # click sets it in __init__; the property is the help
        pass


class _WarpChoice(click.Choice):
    """The values a warp key allows, from the warp model (read when needed)."""

    def __init__(self, key: str) -> None:
        self.key, self.case_sensitive = key, True

    @property
    def choices(self) -> tuple:
        return typing.get_args(_warp_field(self.key).annotation)

    @choices.setter
    def choices(self, _value) -> None:
        pass


# Each flag sets one key of the config's warp section and is validated by its model; unset flags
# (None) leave the model's defaults.
_WARP_OPTIONS = (
    click.option(
        "--warp",
        "keys",
        multiple=True,
        metavar="OLD:NEW",
        help="Show input frame OLD at output frame NEW (0-based rows); repeatable (warp.keys in a config).",
    ),
    click.option("--frames", type=int, cls=_WarpFlag, key="frames"),
    click.option("--curve", type=_WarpChoice("curve"), cls=_WarpFlag, key="curve"),
    click.option("--speed", type=float, cls=_WarpFlag, key="speed"),
    click.option("--fps-out", type=float, cls=_WarpFlag, key="fps"),
    click.option(
        "--no-pin-ends",
        is_flag=True,
        default=None,
        help="Do not pin first->first and last->last (warp.pin_ends: false).",
    ),
    click.option("--interpolation", type=_WarpChoice("interpolation"), cls=_WarpFlag, key="interpolation"),
    click.option(
        "--spec", type=_file, help="A YAML warp spec (a 'warp:' section or its contents) instead of the flags."
    ),
    click.option(
        "--data-root",
        type=click.Path(path_type=Path, file_okay=False),
        help="Where 'data:' paths in a spec point (default: $MOCAP_DATA).",
    ),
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


_MOTION_FILES = "SKELETON.asf MOTION.amc | MOTION.bvh"
_bvh_units = click.option(
    "--bvh-units",
    default="auto",
    show_default=True,
    metavar="UNIT",
    help=f"A BVH file's length unit: auto (guessed from its size), {', '.join(n for n in UNITS_M)} or metres per unit.",
)
_fps = click.option(
    "--fps",
    type=_positive,
    help=f"Frame rate of the motion (default: {DEFAULT_FPS:g} for AMC, which carries none; a BVH's Frame Time).",
)


def _unit(text: str) -> str | float:
    try:
        return float(text)
    except ValueError:
        return text


def _load_motion(files: tuple[Path, ...], fps: float | None, bvh_units: str = "auto") -> Motion:
    """A motion from ``MOTION.bvh`` or ``SKELETON.asf MOTION.amc``."""
    from pipeline.mocap.amc import read_amc
    from pipeline.mocap.asf import read_asf
    from pipeline.mocap.bvh import read_bvh

    if len(files) == 1 and files[0].suffix.lower() == ".bvh":
        return read_bvh(files[0], _unit(bvh_units), fps)
    if len(files) == 2:
        return read_amc(files[1], read_asf(files[0]), fps=fps or DEFAULT_FPS)
    raise click.UsageError(f"expected {_MOTION_FILES}, got {' '.join(map(str, files)) or 'nothing'}")


def _named(files: tuple[Path, ...], names: tuple[str, ...] = ("SKELETON", "MOTION")) -> dict[str, Path]:
    """The input files by the names the usage line gives them (the last ones when fewer)."""
    return dict(
        zip(
            names[len(names) - len(files) :]
            if len(files) <= len(names)
            else [f"FILE {i + 1}" for i in range(len(files))],
            files,
        )
    )


def _up_axis(motion: Motion) -> int:
    """The motion's up axis for DTW: Y for ASF/AMC, guessed for BVH."""
    from pipeline.kinematics.fk import forward_kinematics
    from pipeline.kinematics.up import UP_AXES, guess_up

    return 1 if motion.skeleton.bvh is None else UP_AXES[guess_up(forward_kinematics(motion))[0]]


def _write_motion(motion: Motion, path: Path, comment: str) -> None:
    """AMC (for an ASF/AMC motion) or BVH, by the suffix."""
    from pipeline.mocap.amc_writer import write_amc
    from pipeline.outputs.bvh import write_bvh

    if path.suffix.lower() == ".bvh":
        write_bvh(motion, path)
    elif motion.skeleton.bvh is not None:
        raise InputError(f"a motion read from BVH is written as .bvh, got {str(path)!r}")
    else:
        write_amc(motion, path, comment=comment)


_FLAG_OF = {
    "keys": "--warp",
    "frames": "--frames",
    "curve": "--curve",
    "speed": "--speed",
    "fps": "--fps-out",
    "pin_ends": "--no-pin-ends",
    "interpolation": "--interpolation",
}


def _spec(
    motion: Motion, keys, frames, curve, speed, fps_out, no_pin_ends, interpolation, spec, data_root_dir
) -> WarpSpec | None:
    """The warp the flags (or ``--spec``) describe, validated by the config's warp model; None
    when neither is given (then nothing of the warp stage or the config models loads)."""
    given = {
        "keys": list(keys) or None,
        "frames": frames,
        "curve": curve,
        "speed": speed,
        "fps": fps_out,
        "pin_ends": False if no_pin_ends else None,
        "interpolation": interpolation,
    }
    given = {k: v for k, v in given.items() if v is not None}
    if spec is not None:
        if given:
            raise click.UsageError("give either --spec or warp flags, not both")
        from pipeline.config.paths import data_root
        from pipeline.jobs.inputs import warp_from_file

        return warp_from_file(spec, motion, data_root(data_root_dir), _up_axis(motion))
    if not given:
        return None
    from pydantic import ValidationError

    from pipeline.config.base import validation_error
    from pipeline.config.warp_model import WarpConfig, to_spec

    try:
        cfg = WarpConfig.model_validate(given)
    except ValidationError as exc:
        err = validation_error(exc, None)
        flag = _FLAG_OF.get((err.key or "").split(".")[0].split("[")[0], "a warp flag")
        raise InputError(f"{flag}: {err.message}") from None
    return to_spec(cfg, None)


def write_timemap(tm: TimeMap, path: Path) -> Path:
    """Write a time map as ``.csv`` (one row per output frame) or ``.json``, atomically."""
    from pipeline import atomic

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
    return (
        f"{tm.n_input} frames at {tm.fps_in:g} fps -> {tm.n_output} frames at {tm.fps_out:g} fps "
        f"({tm.curve}; keys {keys})"
    )


@click.command()
@click.argument("files", nargs=-1, required=True, type=_file, metavar=_MOTION_FILES)
@click.option("-o", "--output", type=_file, required=True, help="Output file, .npz or .csv.")
@click.option(
    "--units",
    type=click.Choice(UNITS),
    default="file",
    show_default=True,
    help="Length units: the file's own ('file') or metres.",
)
@_fps
@_bvh_units
@_warp_options
def export(
    files,
    output,
    units,
    fps,
    bvh_units,
    keys,
    frames,
    curve,
    speed,
    fps_out,
    no_pin_ends,
    interpolation,
    spec,
    data_root,
):
    """World position of every joint, every frame.

    From ASF/AMC: every bone's end point (the root: its position). From BVH: every ROOT and
    JOINT's origin, named as in the file. With warp options the warped motion is exported
    instead (same layout).
    """
    from pipeline.outputs.joints import joint_layout, write_joints

    check_outputs({**_named(files), "--spec": spec}, {"--output": (output, (".npz", ".csv"))})
    mot = _load_motion(files, fps, bvh_units)
    warp = _spec(mot, keys, frames, curve, speed, fps_out, no_pin_ends, interpolation, spec, data_root)
    note = ""
    if warp is not None and not warp.is_identity:
        from pipeline.timewarp.spec import warp_motion

        mot, tm = warp_motion(mot, warp)
        note = f", warped: {_describe(tm)}"
    path = write_joints(mot, output, units)
    click.echo(
        f"wrote {path} ({mot.n_frames} frames, {len(joint_layout(mot.skeleton)[0])} joints, units {units}{note})"
    )


@click.command()
@click.argument("files", nargs=-1, required=True, type=_file, metavar=_MOTION_FILES)
@click.option(
    "-o", "--output", type=_file, required=True, help="The warped motion: .amc (from ASF/AMC) or .bvh (from either)."
)
@click.option(
    "--map", "map_path", type=_file, help="Also write the time map (output frame -> input time), .csv or .json."
)
@_fps
@_bvh_units
@click.option(
    "--align-to", type=_file, help="Align to this reference motion (AMC, or BVH for a BVH) by DTW instead of keys."
)
@click.option("--align-skeleton", type=_file, help="The reference's ASF, if not SKELETON.")
@_warp_options
def warp(
    files,
    output,
    map_path,
    fps,
    bvh_units,
    align_to,
    align_skeleton,
    keys,
    frames,
    curve,
    speed,
    fps_out,
    no_pin_ends,
    interpolation,
    spec,
    data_root,
):
    """Retime a motion and write it as AMC or BVH (each joint's own channel order kept).

    Keys move poses in time: --warp 160:150 shows input frame 160 at output frame 150, with the
    first and last frames pinned. A warped AMC loads with SKELETON in any Acclaim reader.
    """
    from pipeline.config.warp_model import warp_spec
    from pipeline.timewarp.spec import warp_motion

    check_outputs(
        {**_named(files), "--align-to": align_to, "--align-skeleton": align_skeleton, "--spec": spec},
        {"--output": (output, (".amc", ".bvh")), "--map": (map_path, (".csv", ".json"))},
    )
    mot = _load_motion(files, fps, bvh_units)
    ws = _spec(mot, keys, frames, curve, speed, fps_out, no_pin_ends, interpolation, spec, data_root) or warp_spec()
    if align_to is not None:
        if ws.keys or ws.frames is not None:
            raise click.UsageError("give either --align-to or keys/--frames, not both")
        ref_files = (align_to,) if mot.skeleton.bvh is not None else (align_skeleton or files[0], align_to)
        ws = dataclasses.replace(ws, align_to=_load_motion(ref_files, fps or mot.fps, bvh_units), up_axis=_up_axis(mot))
    warped, tm = warp_motion(mot, ws)
    _write_motion(warped, output, f"warped by mocap-pipeline from {files[-1].name}: {_describe(tm)}")
    click.echo(f"wrote {output}: {_describe(tm)}")
    if map_path:
        write_timemap(tm, map_path)
        click.echo(f"wrote {map_path}")


@click.command()
@click.argument("files", nargs=-1, required=True, type=_file, metavar=_MOTION_FILES)
@click.option("-o", "--output", type=_file, required=True, help="The BVH file to write.")
@_fps
@_bvh_units
def convert(files, output, fps, bvh_units):
    """Write a motion as BVH: an ASF/AMC pair converted (one joint per bone, in the ASF's length
    unit), or a BVH written again in this tool's layout. FK of the result equals FK of the input."""
    from pipeline.outputs.bvh import write_bvh
    from pipeline.outputs.joints import joint_layout

    check_outputs(_named(files), {"--output": (output, (".bvh",))})
    mot = _load_motion(files, fps, bvh_units)
    write_bvh(mot, output)
    click.echo(f"wrote {output}: {mot.n_frames} frames at {mot.fps:g} fps, {len(joint_layout(mot.skeleton)[0])} joints")


@click.command()
@click.argument(
    "files",
    nargs=-1,
    required=True,
    type=_file,
    metavar="SKELETON.asf MOTION.amc REFERENCE.amc | MOTION.bvh REFERENCE.bvh",
)
@click.option("--reference-skeleton", type=_file, help="The reference's ASF, if not SKELETON.")
@click.option("-o", "--output", type=_file, required=True, help="The time map, .csv or .json.")
@click.option("--amc", "amc_out", type=_file, help="Also write MOTION resampled onto the reference's timing (AMC).")
@click.option("--bvh", "bvh_out", type=_file, help="Also write MOTION resampled onto the reference's timing (BVH).")
@_fps
@_bvh_units
@click.option("--band", type=click.IntRange(min=1), help="Sakoe-Chiba radius in frames (default: automatic).")
@click.option(
    "--max-slope",
    type=click.IntRange(min=2, max=8),
    default=2,
    show_default=True,
    help="Largest local speed ratio either way.",
)
@click.option("--heading-invariant", is_flag=True, help="Compare poses in the root's heading frame.")
@click.option(
    "--weight", "weights", multiple=True, metavar="BONE=W", help="Weight of a bone in the pose feature; repeatable."
)
def align(
    files, reference_skeleton, output, amc_out, bvh_out, fps, bvh_units, band, max_slope, heading_invariant, weights
):
    """Find by dynamic time warping when each REFERENCE frame happens in MOTION.

    The time map has one row per reference frame; resampling MOTION with it (--amc, --bvh) plays
    it in step with REFERENCE.
    """
    from pipeline.timewarp.dtw import align as dtw_align
    from pipeline.timewarp.resample import resample

    w = {}
    for item in weights:
        name, _, value = item.partition("=")
        try:
            w[name] = float(value)
        except ValueError:
            raise click.UsageError(f"expected --weight BONE=NUMBER, got {item!r}") from None
    check_outputs(
        {**_named(files, ("SKELETON", "MOTION", "REFERENCE")), "--reference-skeleton": reference_skeleton},
        {"--output": (output, (".csv", ".json")), "--amc": (amc_out, (".amc",)), "--bvh": (bvh_out, (".bvh",))},
    )
    bvh = all(f.suffix.lower() == ".bvh" for f in files)
    if not ((bvh and len(files) == 2) or (not bvh and len(files) == 3)):
        raise click.UsageError("expected SKELETON.asf MOTION.amc REFERENCE.amc, or MOTION.bvh REFERENCE.bvh")
    mot = _load_motion(files[:1] if bvh else files[:2], fps, bvh_units)
    ref = _load_motion(files[1:] if bvh else (reference_skeleton or files[0], files[2]), fps, bvh_units)
    result = dtw_align(mot, ref, band, max_slope, w, heading_invariant, _up_axis(mot))
    write_timemap(result.timemap, output)
    click.echo(f"wrote {output}: {_describe(result.timemap)}, mean pose distance {result.cost:.4g} m")
    warped = resample(mot, result.timemap) if amc_out or bvh_out else None  # the alignment found, not a second run
    for path in (p for p in (amc_out, bvh_out) if p):
        _write_motion(warped, path, f"{files[-2].name} aligned to {files[-1].name} by DTW")
        click.echo(f"wrote {path}")


__all__ = ["align", "convert", "export", "warp", "write_timemap"]
