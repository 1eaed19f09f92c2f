"""Commands on run configs: ``render-frame`` (and the render job's commands)."""

from __future__ import annotations

import contextlib
import glob
import importlib.util
import io
import json
import logging
import signal
import time
from pathlib import Path

import click

from pipeline.cli.status import ExitStatus
from pipeline.errors import InputError

log = logging.getLogger(__name__)
_file = click.Path(path_type=Path, dir_okay=False)


def config_options(fn, many: bool = False):
    """CONFIG argument (CONFIGS..., with ``many``) plus --set / --data-root / quick motion and
    warp overrides."""
    fn = click.option(
        "--warp", "warp_keys", multiple=True, metavar="OLD:NEW", help="Shorthand for --set warp.keys=[...]; repeatable."
    )(fn)
    fn = click.option(
        "--motion",
        "motion_file",
        type=_file,
        help="Shorthand for --set motion.amc=PATH; a .bvh replaces the config's motion (skeleton and rate too).",
    )(fn)
    fn = click.option("--skeleton", "skeleton_file", type=_file, help="Shorthand for --set motion.asf=PATH.")(fn)
    fn = click.option(
        "--data-root",
        type=click.Path(path_type=Path, file_okay=False),
        help="Folder that 'data:' paths point into (default: $MOCAP_DATA).",
    )(fn)
    fn = click.option(
        "--set",
        "sets",
        multiple=True,
        metavar="KEY.PATH=VALUE",
        help="Override a config value, e.g. --set render.spp=64; repeatable.",
    )(fn)
    if many:
        fn = click.argument("configs", nargs=-1, metavar="[CONFIG]...")(fn)
    else:
        fn = click.argument("config", type=_file, required=False)(fn)
    return fn


def config_files(patterns: tuple[str, ...]) -> list[Path | None]:
    """The config files named on the command line: paths, or patterns (``'configs/*.yaml'``,
    quoted so that the shell leaves them) expanded in sorted order; none: the built-in demo."""
    if not patterns:
        return [None]
    files = []
    for text in patterns:
        if any(c in text for c in "*?["):
            found = sorted(Path(p) for p in glob.glob(text))
            if not found:
                raise InputError(f"no config matches {text!r}")
            files += found
        else:
            files.append(Path(text))
    return list(dict.fromkeys(files))


def load_from_cli(config, sets, data_root, skeleton_file, motion_file, warp_keys):
    from pipeline.config.load import load_config  # pydantic and the YAML reader wait until a command runs

    return load_config(config, cli_sets(sets, skeleton_file, motion_file, warp_keys), data_root)


def cli_sets(sets, skeleton_file, motion_file, warp_keys) -> list[str]:
    """The --set overrides, with the shorthand options turned into sets."""
    extra = list(sets)
    if skeleton_file:
        extra.append(f"motion.asf={skeleton_file.resolve()}")
    if motion_file and motion_file.suffix.lower() == ".bvh" and not skeleton_file:
        # a BVH replaces the config's motion whole: its skeleton, its rate (the file's own) and so
        # the bone the joint-speed plot follows (the fastest hand, unless --set names one)
        extra[:0] = [
            f"motion.bvh={motion_file.resolve()}",
            "motion.asf=null",
            "motion.amc=null",
            "motion.fps=null",
            "outputs.joint_speed.joint=null",
        ]
    elif motion_file:
        extra.append(f"motion.amc={motion_file.resolve()}")
    if warp_keys:
        extra.append("warp.keys=[" + ", ".join(f'"{k}"' for k in warp_keys) + "]")
    return extra


