"""Onion skin: several poses of a motion in one still, the earlier ones fading (a classic motion
figure). Each pose is its own mesh with a see-through material (later poses more opaque); the
original and the warped motion are drawn side by side with the same camera, at the same output
frames, so the figure shows where the warp moved the action. A motion on the spot is spread
sideways (a strobe figure) so its poses do not pile up."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from pipeline.clock import Spent, now
from pipeline.geometry.capsules import mesh_bounds, rig_mesh
from pipeline.kinematics.fk import Poses
from pipeline.raster.compose import hstack
from pipeline.raster.srgb import linear_to_srgb8
from pipeline.raster.text import label_panel
from pipeline.rendering.camera import CameraSpec, camera_paths
from pipeline.rendering.denoise import denoise
from pipeline.rendering.job import RenderJob
from pipeline.rendering.renderer import SceneRenderer
from pipeline.rendering.scene import MeshSpec
from pipeline.rendering.settings import RenderSettings
from pipeline.rendering.views import Frame


def strobe_offsets(job: RenderJob, frames: NDArray[np.int64], camera: CameraSpec) -> NDArray[np.float64]:
    """``(K, 3)`` sideways offsets of the poses: none when the figure travels across the view by
    at least its own width; otherwise the poses are spread along the camera's right axis (a
    strobe figure), so a motion on the spot does not pile up into one silhouette."""
    az = np.deg2rad(camera.azimuth)
    right = np.array([np.cos(az), 0.0, -np.sin(az)])  # horizontal, perpendicular to the view
    poses = [p.poses[frames] for scene in job.scenes for p in scene]
    width = max(float(np.ptp(ps.end[:, :, :] @ right, axis=1).max()) for ps in poses)
    travel = max(float(np.ptp(ps.root_position @ right)) for ps in poses)
    if travel >= width:
        return np.zeros((len(frames), 3))
    step = 0.75 * width
    return (np.arange(len(frames)) - (len(frames) - 1) / 2)[:, None] * step * right[None]


def _shifted(poses, shift):
    return Poses(
        poses.skeleton,
        poses.start + shift[:, None],
        poses.end + shift[:, None],
        poses.orientation,
        poses.fps,
        poses.frame_ids,
    )


def onion_frames(job: RenderJob, n_poses: int) -> NDArray[np.int64]:
    """Output frames to draw: evenly spaced over the rendered range, with the nearest one moved
    onto each warp key's output frame (so the key pose, e.g. the punch, is in the figure)."""
    lo, hi = int(job.frames[0]), int(job.frames[-1])
    frames = np.linspace(lo, hi, n_poses).round().astype(np.int64)
    for at in job.key_frames:
        j = int(round(at))  # the output frame showing the key's input frame
        if lo < j < hi:
            frames[np.argmin(np.abs(frames - j))] = j
    return np.unique(frames)


def onion_skin(
    job: RenderJob, n_poses: int, resolution: tuple[int, int], spp: int, camera: CameraSpec, fade: str = "tint"
) -> Frame:
    """The still, one panel per motion the job shows: ``.image`` is ``(H, W, 3)`` uint8;
    ``.update`` counts building the scene and posing it.

    ``fade="tint"`` draws earlier poses opaque in paler colours (clean at low spp);
    ``"transparent"`` makes them see-through instead (needs several times the samples).
    """
    frames = onion_frames(job, n_poses)
    panels = [p for scene in job.scenes for p in scene]
    w, h = resolution
    pw = w // len(panels)
    settings = RenderSettings(pw, h, spp, job.settings.integrator, job.settings.max_depth, job.settings.sampler)
    ramp = np.linspace(0.25, 1.0, len(frames))
    opacity = ramp if fade == "transparent" else np.ones(len(frames))
    tint = np.ones(len(frames)) if fade == "transparent" else ramp
    shift = strobe_offsets(job, frames, camera)
    posed = {p.key: _shifted(p.poses[frames], shift) for p in panels}
    rig = job.rig.closed() if fade == "transparent" else job.rig  # see-through poses show their insides
    bounds = [mesh_bounds(rig, posed[p.key]) for p in panels]
    spec = dataclasses.replace(camera, mode="fixed", distance=None, target_height=None)
    roots = [posed[p.key].root_position for p in panels]
    cams = camera_paths(spec, roots, bounds, 1.0, job.fps, pw / h, shared=True)
    images, linear, r = [], [], None
    rendering = scene = Spent()
    for p, cam in zip(panels, cams):
        mark = now()
        colors = [tuple(float(1.0 - t * (1.0 - c)) for c in p.color) for t in tint]  # towards white
        if r is None:  # one scene for every panel: the next one only recolours and moves the poses
            meshes = [
                MeshSpec(f"pose{k}", rig.faces, rig.n_vertices, colors[k], float(opacity[k]))
                for k in range(len(frames))
            ]
            r = SceneRenderer(job.look, meshes, settings, job.ground, cam.fov, cam.orthographic)
        else:
            r.set_colors(colors)
        pos, nrm = rig_mesh(rig, posed[p.key])
        r.update(list(zip(pos, nrm)), cam.origin[0], cam.target[0], cam.up, cam.half_height)
        scene += Spent.since(mark)
        lin, spent = r.render_timed(job.seed)
        rendering += spent
        if job.denoise:  # as the frames are (see-through poses need it most)
            lin = denoise(lin)
        linear.append(lin)
        seconds = f"{frames[0] / job.fps:.2f}-{frames[-1] / job.fps:.2f} s"
        span = f"frames {frames[0]}-{frames[-1]} ({seconds}), {len(frames)} poses"
        images.append(label_panel(linear_to_srgb8(lin), p.title, span))
    return Frame(linear, hstack(images), rendering, scene)
