"""Phase 3 of a run: the files made from the whole run, once its frames are in.

The plots (drawn while the workers start up, or after the last frame when this process
rendered), the warp's own files, and ``manifest.json`` last: a manifest means a finished run.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from pipeline import atomic
from pipeline.analysis.summary import CONTACTS, KEYS, SUMMARY, analyse, key_rows
from pipeline.jobs.plan import Plan
from pipeline.kinematics.up import UP_AXES
from pipeline.kinematics.fk import forward_kinematics
from pipeline.machine import package_versions
from pipeline.mocap.amc_writer import write_amc
from pipeline.outputs.bvh import write_bvh
from pipeline.outputs.manifest import file_entry, write_manifest
from pipeline.outputs.tables import csv_text, write_tables
from pipeline.render.variant import VariantChoice
from pipeline.timewarp.resample import resample
from pipeline.timewarp.spec import build_timemap, retime
from pipeline.timewarp.timemap import TimeMap


def plots(plan: Plan, fig_dir: Path) -> list[Path]:
    """The warp curve and the joint-speed plot."""
    from pipeline.outputs import figures  # matplotlib's import is over a second; only plots need it

    out = plan.config.outputs
    formats = list(dict.fromkeys(out.figure_formats))
    made = []
    if plan.original.n_frames < 2:  # a still: no time to plot
        return made
    if out.warp_curve.enabled:
        made += figures.write_figure(figures.warp_curve_figure(plan.timemap, f"{plan.name}: time warp"),
                                     fig_dir / "warp_curve", formats)
    if out.joint_speed.enabled:
        po, pw = forward_kinematics(plan.original), forward_kinematics(_fine_warped(plan))
        bone = out.joint_speed.joint or figures.fastest_hand(po)
        labels = plan.config.view.labels
        made += figures.write_figure(
            figures.joint_speed_figure(po, pw, bone, plan.timemap, (labels.original, labels.warped)),
            fig_dir / "joint_speed", formats)
    return made


def _fine_warped(plan: Plan):
    """The warped motion at the input's rate, so its speed curve is as smooth as the original's."""
    if plan.timemap.fps_out >= plan.original.fps:
        return plan.warped
    spec = dataclasses.replace(plan.warp_spec, fps=None)
    timemap: TimeMap = (build_timemap(spec, plan.original) if spec.align_to is None
                        else retime(plan.timemap, 1.0, plan.original.fps))
    return resample(plan.original, timemap, spec.interpolation)


def warp_files(plan: Plan, out_dir: Path) -> list[Path]:
    """The time map as CSV and the warped motion in its own format (AMC, or BVH)."""
    warp_dir = out_dir / "warp"
    atomic.write_text(warp_dir / "timemap.csv", plan.timemap.to_csv())
    if plan.skeleton.bvh is not None:
        motion = write_bvh(plan.warped, warp_dir / "warped.bvh")
    else:
        motion = write_amc(plan.warped, warp_dir / "warped.amc", comment=f"{plan.name}: the warped motion (mocap-pipeline)")
    return [warp_dir / "timemap.csv", motion]


def analysis_files(plan: Plan, out_dir: Path) -> list[Path]:
    """``analysis/contacts.csv`` and ``summary.csv/.md/.tex`` (:mod:`pipeline.analysis.summary`)."""
    if not plan.config.outputs.analysis.enabled:
        return []
    # both at the input's rate, so that speeds, accelerations and jerks compare
    motions = {"original": forward_kinematics(plan.original), "warped": forward_kinematics(_fine_warped(plan))}
    contacts, summary, found = analyse(motions, UP_AXES[plan.up])
    folder = out_dir / "analysis"
    atomic.write_text(folder / "contacts.csv", csv_text(contacts, CONTACTS))
    made = [folder / "contacts.csv", *write_tables(summary, SUMMARY, folder / "summary")]
    made += write_tables(key_rows(plan.timemap), KEYS, folder / "keys")
    return made + _gait(plan, motions, found, out_dir / "figures")


def _gait(plan: Plan, motions: dict, found: dict, fig_dir: Path) -> list[Path]:
    """figures/gait.png: each foot's contacts over time, original above warped."""
    from pipeline.outputs import figures  # matplotlib's import is over a second; only plots need it

    if plan.original.n_frames < 2:
        return []
    fps = {k: p.fps for k, p in motions.items()}
    fig = figures.gait_figure(found, fps, {k: p.n_frames / p.fps for k, p in motions.items()}, f"{plan.name}: foot contacts")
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


def write_run_manifest(plan: Plan, out_dir: Path, choice: VariantChoice, key: str, result) -> Path:
    """``manifest.json``: the resolved config, inputs, versions, frames, time map, timings, outputs."""
    t = result.timings
    data = {
        "name": plan.name,
        "config": plan.loaded.resolved(),
        "config_file": None if plan.loaded.path is None else str(plan.loaded.path),
        "config_hash": plan.loaded.hash(),
        "render_key": key,
        "inputs": [{"path": p, "sha256": h} for p, h in plan.inputs.items()],
        "versions": package_versions(),
        "variant": choice.as_dict(),
        "workers": result.workers,
        "worker_start": result.worker_start,
        "motion": _motion_entry(plan),
        "frames": _frames_entry(plan, out_dir, result),
        "timemap": {"n_input": plan.timemap.n_input, "n_output": plan.timemap.n_output, "curve": plan.timemap.curve,
                    "keys": plan.timemap.keys.tolist()},
        "timings_s": {k: round(v, 4) for k, v in t.items()},
        "seconds_per_frame": round(t["frames_s"] / result.frames_rendered, 4) if result.frames_rendered else None,
        "outputs": [file_entry(p, out_dir) for p in result.outputs],
    }
    return write_manifest(out_dir / "manifest.json", data)


def _motion_entry(plan: Plan) -> dict:
    skel = plan.skeleton
    return {"format": "bvh" if skel.bvh is not None else "asf/amc", "frames": plan.original.n_frames,
            "fps": plan.original.fps, "metres_per_unit": skel.unit_m, "up": plan.up, "notes": list(plan.motion_notes)}


def _frames_entry(plan: Plan, out_dir: Path, result) -> dict:
    return {"count": len(plan.frames), "rendered": result.frames_rendered, "reused": result.frames_skipped,
            "output_length": plan.n_output, "fps": plan.fps, "video_fps": plan.video_fps,
            "resolution": list(plan.resolution), "spp": plan.settings.spp,
            "files": [file_entry(out_dir / "frames" / f"frame_{int(j):05d}.png", out_dir) for j in plan.frames]}
