"""From a validated config to everything a render needs (no Mitsuba here).

The plan loads the motion, warps it, decides what each output frame shows, builds the capsule
rig, the camera paths and the floor height, picks the frames to render, and computes a
``render_key``: a hash of everything that decides the pixels (resolved config, the bytes of the
input files, the package and Mitsuba versions), stamped into every frame so an interrupted run
can resume and a changed config re-renders.

What each panel shows at output frame ``j``: the warped motion's frame ``j`` and the original
at the same moment of playback (resampled to the output frame rate). When one is shorter, it
holds its last frame.
"""

from __future__ import annotations

import dataclasses
import logging
import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.config.load import LoadedConfig, config_hash, where
from pipeline.config.models import Camera
from pipeline.config.scene_template import SceneTemplate, camera_presets, load_template
from pipeline.errors import InputError
from pipeline.geometry.capsules import CapsuleRig, build_rig, mesh_bounds
from pipeline.geometry.radii import bone_radii
from pipeline.jobs.inputs import display_scale, load_motions, up_axis, warp_of
from pipeline.kinematics.fk import Poses, forward_kinematics
from pipeline.kinematics.up import UP_AXES
from pipeline.machine import package_versions
from pipeline.mocap.motion import Motion
from pipeline.mocap.skeleton import Skeleton
from pipeline.rendering import look
from pipeline.rendering.camera import CameraPath, CameraSpec, camera_paths
from pipeline.rendering.denoise import NO_DENOISER, denoiser_installed
from pipeline.rendering.job import Figure, RenderJob
from pipeline.rendering.plate import plan_plates
from pipeline.rendering.settings import RenderSettings
from pipeline.rendering.variant import VariantChoice, choose_variant
from pipeline.rotations import matrix_to_quat, quat_multiply
from pipeline.timewarp.resample import resample
from pipeline.timewarp.spec import WarpSpec, warp_motion
from pipeline.timewarp.timemap import TimeMap, from_keys, identity

log = logging.getLogger(__name__)

# Raised when the same config renders other pixels (revision 2: a fixed camera frames the whole
# take), so that a run does not resume with frames of before.
RENDER_REVISION = 2


@dataclass(frozen=True)
class Plan:
    loaded: LoadedConfig
    skeleton: Skeleton
    original: Motion
    warped: Motion
    timemap: TimeMap
    warp_spec: WarpSpec
    fps: float
    n_output: int
    frames: NDArray[np.int64]
    job: RenderJob  # what the renderer draws
    resolution: tuple[int, int]
    inputs: dict[str, str]
    render_key: str
    up: str = "y"  # the motion's up axis, y or z
    motion_notes: tuple[str, ...] = ()  # how units and up were decided, for the log and the manifest

    @property
    def scenes(self) -> list[list[Figure]]:
        return self.job.scenes

    @property
    def rig(self) -> CapsuleRig:
        return self.job.rig

    @property
    def cameras(self) -> list[CameraPath]:
        return self.job.cameras

    @property
    def settings(self) -> RenderSettings:
        return self.job.settings

    @property
    def name(self) -> str:
        return self.loaded.name

    @property
    def config(self):
        return self.loaded.config

    @property
    def video_fps(self) -> float:
        out = self.config.outputs.video
        return float(out.fps) if out.fps else self.fps / self.config.frames.stride

    def estimate_seconds(self, samples_per_s: float) -> float:
        """Rough render time of the selected frames at ``samples_per_s`` (this machine's full
        frames, from :func:`pipeline.jobs.throughput.samples_per_second`): with plates, the
        samples of each frame's windows only (the plate, once per machine, is left out)."""
        plate = self.job.plate
        if plate is not None and plate.used:
            pixels = sum(int(w.sizes[self.frames].prod(axis=1).sum()) for w in plate.windows)
        else:
            w, h = self.resolution
            pixels = len(self.frames) * w * h
        return pixels * self.settings.spp / samples_per_s


