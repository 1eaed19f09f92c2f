"""Commands on run configs: ``render-frame`` (and the render job's commands)."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import click

from pipeline.config.load import load_config
from pipeline.errors import InputError

log = logging.getLogger(__name__)
_file = click.Path(path_type=Path, dir_okay=False)


def config_options(fn):
    """CONFIG argument plus --set / --data-root / quick motion and warp overrides."""
    fn = click.option("--warp", "warp_keys", multiple=True, metavar="OLD:NEW",
                      help="Shorthand for --set warp.keys=[...]; repeatable.")(fn)
    fn = click.option("--motion", "motion_file", type=_file, help="Shorthand for --set motion.amc=PATH.")(fn)
    fn = click.option("--skeleton", "skeleton_file", type=_file, help="Shorthand for --set motion.asf=PATH.")(fn)
    fn = click.option("--data-root", type=click.Path(path_type=Path, file_okay=False),
                      help="Folder that 'data:' paths point into (default: $MOCAP_DATA or ../shared/mocap).")(fn)
    fn = click.option("--set", "sets", multiple=True, metavar="KEY.PATH=VALUE",
                      help="Override a config value, e.g. --set render.spp=64; repeatable.")(fn)
    fn = click.argument("config", type=_file, required=False)(fn)
    return fn


def load_from_cli(config, sets, data_root, skeleton_file, motion_file, warp_keys):
    extra = list(sets)
    if skeleton_file:
        extra.append(f"motion.asf={skeleton_file.resolve()}")
    if motion_file:
        extra.append(f"motion.amc={motion_file.resolve()}")
    if warp_keys:
        extra.append("warp.keys=[" + ", ".join(f'"{k}"' for k in warp_keys) + "]")
    return load_config(config, extra, data_root)


@click.command("render-frame")
@config_options
@click.option("--frame", "frame_index", type=click.IntRange(min=0), default=None,
              help="Output frame to render (default: the warp's first key, else the middle).")
@click.option("-o", "--output", type=_file, required=True, help="PNG to write (an .exr gets linear half floats).")
@click.option("--no-labels", is_flag=True, help="Leave out titles and frame counters.")
def render_frame(config, sets, data_root, skeleton_file, motion_file, warp_keys, frame_index, output, no_labels):
    """Render one output frame of CONFIG (default: the built-in demo) to an image, for a quick look."""
    from pipeline.jobs.plan import make_plan
    from pipeline.outputs.images import write_exr, write_png
    from pipeline.render.variant import select_variant

    loaded = load_from_cli(config, sets, data_root, skeleton_file, motion_file, warp_keys)
    plan = make_plan(loaded)
    if frame_index is None:
        keys = [new for _, new in plan.timemap.keys[1:-1]] if len(plan.timemap.keys) > 2 else []
        frame_index = int(round(keys[0] * plan.fps / plan.original.fps)) if keys else plan.n_output // 2
    if frame_index >= plan.n_output:
        raise InputError(f"--frame {frame_index} is past the last output frame ({plan.n_output - 1})")
    choice = select_variant(loaded.config.render.variant)
    from pipeline.render.views import FrameRenderer

    t0 = time.perf_counter()
    frame = FrameRenderer(plan).frame(frame_index, labels=not no_labels)
    if output.suffix.lower() == ".exr":
        write_exr(output, frame.linear)
    elif output.suffix.lower() == ".png":
        write_png(output, frame.image)
    else:
        raise InputError(f"expected an output ending in .png or .exr, got {str(output)!r}")
    click.echo(f"wrote {output}: frame {frame_index}/{plan.n_output - 1} of {plan.name}, "
               f"{plan.resolution[0]}x{plan.resolution[1]} at {plan.settings.spp} spp, {choice.variant}, "
               f"{time.perf_counter() - t0:.2f} s")