@click.command("render-frame")
@config_options
@click.option(
    "--frame",
    "frame_index",
    type=click.IntRange(min=0),
    default=None,
    help="Output frame to render (default: the warp's first key, else the middle).",
)
@click.option("-o", "--output", type=_file, required=True, help="PNG to write (an .exr gets linear half floats).")
@click.option("--no-labels", is_flag=True, help="Leave out titles and frame counters.")
def render_frame(config, sets, data_root, skeleton_file, motion_file, warp_keys, frame_index, output, no_labels):
    """Render one output frame of CONFIG (default: the built-in demo) to an image, for a quick look."""
    from pipeline.jobs.plan import make_plan  # a stage's imports wait until its command runs (fast --help)
    from pipeline.outputs.images import write_exr, write_png
    from pipeline.rendering.variant import select_variant

    loaded = load_from_cli(config, sets, data_root, skeleton_file, motion_file, warp_keys)
    plan = make_plan(loaded)
    if frame_index is None:
        keys = plan.timemap.key_frames()
        frame_index = int(round(keys[0][1])) if keys else plan.n_output // 2
    if frame_index >= plan.n_output:
        raise InputError(f"--frame {frame_index} is past the last output frame ({plan.n_output - 1})")
    choice = select_variant(loaded.config.render.variant)
    from pipeline.rendering.views import FrameRenderer  # loads Mitsuba: after the variant is set

    t0 = time.perf_counter()
    frame = FrameRenderer(plan.job).frame(frame_index, labels=not no_labels)
    if output.suffix.lower() == ".exr":
        write_exr(output, frame.linear)
    elif output.suffix.lower() == ".png":
        write_png(output, frame.image)
    else:
        raise InputError(f"expected an output ending in .png or .exr, got {str(output)!r}")
    click.echo(
        f"wrote {output}: frame {frame_index}/{plan.n_output - 1} of {plan.name}, "
        f"{plan.resolution[0]}x{plan.resolution[1]} at {plan.settings.spp} spp, {choice.variant}, "
        f"{time.perf_counter() - t0:.2f} s"
    )


@click.command()
@(lambda fn: config_options(fn, many=True))
@click.option(
    "--out-dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=Path("outputs"),
    show_default=True,
    help="Where outputs/<name>/ goes.",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Render processes (default: one per CPU core, each with one render thread).",
)
@click.option(
    "--threads",
    type=click.IntRange(min=1),
    default=None,
    help="Render threads per worker (default: the CPU cores shared out among the workers).",
)
@click.option("--force", is_flag=True, help="Re-render frames that are already there.")
@click.option("--dry-run", is_flag=True, help="Print the resolved config and the work plan; render nothing.")
@click.option("--fail-fast", is_flag=True, help="In a batch: stop at the first bad config, before rendering.")
@click.option(
    "--backend",
    type=click.Choice(["local", "ray"]),
    default="local",
    show_default=True,
    help="local: this machine's worker processes; ray: Ray tasks (pip install 'mocap-pipeline[ray]').",
)
@click.option(
    "--ray-address",
    metavar="auto|HOST:PORT",
    help="The Ray cluster to join (default: start one on this machine, on 127.0.0.1 only).",
)
@click.option(
    "--segment-frames",
    type=click.IntRange(min=1),
    help="Frames per Ray task (default: at least 4 per task slot, at least 48).",
)
@click.option("--no-progress", is_flag=True, help="No progress bar or progress log lines.")
def render(
    configs,
    sets,
    data_root,
    skeleton_file,
    motion_file,
    warp_keys,
    out_dir,
    workers,
    threads,
    force,
    dry_run,
    fail_fast,
    backend,
    ray_address,
    segment_frames,
    no_progress,
):
    """Render CONFIG (default: configs/demo.yaml, the built-in demo) to outputs/<name>/.

    Writes frames/, <name>.mp4, <name>.gif, figures/, analysis/, manifest.json and report.html
    (and an index.html of every run in the output folder). Frames already rendered
    for the same resolved config are reused, so an interrupted run resumes where it stopped.

    Several configs (or quoted patterns: 'configs/course/*.yaml'), or a config with a sweep:,
    render as one batch with one pool of workers, and outputs/index.json lists every clip.
    """
    from pipeline.config.sweep import ClipError  # a stage's imports wait until its command runs (fast --help)

    clips = _clips(config_files(configs), sets, data_root, skeleton_file, motion_file, warp_keys, fail_fast)
    if dry_run:
        for clip in clips:
            if not isinstance(clip, ClipError):
                _dry_run(clip.loaded, out_dir / clip.folder, workers, force)
        return
    if backend == "local" and len(clips) == 1 and not isinstance(clips[0], ClipError) and not clips[0].folder:
        _render_one(clips[0].loaded, out_dir, workers, threads, force, no_progress)
    else:
        _render_batch(
            clips,
            out_dir,
            workers,
            threads,
            force,
            no_progress,
            fail_fast,
            {"backend": backend, "ray_address": ray_address, "segment_frames": segment_frames},
        )


def _clips(files, sets, data_root, skeleton_file, motion_file, warp_keys, fail_fast: bool) -> list:
    """Every clip the command names, each config expanded by its sweep; with several configs a
    bad one is a failed clip of the batch (with one, or with --fail-fast, its error)."""
    from pipeline.config.sweep import ClipError, expand

    extra = cli_sets(sets, skeleton_file, motion_file, warp_keys)
    clips = []
    for f in files:
        try:
            clips += expand(f, extra, data_root)
        except InputError as exc:
            if len(files) == 1 or fail_fast:
                raise
            clips.append(ClipError(str(f), str(exc)))
    return clips