def _to_display(poses: Poses, scale: float, up: str) -> Poses:
    """Scale lengths and turn a Z-up motion Y-up (the renderer's up)."""
    start, end, q = poses.start * scale, poses.end * scale, poses.orientation
    if up == "z":
        r = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # (x, y, z) -> (x, z, -y)
        start, end = start @ r.T, end @ r.T

        q = quat_multiply(matrix_to_quat(r), q)
    return Poses(poses.skeleton, start, end, q, poses.fps, poses.frame_ids)


def _hold(poses: Poses, n: int) -> Poses:
    """``poses`` padded to ``n`` frames by holding the last one."""
    idx = np.minimum(np.arange(n), poses.n_frames - 1)
    return poses[idx]


def camera_spec(loaded: LoadedConfig) -> CameraSpec:
    """The config's camera: its preset, overridden by the fields the config sets."""
    cam = loaded.config.camera
    presets = camera_presets()
    if cam.preset not in presets:
        raise InputError(
            f"unknown camera preset {cam.preset!r}; expected one of {', '.join(presets)}",
            **where(loaded, "camera", "preset"),
        )
    values = presets[cam.preset] | cam.model_dump(exclude={"preset"}, exclude_none=True)
    return CameraSpec(**Camera.model_validate(values).model_dump())


def choose_variant_of(loaded: LoadedConfig) -> VariantChoice:
    """The Mitsuba variant the config asks for, decided here (probing libLLVM once); an error
    points at ``render.variant``."""
    try:
        return choose_variant(loaded.config.render.variant)
    except InputError as exc:
        raise InputError(exc.message, **where(loaded, "render", "variant")) from None


@dataclass(frozen=True)
class Checked:
    """A config whose inputs are read and whose every value is checked against them: the motion,
    its warp and time maps, the output length and frames, the look and the film. What
    ``validate`` needs; :func:`make_plan` goes on from it to poses, rig and cameras."""

    skeleton: Skeleton
    original: Motion
    inputs: dict[str, str]
    up: str
    up_note: str
    spec: WarpSpec
    warped: Motion
    timemap: TimeMap
    played: dict[str, TimeMap]
    n_output: int
    frames: NDArray[np.int64]
    look: look.Look
    camera: CameraSpec

    @property
    def fps(self) -> float:
        return self.timemap.fps_out


def check_config(loaded: LoadedConfig) -> Checked:
    """Read the config's inputs and check every value against them (see :class:`Checked`)."""
    cfg = loaded.config
    skel, original, inputs = load_motions(loaded)
    up, up_note = up_axis(loaded, original)
    spec, extra = warp_of(loaded, original, UP_AXES[up])
    inputs.update(extra)
    warped, tm = _warp(loaded, original, spec)
    played = {
        "original": tm
        if original.n_frames == 1
        else from_keys([], original.n_frames, fps_in=original.fps, fps_out=tm.fps_out),
        "warped": tm,
    }
    n_output = _output_length(cfg.view, played)
    frames = _frame_selection(loaded, n_output)
    _check_references(loaded, skel, n_output)
    if cfg.render.denoise and not denoiser_installed():
        raise InputError(NO_DENOISER, **where(loaded, "render", "denoise"))
    if cfg.view.radii:
        bone_radii(skel, cfg.view.radii, cfg.view.radius_scale, up_axis=UP_AXES[up])  # names every bone it sets
    _settings(loaded, 1 if cfg.view.layout in ("overlay", "single") else 2)
    return Checked(
        skel,
        original,
        inputs,
        up,
        up_note,
        spec,
        warped,
        tm,
        played,
        n_output,
        frames,
        _look(loaded),
        camera_spec(loaded),
    )


