"""Phase 3 of a run: the files made from the whole run, once its frames are in.

The plots (drawn while the workers start up, or after the last frame when this process
rendered), the warp's own files, and ``manifest.json`` last: a manifest means a finished run.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
from pathlib import Path

from pipeline import atomic
from pipeline.analysis.summary import CONTACTS, KEYS, SUMMARY, Analysis, analyse, key_rows
from pipeline.jobs.plan import Plan
from pipeline.kinematics.fk import Poses, forward_kinematics
from pipeline.kinematics.up import UP_AXES
from pipeline.machine import package_versions
from pipeline.mocap.amc_writer import write_amc
from pipeline.outputs import pages
from pipeline.outputs.bvh import write_bvh
from pipeline.outputs.manifest import MANIFEST, file_entry, write_manifest
from pipeline.outputs.tables import csv_text, write_tables
from pipeline.rendering.plate import PLATE_STRIPS
from pipeline.rendering.variant import VariantChoice
from pipeline.timewarp.resample import resample
from pipeline.timewarp.spec import build_timemap, retime
from pipeline.timewarp.timemap import TimeMap

log = logging.getLogger(__name__)


def plots(plan: Plan, fig_dir: Path) -> list[Path]:
    """The warp curve and the joint-speed plot (with each motion's foot contacts below it)."""
    from pipeline.outputs import figures  # matplotlib's import is over a second; only plots need it

    out = plan.config.outputs
    formats = list(dict.fromkeys(out.figure_formats))
    made = []
    if plan.original.n_frames < 2:  # a still: no time to plot
        return made
    if out.warp_curve.enabled:
        made += figures.write_figure(
            figures.warp_curve_figure(plan.timemap, f"{plan.name}: time warp"), fig_dir / "warp_curve", formats
        )
    if out.joint_speed.enabled:
        motions, found = analysed(plan)
        po, pw = motions["original"], motions["warped"]
        bone = out.joint_speed.joint or figures.fastest_hand(po)
        labels = plan.config.view.labels
        fig = figures.joint_speed_figure(po, pw, bone, plan.timemap, (labels.original, labels.warped), found)
        made += figures.write_figure(fig, fig_dir / "joint_speed", formats)
    return made


def analysed(plan: Plan) -> tuple[dict[str, Poses], Analysis]:
    """FK of the original and the warped motion, both at the input's rate so that speeds,
    accelerations and jerks compare, and what :func:`~pipeline.analysis.summary.analyse` finds."""
    motions = {"original": forward_kinematics(plan.original), "warped": forward_kinematics(_fine_warped(plan))}
    return motions, analyse(motions, UP_AXES[plan.up], plan.config.outputs.analysis.feet)


def _fine_warped(plan: Plan):
    """The warped motion at the input's rate, so its speed curve is as smooth as the original's."""
    if plan.timemap.fps_out >= plan.original.fps:
        return plan.warped
    spec = dataclasses.replace(plan.warp_spec, fps=None)
    timemap: TimeMap = (
        build_timemap(spec, plan.original) if spec.align_to is None else retime(plan.timemap, 1.0, plan.original.fps)
    )
    return resample(plan.original, timemap, spec.interpolation)


def warp_files(plan: Plan, out_dir: Path) -> list[Path]:
    """The time map as CSV and the warped motion in its own format (AMC, or BVH)."""
    warp_dir = out_dir / "warp"
    atomic.write_text(warp_dir / "timemap.csv", plan.timemap.to_csv())
    if plan.skeleton.bvh is not None:
        motion = write_bvh(plan.warped, warp_dir / "warped.bvh")
    else:
        motion = write_amc(
            plan.warped, warp_dir / "warped.amc", comment=f"{plan.name}: the warped motion (mocap-pipeline)"
        )
    return [warp_dir / "timemap.csv", motion]


def analysis_files(plan: Plan, out_dir: Path) -> list[Path]:
    """``analysis/contacts.csv``, ``summary`` and ``keys`` tables (:mod:`pipeline.analysis.summary`)
    and ``figures/gait``."""
    if not plan.config.outputs.analysis.enabled:
        return []
    motions, found = analysed(plan)
    if not found.feet:
        log.warning(
            "%s: no foot bones found by name (foot, toe, ankle with a side); "
            "name them in outputs.analysis.feet for contacts",
            plan.name,
        )
    folder = out_dir / "analysis"
    atomic.write_text(folder / "contacts.csv", csv_text(found.contact_rows, CONTACTS))
    made = [folder / "contacts.csv", *write_tables(found.summary_rows, SUMMARY, folder / "summary")]
    made += write_tables(key_rows(plan.timemap), KEYS, folder / "keys")
    return made + _gait(plan, motions, found, out_dir / "figures")


def _gait(plan: Plan, motions: dict[str, Poses], found: Analysis, fig_dir: Path) -> list[Path]:
    """figures/gait: each foot's contacts over time, original above warped."""
    from pipeline.outputs import figures  # matplotlib's import is over a second; only plots need it

    if plan.original.n_frames < 2:
        return []
    fig = figures.gait_figure(
        found,
        {k: p.fps for k, p in motions.items()},
        {k: p.n_frames / p.fps for k, p in motions.items()},
        f"{plan.name}: foot contacts",
    )
    return figures.write_figure(fig, fig_dir / "gait", list(dict.fromkeys(plan.config.outputs.figure_formats)))


def after_frames(plan: Plan, out_dir: Path, sink, made: list[Path]) -> list[Path]:
    """The files made once every frame of a clip is in: the sink's (MP4, GIF, contact sheet),
    ``made`` (plots, a reused onion skin), the warp's files and the analysis; their paths, in
    the manifest's order."""
    return sink.finish() + made + warp_files(plan, out_dir) + analysis_files(plan, out_dir)


def after_frames_with_plots(plan: Plan, out_dir: Path, sink, onion: Path | None) -> list[Path]:
    """:func:`after_frames` drawing the plots now (a batch's or Ray's clip, once its frames are
    in); ``onion``: an onion-skin still the sink did not write, to list first."""
    return after_frames(plan, out_dir, sink, ([onion] if onion else []) + plots(plan, out_dir / "figures"))


def _plate_entry(plan: Plan, result) -> dict | None:
    """The plan's plate decision, with how many plate strips this run rendered (of
    :data:`~pipeline.rendering.plate.PLATE_STRIPS` a plate; the others were read from the store)
    and what the plates took, rendered or read (on Ray, the tasks' counts are not gathered)."""
    if plan.job.plate is None:
        return None
    out = plan.job.plate.as_dict()
    if out["used"] and result.strips_rendered is not None:
        out.update(
            strips=PLATE_STRIPS,
            strips_rendered=result.strips_rendered,
            seconds=round(result.timings.get("plate_s", 0.0), 3),
        )
    return out


def write_run_manifest(plan: Plan, out_dir: Path, choice: VariantChoice, key: str, result) -> Path:
    """``manifest.json``: the resolved config, inputs, versions, frames, time map, timings, outputs."""
    t = result.timings
    data = {
        "name": plan.name,
        "command": list(sys.argv),
        "config": plan.loaded.resolved(),
        "config_file": None if plan.loaded.path is None else str(plan.loaded.path),
        "config_hash": plan.loaded.hash(),
        "render_key": key,
        "inputs": [{"path": p, "sha256": h} for p, h in plan.inputs.items()],
        "versions": package_versions(),
        "variant": choice.as_dict(),
        "plate": _plate_entry(plan, result),
        "workers": result.workers,
        "worker_start": result.worker_start,
        "motion": _motion_entry(plan),
        "frames": _frames_entry(plan, out_dir, result),
        "timemap": {
            "n_input": plan.timemap.n_input,
            "n_output": plan.timemap.n_output,
            "curve": plan.timemap.curve,
            "keys": plan.timemap.keys.tolist(),
        },
        "timings_s": {k: round(v, 4) for k, v in t.items()},
        "seconds_per_frame": round(t["frames_s"] / result.frames_rendered, 4) if result.frames_rendered else None,
        "outputs": [file_entry(p, out_dir) for p in result.outputs],
    }
    data["outputs"].append(file_entry(pages.write_report(out_dir, data), out_dir))  # a view of what the run made
    return write_manifest(out_dir / MANIFEST, data)


def _motion_entry(plan: Plan) -> dict:
    skel = plan.skeleton
    return {
        "format": "bvh" if skel.bvh is not None else "asf/amc",
        "frames": plan.original.n_frames,
        "fps": plan.original.fps,
        "metres_per_unit": skel.unit_m,
        "up": plan.up,
        "notes": list(plan.motion_notes),
    }


def _frames_entry(plan: Plan, out_dir: Path, result) -> dict:
    return {
        "count": len(plan.frames),
        "rendered": result.frames_rendered,
        "reused": result.frames_skipped,
        "output_length": plan.n_output,
        "fps": plan.fps,
        "video_fps": plan.video_fps,
        "resolution": list(plan.resolution),
        "spp": plan.settings.spp,
        "files": [file_entry(out_dir / "frames" / f"frame_{int(j):05d}.png", out_dir) for j in plan.frames],
    }