def _render_one(loaded, out_dir: Path, workers, threads, force: bool, no_progress: bool) -> None:
    from pipeline.jobs import render_job  # a stage's imports wait until its command runs (fast --help)

    with _stopped_runs():
        result = render_job.run(loaded, out_dir, workers, force, show_progress=not no_progress, threads=threads)
    t = result.timings
    click.echo(
        f"{result.out_dir}: {result.frames_total} frames ({result.frames_rendered} rendered, "
        f"{result.frames_skipped} reused) with {result.variant} in {t['total_s']:.1f} s"
    )
    for p in result.outputs:
        click.echo(f"  {p}")
    click.echo(f"  {result.out_dir / 'manifest.json'}")
    click.echo(f"  {result.out_dir / 'report.html'}   (open it in a browser; every run: {out_dir / 'index.html'})")


def _render_batch(
    clips, out_dir: Path, workers, threads, force: bool, no_progress: bool, fail_fast: bool, backend: dict
) -> None:
    from pipeline.jobs.batch import run_batch  # a stage's imports wait until its command runs (fast --help)

    if backend["backend"] == "ray" and importlib.util.find_spec("ray") is None:
        raise InputError("--backend ray needs Ray: pip install 'mocap-pipeline[ray]'")
    with _stopped_runs():
        result = run_batch(clips, out_dir, workers, force, not no_progress, threads, fail_fast, **backend)
    for c in result.clips:
        frames = c.frames
        what = (
            f"{frames.get('total', 0)} frames ({frames.get('rendered', 0)} rendered, {frames.get('reused', 0)} reused)"
        )
        click.echo(f"{c.status:7s} {c.name}: {c.error if c.error else what}")
    click.echo(
        f"{len(result.clips) - len(result.failed)} of {len(result.clips)} clips in {result.seconds:.1f} s "
        f"with {result.variant or 'no renders'}; {result.index}, {result.index.with_suffix('.html')}"
    )
    if result.failed:
        click.echo(f"error: {len(result.failed)} clip(s) failed: {', '.join(c.name for c in result.failed)}", err=True)
        raise click.exceptions.Exit(2)


@contextlib.contextmanager
def _stopped_runs():
    """A stopped or failed run's last words, and its exit status."""
    from pipeline.jobs import render_job  # a stage's imports wait until its command runs (fast --help)

    try:
        yield
    except render_job.Interrupted as exc:
        how = "interrupted" if exc.signum == signal.SIGINT else f"stopped by {signal.Signals(exc.signum).name}"
        click.echo(
            f"{how}: {exc.done} of {exc.total} frames are in {exc.out_dir}; run the same command again to resume",
            err=True,
        )
        raise click.exceptions.Exit(128 + exc.signum) from None
    except render_job.RunFailed as exc:
        click.echo(
            f"error: {exc.why}. {exc.done} of {exc.total} frames are in {exc.out_dir}; "
            "run the same command again to resume",
            err=True,
        )
        raise click.exceptions.Exit(ExitStatus.RUN_FAILED) from None