def make_plan(loaded: LoadedConfig, checked: Checked | None = None) -> Plan:
    """Everything a render of ``loaded`` needs (see the module docstring), from its
    :func:`check_config` (made here unless given)."""
    c = checked or check_config(loaded)
    job = _job(loaded, c, _display_poses(loaded, c))
    return Plan(
        loaded=loaded, skeleton=c.skeleton, original=c.original, warped=c.warped, timemap=c.timemap,
        warp_spec=c.spec, fps=c.fps, n_output=c.n_output, frames=c.frames, job=job,
        resolution=tuple(loaded.config.render.resolution), inputs=c.inputs,
        render_key=_render_key(loaded, c.inputs), up=c.up, motion_notes=_notes(c.skeleton, c.up_note),
    )  # fmt: skip


def _display_poses(loaded: LoadedConfig, c: Checked) -> dict[str, Poses]:
    """Both motions as played, in display metres, Y up, ``n_output`` frames each."""
    scale = display_scale(loaded, c.skeleton)
    shown = {"original": resample(c.original, c.played["original"]), "warped": c.warped}
    return {k: _hold(_to_display(forward_kinematics(m), scale, c.up), c.n_output) for k, m in shown.items()}


def _job(loaded: LoadedConfig, c: Checked, poses: dict[str, Poses]) -> RenderJob:
    """What the renderer draws: scenes, rig, floor, cameras, look, film, frames and plates."""
    cfg, scale = loaded.config, display_scale(loaded, c.skeleton)
    scenes = _scenes(cfg.view, poses, c.played, c.n_output)
    radii = bone_radii(c.skeleton, cfg.view.radii, cfg.view.radius_scale, up_axis=UP_AXES[c.up]) * scale
    # capsule ends buried in joints are left open unless a figure is drawn see-through
    see_through = any(p.opacity < 1.0 for sc in scenes for p in sc)
    rig = build_rig(c.skeleton, radii, cfg.view.joint_scale, see_through=see_through)
    settings = _settings(loaded, len(scenes))
    take = take_bounds(c.original, rig, scale, c.up)
    ground, cameras = _cameras(loaded, poses, scenes, rig, c.fps, settings, take)
    job = RenderJob(
        scenes=scenes, rig=rig, ground=ground, cameras=cameras, look=c.look, settings=settings, fps=c.fps,
        n_output=c.n_output, frames=c.frames, key_frames=tuple(float(at) for _, at in c.timemap.key_frames()),
        seed=cfg.render.seed, denoise=cfg.render.denoise, counter=cfg.view.labels.counter,
    )  # fmt: skip
    return dataclasses.replace(job, plate=plan_plates(job, cfg.render.plate))


def _warp(loaded: LoadedConfig, original: Motion, spec: WarpSpec) -> tuple[Motion, TimeMap]:
    """The warped motion and its time map; a bad warp key's error points at its line. A
    one-frame motion is a still: it renders as it is, whatever the warp says."""
    if original.n_frames == 1:
        if not spec.is_identity:
            log.warning("%s: the motion has one frame (a still); the warp is not applied", loaded.name)
        return original, identity(1, original.fps)
    try:
        return warp_motion(original, spec)
    except InputError as exc:
        if exc.path is None:
            raise InputError(
                exc.message, **where(loaded, *_warp_key_of(exc.message, loaded.config.warp.keys))
            ) from None
        raise


def _frame_selection(loaded: LoadedConfig, n_output: int) -> NDArray[np.int64]:
    """The output frames the config's ``frames`` range picks."""
    f = loaded.config.frames
    stop = n_output if f.stop is None else f.stop
    if f.start >= n_output:
        raise InputError(
            f"frames.start {f.start} is past the last output frame ({n_output - 1})", **where(loaded, "frames", "start")
        )
    if stop > n_output:
        raise InputError(
            f"frames.stop {stop} is past the end of the output ({n_output} frames)", **where(loaded, "frames", "stop")
        )
    return np.arange(f.start, stop, f.stride, dtype=np.int64)


def _output_length(view, played: dict[str, TimeMap]) -> int:
    """Output frames of the clip: the shown motion's own in ``single``; else the longer of the
    two (the shorter one holds its last pose)."""
    if view.layout == "single":
        return played[view.show].n_output
    return max(tm.n_output for tm in played.values())


