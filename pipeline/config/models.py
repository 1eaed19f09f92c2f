"""The run config: one model per section. ``mocap schema`` prints it as JSON Schema.

Every section is optional (defaults in the field descriptions); unknown keys are errors. See
``configs/demo.yaml`` for a complete example and docs/configs.md for a reference of every key.
"""

from __future__ import annotations

import copy
import math
from typing import Annotated, Literal

from pydantic import AfterValidator, Field, PositiveFloat, create_model, field_validator, model_validator

from pipeline import limits
from pipeline.colors import RGB, parse_color
from pipeline.config.base import Model
from pipeline.config.warp_model import WarpConfig
from pipeline.mocap.bvh import UNITS_M
from pipeline.names import check_name


def _even_size(v: tuple[int, int]) -> tuple[int, int]:
    """Image sizes are even (H.264's 4:2:0 needs it), at least 16 pixels each way and at most
    the limits of :mod:`pipeline.limits`."""
    w, h = v
    if w < 16 or h < 16 or w % 2 or h % 2:
        raise ValueError("expected an even width and height of at least 16 pixels (H.264 needs even sizes)")
    if max(w, h) > limits.IMAGE_SIDE or w * h > limits.IMAGE_PIXELS:
        raise ValueError(f"expected at most {limits.IMAGE_SIDE} pixels either way and {limits.IMAGE_PIXELS} in all")
    return v


def _samples_fit(resolution: tuple[int, int], spp: int) -> None:
    """One render call traces width x height x spp samples, which Dr.Jit indexes with 32 bits."""
    n = resolution[0] * resolution[1] * spp
    if n > limits.SAMPLES:
        raise ValueError(
            f"{resolution[0]}x{resolution[1]} at {spp} spp is {n} samples a frame; expected at most "
            f"{limits.SAMPLES}: lower the spp or the resolution"
        )


FrameNumber = Annotated[int, Field(ge=0, le=limits.FRAMES)]
FootLabel = Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_-]{0,31}$")]  # a row of the gait figure


Resolution = Annotated[tuple[int, int], AfterValidator(_even_size)]


def _enabled(v):
    """``key: false`` / ``key: true`` as a shorthand for ``{enabled: ...}``."""
    return {"enabled": v} if isinstance(v, bool) else v


class MotionConfig(Model):
    """The motion to show: a BVH file, or an ASF skeleton and an AMC motion."""

    bvh: str | None = Field(
        None, description="BVH file (skeleton and motion in one), in the same forms as asf; leave asf and amc unset."
    )
    asf: str | None = Field(
        None,
        description="Skeleton file: a path relative to the config, 'data:REL' under the data root, or 'builtin:demo' "
        "(the default without bvh).",
    )
    amc: str | None = Field(None, description="Motion file, same forms as asf; a .bvh here with no asf is read as bvh.")
    fps: PositiveFloat | None = Field(
        None,
        description="Frame rate. AMC files do not say (default: 120, CMU's rate); a BVH's Frame Time gives it unless "
        "this is set.",
    )
    units: Literal[("auto", *UNITS_M)] | PositiveFloat = Field(
        "auto",
        description="Metres per length unit, or a unit's name (cmu: 1/0.45 in). auto reads the ASF's :units, or "
        "guesses a BVH's from the rest pose's size (the log and the manifest say what it guessed).",
    )
    up: Literal["auto", "y", "z"] = Field(
        "auto",
        description="The motion's up axis; auto: y for ASF/AMC (the Acclaim convention), guessed from the frames for "
        "BVH.",
    )

    @model_validator(mode="before")
    @classmethod
    def _one_source(cls, data):
        """bvh, or asf and amc (each builtin:demo unless given); a .bvh as amc alone is bvh."""
        if not isinstance(data, dict):
            return data
        d = dict(data)
        if d.get("bvh") is None and d.get("asf") is None and str(d.get("amc") or "").lower().endswith(".bvh"):
            d["bvh"], d["amc"] = d["amc"], None
        if d.get("bvh") is not None:
            if d.get("asf") is not None or d.get("amc") is not None:
                raise ValueError(
                    "give bvh, or asf and amc, not both (on the command line, --motion FILE.bvh "
                    "replaces them, or --set motion.asf=null --set motion.amc=null)"
                )
        else:
            d["asf"], d["amc"] = d.get("asf") or "builtin:demo", d.get("amc") or "builtin:demo"
        return d

    @property
    def is_bvh(self) -> bool:
        return self.bvh is not None


