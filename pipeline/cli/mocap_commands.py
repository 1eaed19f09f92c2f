"""Commands on motion data: ``export`` (and the time-warp commands)."""

from __future__ import annotations

from pathlib import Path

import click

from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.amc import read_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.motion import DEFAULT_FPS
from pipeline.outputs.joints import UNITS, write_joints

_file = click.Path(path_type=Path, dir_okay=False)


@click.command()
@click.argument("skeleton", type=_file)
@click.argument("motion", type=_file)
@click.option("-o", "--output", type=_file, required=True, help="Output file, .npz or .csv.")
@click.option("--units", type=click.Choice(UNITS), default="file", show_default=True,
              help="Length units: the ASF's own ('file') or metres.")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=DEFAULT_FPS, show_default=True,
              help="Frame rate of the motion (AMC files carry none).")
def export(skeleton: Path, motion: Path, output: Path, units: str, fps: float) -> None:
    """World position of every bone's end point (the root: its position), every frame.

    SKELETON is an ASF file, MOTION an AMC file that uses it.
    """
    skel = read_asf(skeleton)
    mot = read_amc(motion, skel, fps=fps)
    poses = forward_kinematics(mot)
    path = write_joints(poses, output, units)
    click.echo(f"wrote {path} ({mot.n_frames} frames, {skel.n_bones} bones, units {units})")