def _scenes(view, poses: dict[str, Poses], played: dict[str, TimeMap], n_output: int) -> list[list[Figure]]:
    """The layout's scenes: side by side, two of one figure; overlay, one of two; single, one of one."""
    j = np.arange(n_output)

    def figure(key: str, opacity: float = 1.0) -> Figure:
        tm = played[key]
        return Figure(
            key,
            getattr(view.labels, key),
            getattr(view.colors, key),
            opacity,
            poses[key],
            tm.times[np.minimum(j, tm.n_output - 1)],
            j >= tm.n_output,
        )

    if view.layout == "side_by_side":
        return [[figure("original")], [figure("warped")]]
    if view.layout == "overlay":
        return [[figure("original", view.overlay_opacity), figure("warped")]]
    return [[figure(view.show)]]


def _settings(loaded: LoadedConfig, n_scenes: int) -> RenderSettings:
    """Render settings of one scene: the frame's width shared out between the scenes."""
    r = loaded.config.render
    w, h = r.resolution
    panel_w = w // n_scenes
    if panel_w % 2:
        raise InputError(
            f"render.resolution width {w} splits into panels of odd width {panel_w}; use a multiple of 4",
            **where(loaded, "render", "resolution"),
        )
    return RenderSettings(panel_w, h, r.spp, r.integrator, r.max_depth, r.sampler)


Box = tuple[NDArray[np.float64], NDArray[np.float64]]  # (lo, hi) corners, (3,) each


def _cameras(
    loaded: LoadedConfig,
    poses: dict[str, Poses],
    scenes: list[list[Figure]],
    rig: CapsuleRig,
    fps: float,
    settings: RenderSettings,
    take: Box,
) -> tuple[float, list[CameraPath]]:
    """The floor's height and a camera path per scene.

    A camera that stays put (``fixed``, ``orbit``) frames ``take``, the box of the whole input
    motion, not the shown frames: so every warp of one take is seen from the same place (clips
    of a sweep line up, and share their background plate). The floor is under the lowest point
    of the take and of both motions as played, whichever is shown, so no warped pose sinks into
    it and showing the other one does not move it."""
    bounds_of = {k: mesh_bounds(rig, p) for k, p in poses.items()}
    ground = float(min(take[0][1], *(b[0][1] for b in bounds_of.values())))  # the display is Y-up (_to_display)
    roots = [np.mean([p.poses.root_position for p in sc], axis=0) for sc in scenes]
    bounds = [
        (np.min([bounds_of[p.key][0] for p in sc], axis=0), np.max([bounds_of[p.key][1] for p in sc], axis=0))
        for sc in scenes
    ]
    spec = camera_spec(loaded)
    if spec.mode in ("fixed", "orbit"):
        bounds = [take] * len(scenes)
    reach = max(_reach(p.poses, rig) for sc in scenes for p in sc)
    return ground, camera_paths(
        spec, roots, bounds, reach, fps, settings.width / settings.height, shared=len(scenes) > 1
    )