class Labels(Model):
    """Titles and frame counters drawn on the frames."""

    original: str = Field("original", description="Title of the original motion's panel.")
    warped: str = Field("warped", description="Title of the warped motion's panel.")
    counter: bool = Field(True, description="Draw a frame counter in each panel.")


class Colors(Model):
    """Skeleton colours."""

    original: RGB = Field(
        (0.23, 0.45, 0.80), description="Colour of the original skeleton: '#rrggbb' (sRGB) or linear RGB numbers."
    )
    warped: RGB = Field((0.90, 0.52, 0.16), description="Colour of the warped skeleton.")

    @field_validator("original", "warped", mode="before")
    @classmethod
    def _c(cls, v):
        return parse_color(v)


class ViewConfig(Model):
    """What the frames show."""

    layout: Literal["side_by_side", "overlay", "single"] = Field(
        "side_by_side", description="Two panels, both motions in one scene, or one motion."
    )
    show: Literal["original", "warped"] = Field("warped", description="Which motion a 'single' layout shows.")
    labels: Labels = Field(default_factory=Labels)
    colors: Colors = Field(default_factory=Colors)
    overlay_opacity: float = Field(0.5, gt=0, le=1, description="Opacity of the original in the overlay layout.")
    radius_scale: PositiveFloat = Field(1.0, description="Scales every default capsule radius.")
    radii: dict[str, PositiveFloat] = Field(
        default_factory=dict, description="Radius in metres by bone name or pattern, e.g. {'*finger*': 0.008}."
    )
    joint_scale: float = Field(
        1.15, ge=0, le=3, description="Joint spheres relative to the thickest bone meeting there; 0 for none."
    )


class Camera(Model):
    """A camera, whole: the one place its defaults and ranges live. A preset of
    scenes/cameras.yaml is a partial one; ``camera:`` in a config picks a preset and overrides it."""

    mode: Literal["fixed", "track", "orbit"] = Field(
        "fixed", description="fixed: frames the whole clip; track: follows the root (smoothed); orbit: circles it."
    )
    projection: Literal["perspective", "orthographic"] = Field(
        "perspective", description="Perspective, or orthographic (the view height then fits the subject times margin)."
    )
    fov: float = Field(30.0, ge=1, le=120, description="Vertical field of view, degrees.")
    azimuth: float = Field(
        35.0, description="Degrees around the up axis, 0 = from +Z (the front of a CMU figure), 90 = from +X."
    )
    elevation: float = Field(12.0, ge=-10, le=90, description="Degrees above the horizon.")
    distance: PositiveFloat | None = Field(
        None, description="Metres from the target; default: what frames the subject."
    )
    smoothing: float = Field(0.5, ge=0, description="track: Gaussian smoothing of the followed root, seconds.")
    orbit: float = Field(360.0, description="orbit: degrees turned over the clip.")
    margin: float = Field(1.08, ge=1, le=5, description="Framing margin (1 = tight).")
    target_height: float | None = Field(
        None, description="Height the camera looks at, metres; default: the subject's centre."
    )


def _overrides_of(model: type[Model]) -> dict:
    """Every field of ``model`` as an optional override: the same type and range, default None."""
    fields = {}
    for name, info in model.model_fields.items():
        override = copy.copy(info)
        override.default = None
        override.annotation = info.annotation | None
        fallback = "its own default" if info.default is None else repr(info.default)
        override.description = f"{info.description} Unset: the preset's value, else {fallback}."
        fields[name] = (override.annotation, override)
    return fields