def _dry_run(loaded, out_dir: Path, workers, force) -> None:
    from ruamel.yaml import YAML  # only --dry-run prints YAML

    from pipeline.jobs import render_job  # a stage's imports wait until its command runs (fast --help)
    from pipeline.jobs.plan import (
        choose_variant_of,
        make_plan,  # a stage's imports wait until its command runs (fast --help)
    )
    from pipeline.jobs.prepare import done_frames, frame_key, plate_to_match
    from pipeline.jobs.sink import GIF_MEMORY_WARNING, gif_frames_bytes
    from pipeline.jobs.workers import FrameFiles

    plan = make_plan(loaded)
    choice = choose_variant_of(loaded)
    files = FrameFiles(out_dir / plan.name / "frames", loaded.config.outputs.frames.exr)
    done = set() if force else done_frames(plan, files, frame_key(plan, choice.variant), plate_to_match(plan, choice))
    buf = io.StringIO()
    yaml = YAML()
    yaml.default_flow_style = None
    yaml.dump(loaded.resolved(), buf)
    click.echo("# resolved config (every default filled in)")
    click.echo(buf.getvalue().rstrip())
    todo = len(plan.frames) - len(done)
    from pipeline.jobs.throughput import samples_per_second

    rate = samples_per_second(choice) if todo else None
    est = plan.estimate_seconds(rate) * todo / max(len(plan.frames), 1) if rate else None
    n_workers = workers or render_job.default_workers()
    o = loaded.config.outputs
    wanted = [
        n
        for n, on in (
            ("mp4", o.video.enabled),
            ("gif", o.gif.enabled),
            ("contact sheet", o.contact_sheet.enabled),
            ("onion skin", o.onion_skin.enabled),
            ("warp curve", o.warp_curve.enabled),
            ("joint speed", o.joint_speed.enabled),
        )
        if on
    ]
    click.echo("# work plan")
    click.echo(f"output:     {out_dir / plan.name}/")
    click.echo(
        f"motion:     {plan.original.n_frames} frames at {plan.original.fps:g} fps -> {plan.n_output} output "
        f"frames at {plan.fps:g} fps ({plan.timemap.curve} warp)"
    )
    click.echo(f"frames:     {len(plan.frames)} selected, {len(done)} already rendered, {todo} to render")
    click.echo(
        f"render:     {plan.resolution[0]}x{plan.resolution[1]}, {plan.config.view.layout}, {plan.settings.spp} spp "
        f"{plan.settings.sampler}, {choice.variant} ({choice.reason}), {n_workers} worker(s)"
    )
    p = plan.job.plate
    click.echo(
        f"background: a plate at {p.spp} spp ({p.reason}; rendered once per machine), frames in windows"
        if p is not None and p.used
        else f"background: full frames ({p.reason if p else 'no plate'})"
    )
    if not todo:
        click.echo("estimate:   nothing to render (every frame is there; --force renders them again)")
    elif est is not None:
        click.echo(f"estimate:   about {est:.0f} s of rendering ({rate / 1e6:.1f} M samples/s on this machine)")
    click.echo(f"outputs:    frames, {', '.join(wanted)}, manifest, report.html")
    n_gif, gif_bytes = gif_frames_bytes(plan)
    if n_gif:
        note = "  (large: see outputs.gif)" if gif_bytes > GIF_MEMORY_WARNING else ""
        click.echo(
            f"memory:     the GIF holds {n_gif} frames, at most {gif_bytes / 1e6:.0f} MB, until it is written{note}"
        )


@click.command()
@(lambda fn: config_options(fn, many=True))
def validate(configs, sets, data_root, skeleton_file, motion_file, warp_keys):
    """Check CONFIG without rendering: keys, types, files, warp and frame range (of every point
    of its sweep, if it has one). Several configs, or quoted patterns ('course/*.yaml'), as for
    render: each is checked, and every bad one is reported (exit 2 if any is)."""
    from pipeline.jobs.plan import check_config  # a stage's imports wait until its command runs (fast --help)

    files = config_files(configs)
    bad = 0
    for f in files:
        try:
            _validate_one(f, cli_sets(sets, skeleton_file, motion_file, warp_keys), data_root, check_config)
        except InputError as exc:
            if len(files) == 1:
                raise
            bad += 1
            click.echo(f"error: {exc}", err=True)
    if bad:
        raise InputError(f"{bad} of {len(files)} configs have errors (above)")


def _validate_one(config, sets, data_root, check_config) -> None:
    from pipeline.config.sweep import expand

    for clip in expand(config, sets, data_root):
        loaded = clip.loaded
        try:
            checked, cfg = check_config(loaded), loaded.config
        except InputError as exc:
            if not clip.folder:
                raise
            raise InputError(f"sweep point {loaded.name}: {exc.message}", exc.path, exc.line, exc.key) from None
        name = f"{clip.folder}/{loaded.name}" if clip.folder else loaded.name
        w, h = cfg.render.resolution
        click.echo(
            f"ok: {loaded.path or 'built-in demo'}: {name}, {len(checked.frames)} frames of "
            f"{checked.n_output} at {checked.fps:g} fps, {cfg.view.layout} {w}x{h}"
        )


@click.command()
@click.option(
    "--markdown", is_flag=True, help="A Markdown table of every key instead (the config reference in docs/configs.md)."
)
def schema(markdown: bool):
    """Print the JSON Schema of run configs (point your editor's YAML support at it)."""

    from pipeline.config.models import Config  # pydantic's models wait until a command runs (fast --help)

    if markdown:
        from pipeline.config.reference import markdown_reference

        click.echo(markdown_reference(), nl=False)
        return
    s = Config.model_json_schema()
    s["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    s["title"] = "mocap-pipeline run config"
    click.echo(json.dumps(s, indent=2))