def take_bounds(original: Motion, rig: CapsuleRig, scale: float, up: str, chunk: int = 4096) -> Box:
    """``(lo, hi)`` (3,) display-space box of the mesh over every input frame of ``original``,
    ``chunk`` frames at a time (a long take's poses would not fit in memory at once)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for a in range(0, original.n_frames, chunk):
        channels = original.channels[a : a + chunk].copy()
        channels.setflags(write=False)
        part = Motion(
            original.skeleton, channels, original.frame_ids[a : a + chunk].copy(), original.fps, original.source
        )
        b = mesh_bounds(rig, _to_display(forward_kinematics(part), scale, up))
        lo, hi = np.minimum(lo, b[0]), np.maximum(hi, b[1])
    return lo, hi


def _notes(skel: Skeleton, up_note: str) -> tuple[str, ...]:
    """What was guessed about the motion (a BVH's unit, its up axis)."""
    return tuple(n for n in (skel.bvh.unit_note if skel.bvh is not None else "", up_note) if n)


def _render_key(loaded: LoadedConfig, inputs: dict[str, str]) -> str:
    """What decides the pixels of a frame: not the outputs, the checks, the name or which frames are picked."""
    key_data = {k: val for k, val in loaded.resolved().items() if k not in ("outputs", "check", "name", "frames")}
    key_data["inputs"] = sorted(inputs.values())
    key_data["versions"] = _versions()
    key_data["revision"] = RENDER_REVISION
    return config_hash(key_data)


def _warp_key_of(message: str, keys) -> tuple:
    """The config key an error about the warp is about: the warp key it names first (``warp
    key 160:150 ...``), so that the message points at that key's line; else ``warp``."""
    m = re.match(r"warp key (\d+):(\d+)", message)
    if m:
        named = (int(m.group(1)), int(m.group(2)))
        for i, k in enumerate(keys):
            if tuple(k) == named:
                return "warp", "keys", i
    return ("warp",)


def _look(loaded: LoadedConfig) -> look.Look:
    """The scene template with its overrides; an error in an override points at its line."""
    scene = loaded.config.scene
    try:
        return to_look(load_template(scene.template, scene.overrides, loaded.base))
    except InputError as exc:
        if exc.path is not None or not (exc.key or "").startswith("scene."):
            raise
        raise InputError(exc.message, **where(loaded, *_key_path(exc.key))) from None


def to_look(t: SceneTemplate) -> look.Look:
    """The renderer's frozen description of a validated template."""
    env, g = t.environment, t.ground
    return look.Look(
        environment=look.Environment(look.Sky(**env.sky.model_dump()), look.Sun(**env.sun.model_dump()), env.exposure),
        ground=look.Ground(g.pattern, tuple(g.colors), g.tile, g.line_width, g.size),
        material=look.Material(**t.material.model_dump()),
        background=t.background,
    )


def _key_path(dotted: str) -> tuple:
    """``"scene.overrides.ground.pattern"`` -> its parts (list indices as ints)."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"\.|\[|\]\.?", dotted) if p)


def _check_references(loaded: LoadedConfig, skel, n_output: int) -> None:
    """Values that name a bone or an output frame must name one that exists, so that
    ``validate`` says so, not a render minutes later."""
    joint = loaded.config.outputs.joint_speed.joint
    if joint is not None and joint not in skel.bone_names:
        raise InputError(
            f"unknown bone {joint!r}; expected one of the skeleton's: {', '.join(skel.bone_names[:12])}"
            f"{' ...' if len(skel.bone_names) > 12 else ''}",
            **where(loaded, "outputs", "joint_speed", "joint"),
        )
    for foot, bones in (loaded.config.outputs.analysis.feet or {}).items():
        for i, bone in enumerate(bones):
            if bone not in skel.bone_names:
                raise InputError(
                    f"unknown bone {bone!r} for foot {foot!r}; expected one of the skeleton's: "
                    f"{', '.join(skel.bone_names[:12])}{' ...' if len(skel.bone_names) > 12 else ''}",
                    **where(loaded, "outputs", "analysis", "feet", foot, i),
                )
    for i, j in enumerate(loaded.config.check.frames or ()):
        if j >= n_output:
            raise InputError(
                f"check frame {j} is outside the output (frames 0..{n_output - 1})",
                **where(loaded, "check", "frames", i),
            )


def _reach(poses: Poses, rig: CapsuleRig) -> float:
    """Radius around the root that holds the figure in every frame, metres."""
    d = np.linalg.norm(poses.end - poses.root_position[:, None], axis=-1).max()
    return float(d + max(rig.radii.max(initial=0.0), rig.joint_radii.max(initial=0.0)))


def _versions() -> dict[str, str]:
    """The versions that decide the pixels (part of the render key)."""
    v = package_versions()
    return {"pipeline": v.get("mocap-pipeline", "?"), "mitsuba": v["mitsuba"], "drjit": v["drjit"]}