CameraConfig = create_model(
    "CameraConfig",
    __base__=Model,
    __doc__="The camera. A preset (scenes/cameras.yaml) gives the defaults; any field overrides it.",
    preset=(
        str,
        Field(
            "three_quarter",
            description="A preset of scenes/cameras.yaml: front, three_quarter, side, "
            "top, follow, follow_side, turntable, blueprint.",
        ),
    ),
    **_overrides_of(Camera),
)


class SceneConfig(Model):
    """Lights, ground and backdrop: a template of scenes/ and overrides of its keys."""

    template: str = Field("studio", description="A template of scenes/ (studio, white, grid) or a path to one.")
    overrides: dict = Field(
        default_factory=dict, description="Nested keys merged into the template, e.g. {ground: {pattern: grid}}."
    )


class RenderConfig(Model):
    """How frames are rendered."""

    resolution: Resolution = Field(
        (1280, 360), description="Width and height of an output frame in pixels (even); side_by_side splits the width."
    )
    spp: int = Field(
        8,
        ge=1,
        le=65536,
        description="Samples per pixel (with multijitter, 8 is clean enough for a clip; docs/performance.md measures "
        "it).",
    )
    sampler: Literal["multijitter", "ldsampler", "stratified", "independent"] = Field(
        "multijitter",
        description="Sample pattern: multijitter and ldsampler are much less noisy than independent at the same cost.",
    )
    integrator: Literal["path", "direct"] = Field("path", description="path (with indirect light) or direct.")
    max_depth: int = Field(4, ge=1, le=64, description="path: longest light path.")
    variant: Literal["auto", "llvm_ad_rgb", "scalar_rgb"] = Field(
        "auto", description="Mitsuba variant; auto picks llvm_ad_rgb when a working libLLVM >= 16 exists."
    )
    seed: int = Field(
        0, ge=0, le=limits.SEED, description="Base seed; frame j renders with seed + j, so every frame is reproducible."
    )
    denoise: bool = Field(
        False,
        description="Intel OIDN on the CPU (pip install mitsuba-oidn); worth it below about 4 spp, and for "
        "see-through surfaces (overlay) at any spp.",
    )
    plate: Literal["auto", "off"] = Field(
        "auto",
        description="auto: with a camera that stays put, render the scene without figures once (a plate, at 256 spp) "
        "and per frame only a window around what the figures change; the manifest says whether it was "
        "used and why. off: full frames.",
    )

    @model_validator(mode="after")
    def _fits(self):
        _samples_fit(self.resolution, self.spp)
        return self


class FramesConfig(Model):
    """Which output frames to render (for quick previews): rows start, start+stride, ... < stop."""

    start: int = Field(0, ge=0, le=limits.FRAMES, description="First output frame rendered.")
    stop: int | None = Field(None, ge=1, le=limits.FRAMES, description="First frame not rendered; default: the end.")
    stride: int = Field(
        1, ge=1, le=limits.FRAMES, description="Render every stride-th frame (the video then plays at fps/stride)."
    )

    @model_validator(mode="after")
    def _range(self):
        if self.stop is not None and self.stop <= self.start:
            raise ValueError(f"expected stop > start, got start {self.start} and stop {self.stop}")
        return self


class FramesOutput(Model):
    """Image files per frame, in frames/."""

    png: bool = Field(True, description="8-bit sRGB PNG frames (needed by the video, GIF and contact sheet).")
    exr: bool = Field(False, description="Also half-float linear EXR frames.")


class VideoOutput(Model):
    """The H.264 MP4, <name>.mp4 (libx264 from PyAV's wheels)."""

    enabled: bool = Field(True, description="Write it.")
    crf: int = Field(20, ge=0, le=51, description="H.264 quality (lower is better).")
    preset: Literal["ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow"] = Field(
        "veryfast", description="x264 speed preset (slower: smaller files at the same crf)."
    )
    fps: PositiveFloat | None = Field(
        None, description="Playback rate; default: the output motion's rate / stride (real time)."
    )


class GifOutput(Model):
    """A looping GIF, <name>.gif, for slides and web pages."""

    enabled: bool = Field(True, description="Write it.")
    fps: PositiveFloat = Field(15.0, le=50, description="Frames per second of the GIF (delays are in 1/100 s).")
    width: int = Field(640, ge=64, le=4096, description="Width in pixels (height keeps the aspect).")
    hold: int = Field(
        4,
        ge=0,
        le=32,
        description="Pixels that changed by at most this many 8-bit levels keep the previous frame's colour: render "
        "noise stops rewriting every pixel (the demo's GIF is 6x smaller at 4); 0 keeps only unchanged "
        "palette indices.",
    )


class ContactSheetOutput(Model):
    """figures/contact_sheet.png: a grid of frames, one row per motion, cropped to the subject."""

    enabled: bool = Field(True, description="Write it.")
    every: int | None = Field(
        None, ge=1, description="Show every k-th rendered frame; default: about `columns` across."
    )
    columns: int = Field(8, ge=1, le=32, description="Frames per row.")
    width: int = Field(1600, ge=200, le=8192, description="Width of the sheet in pixels.")


class OnionSkinOutput(Model):
    """figures/onion_skin.png: several poses of each motion in one still."""

    enabled: bool = Field(True, description="Write it.")
    poses: int = Field(7, ge=2, le=32, description="Poses drawn, fading from the first to the last.")
    fade: Literal["tint", "transparent"] = Field(
        "tint", description="Earlier poses paler (opaque), or see-through (needs ~4x the spp)."
    )
    resolution: Resolution = Field((1280, 480), description="Size of the still (for both motions side by side).")
    spp: int = Field(16, ge=1, le=4096, description="Samples per pixel of the still.")

    @model_validator(mode="after")
    def _fits(self):
        _samples_fit(self.resolution, self.spp)
        return self


class PlotOutput(Model):
    """figures/warp_curve.png: the time map and the speed it implies."""

    enabled: bool = Field(True, description="Write it.")


class AnalysisOutput(Model):
    """analysis/: foot contacts (contacts.csv) and, per foot, their count, duration and skate
    beside each motion's peak speed, original vs warped (summary.csv, .md, and .tex to \\input)."""

    enabled: bool = Field(True, description="Write it.")
    feet: dict[FootLabel, list[str]] | None = Field(
        None,
        min_length=1,
        max_length=8,
        description="Each foot's bones, by label: {left: [lfoot, ltoes], right: [rfoot, rtoes]}; its points are "
        "the bones' ends. Default: the bones whose names say foot, toe or ankle, sided by l/left, r/right.",
    )

    @field_validator("feet")
    @classmethod
    def _bones_listed(cls, v):
        for foot, bones in (v or {}).items():
            if not bones:
                raise ValueError(f"foot {foot!r} lists no bones; expected at least one bone name")
        return v


class JointSpeedOutput(Model):
    """figures/joint_speed.png: one joint's speed over time, original vs warped."""

    enabled: bool = Field(True, description="Write it.")
    joint: str | None = Field(
        None, description="Bone whose end point's speed is plotted; default: the fastest wrist or hand of the original."
    )


class OutputsConfig(Model):
    """Which artefacts a render writes under outputs/<name>/."""

    frames: FramesOutput = Field(default_factory=FramesOutput)
    video: VideoOutput = Field(default_factory=VideoOutput)
    gif: GifOutput = Field(default_factory=GifOutput)
    contact_sheet: ContactSheetOutput = Field(default_factory=ContactSheetOutput)
    onion_skin: OnionSkinOutput = Field(default_factory=OnionSkinOutput)
    warp_curve: PlotOutput = Field(default_factory=PlotOutput)
    joint_speed: JointSpeedOutput = Field(default_factory=JointSpeedOutput)
    analysis: AnalysisOutput = Field(default_factory=AnalysisOutput)
    figure_formats: list[Literal["png", "pdf", "svg"]] = Field(
        default_factory=lambda: ["png"], description="Formats of the plots (png, pdf, svg)."
    )

    @field_validator(
        "video", "gif", "contact_sheet", "onion_skin", "warp_curve", "joint_speed", "analysis", mode="before"
    )
    @classmethod
    def _switch(cls, v):
        return _enabled(v)


class Thresholds(Model):
    """When an image counts as different from its reference (OpenImageIO compare). The defaults
    pass what another CPU or the other Mitsuba variant changes at 64 spp and fail a real change of
    the picture; docs/golden-checks.md has the measurements."""

    fail: float = Field(
        0.1, gt=0, le=1, description="Per-pixel error (sRGB, 0 to 1, any channel) above which a pixel fails."
    )
    failpercent: float = Field(0.05, ge=0, le=100, description="Largest share of failing pixels, percent.")
    psnr: float = Field(42.0, ge=0, description="Smallest PSNR, dB.")


class CheckConfig(Model):
    """Golden-image checks (``mocap check``): a few small, seeded frames."""

    frames: list[FrameNumber] | None = Field(
        None, max_length=limits.CHECK_FRAMES, description="Output frames to check; default: first, middle and last."
    )
    resolution: Resolution = Field((320, 120), description="Size of the check renders.")
    spp: int = Field(64, ge=1, le=4096, description="Samples per pixel (the thresholds were measured at 64).")
    seed: int = Field(7, ge=0, le=limits.SEED, description="Base seed of the check renders (frame j: seed + j).")
    thresholds: Thresholds = Field(default_factory=Thresholds)


class Config(Model):
    """A render run: what motion, how warped, how it looks, what comes out."""

    name: str | None = Field(None, description="Output folder name (outputs/<name>); default: the config file's name.")
    motion: MotionConfig = Field(default_factory=MotionConfig)
    warp: WarpConfig = Field(default_factory=WarpConfig)
    view: ViewConfig = Field(default_factory=ViewConfig)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    scene: SceneConfig = Field(default_factory=SceneConfig)
    render: RenderConfig = Field(default_factory=RenderConfig)
    frames: FramesConfig = Field(default_factory=FramesConfig)
    outputs: OutputsConfig = Field(default_factory=OutputsConfig)
    check: CheckConfig = Field(default_factory=CheckConfig)
    sweep: dict[str, list] = Field(
        default_factory=dict,
        description="Config keys (dotted, as for --set) -> lists of values: one clip per point, named from its "
        "values, each in outputs/<name>/<point>/.",
    )
    sweep_mode: Literal["product", "zip"] = Field(
        "product",
        description="product: every combination of the lists; zip: their i-th values together (lists of one length).",
    )

    @field_validator("sweep")
    @classmethod
    def _sweep(cls, v):
        for key, values in v.items():
            if key.split(".")[0] in ("name", "sweep", "sweep_mode"):
                raise ValueError(f"{key!r} cannot be swept")
            if not values:
                raise ValueError(f"{key}: expected a list of at least one value")
        return v

    @model_validator(mode="after")
    def _points(self):
        lengths = [len(v) for v in self.sweep.values()]
        if self.sweep_mode == "zip" and len(set(lengths)) > 1:
            raise ValueError(
                "sweep_mode zip: expected lists of one length, got "
                + ", ".join(f"{k}: {len(v)}" for k, v in self.sweep.items())
            )
        n = (lengths[0] if lengths else 0) if self.sweep_mode == "zip" else math.prod(lengths)
        if n > limits.SWEEP_POINTS:
            raise ValueError(f"sweep: {n} points ({self.sweep_mode}): expected at most {limits.SWEEP_POINTS}")
        return self

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        return v if v is None else check_name(v)
