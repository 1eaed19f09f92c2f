"""The ``warp`` section of a config (also a file of its own for ``mocap warp --spec``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, BeforeValidator, Field, PositiveFloat, ValidationError, model_validator

from pipeline import limits
from pipeline.config.base import Model, validation_error
from pipeline.config.yaml_source import KeyPath, YamlDoc, read_yaml
from pipeline.errors import InputError
from pipeline.mocap.motion import Motion
from pipeline.timewarp.spec import WarpSpec
from pipeline.timewarp.timemap import parse_key


def _key(value):
    """One warp key: ``"OLD:NEW"`` or ``[OLD, NEW]``."""
    if isinstance(value, str):
        try:
            return parse_key(value)
        except InputError as exc:
            raise ValueError(exc.message) from None
    return value


def _in_range(key: tuple[int, int]) -> tuple[int, int]:
    if not all(0 <= k <= limits.FRAMES for k in key):
        raise ValueError(f"expected frame numbers from 0 to {limits.FRAMES}")
    return key


WarpKey = Annotated[tuple[int, int], BeforeValidator(_key), AfterValidator(_in_range)]


class AlignTo(Model):
    """A reference motion to align to by DTW."""

    amc: str = Field(description="AMC file of the reference motion (relative to the config's folder or the data root).")
    asf: str | None = Field(None, description="Its skeleton, when not the same as the motion's.")
    fps: PositiveFloat | None = Field(None, description="Its frame rate (default: the motion's).")


class Dtw(Model):
    """Options of the DTW alignment."""

    band: int | None = Field(
        None,
        ge=1,
        description="Sakoe-Chiba radius in frames; default: 10 % of the longer "
        "motion, widened automatically while the path presses against it.",
    )
    max_slope: int = Field(2, ge=2, le=8, description="Largest local speed ratio either way.")
    weights: dict[str, float] = Field(
        default_factory=dict, description="Bone name -> weight of its position in the pose feature."
    )
    heading_invariant: bool = Field(False, description="Compare poses in the root's heading frame.")


class WarpConfig(Model):
    """How the motion is retimed. Keys move poses in time; speed and fps resample the result.

    ``keys: ["160:150"]`` shows input frame 160 at output frame 150 (0-based rows); the ends stay
    pinned. ``align_to`` instead finds the map by DTW against another motion.
    """

    keys: list[WarpKey] = Field(
        default_factory=list, max_length=limits.WARP_KEYS, description="OLD:NEW pairs, e.g. ['160:150', '300:320']."
    )
    curve: Literal["linear", "smooth"] = Field(
        "linear", description="Between keys: piecewise linear, or a monotone cubic (PCHIP)."
    )
    frames: int | None = Field(
        None, ge=2, le=limits.FRAMES, description="Output length in frames at the input rate (default: the input's)."
    )
    speed: PositiveFloat = Field(1.0, description="Global playback speed (2: twice as fast, half the frames).")
    fps: PositiveFloat | None = Field(
        None,
        description="Output frame rate (default: the input's); with pinned ends the first and last input frames are "
        "shown exactly.",
    )
    pin_ends: bool = Field(True, description="Keep first -> first and last -> last.")
    interpolation: Literal["linear", "cubic"] = Field("linear", description="slerp + lerp, or squad + Catmull-Rom.")
    align_to: AlignTo | str | None = Field(
        None, description="Reference motion (AMC path, or {amc, asf, fps}) to align to by DTW."
    )
    dtw: Dtw = Field(default_factory=Dtw, description="DTW options (with align_to).")

    @model_validator(mode="after")
    def _one_source(self):
        if self.align_to is not None and (self.keys or self.frames is not None):
            raise ValueError("use either align_to or keys/frames, not both")
        return self

    @property
    def align(self) -> AlignTo | None:
        if isinstance(self.align_to, str):
            return AlignTo(amc=self.align_to)
        return self.align_to


def warp_spec(reference: Motion | None = None, up_axis: int = 1, **fields) -> WarpSpec:
    """A :class:`WarpSpec` from the keys of a config's ``warp`` section, validated, the rest at
    their defaults: ``warp_spec(keys=["110:80"], curve="smooth", fps=30)``. With ``align_to``,
    pass the reference motion itself as ``reference`` (this module reads no motion files)."""
    try:
        cfg = WarpConfig.model_validate(fields)
    except ValidationError as exc:
        raise validation_error(exc, None, ("warp",)) from None
    return to_spec(cfg, reference, up_axis)


def read_warp_file(path: Path) -> tuple[WarpConfig, YamlDoc, KeyPath]:
    """The warp of a YAML file holding a ``warp:`` section or a bare warp mapping, validated;
    with the document and the key path of the section, for errors that point at a line."""
    doc = read_yaml(path)
    data, prefix = doc.data, ()
    if isinstance(data, dict) and "warp" in data:
        data, prefix = data["warp"], ("warp",)
    try:
        return WarpConfig.model_validate(data), doc, prefix
    except ValidationError as exc:
        raise validation_error(exc, doc, prefix) from None


def to_spec(cfg: WarpConfig, reference: Motion | None, up_axis: int = 1) -> WarpSpec:
    """A validated ``warp`` section as the core's :class:`WarpSpec`; ``reference`` is the
    motion ``align_to`` names, read by the caller; ``up_axis`` the motions' up (1: Y, 2: Z)."""
    if (cfg.align is None) != (reference is None):
        raise ValueError("a reference motion goes with align_to, and only with it")
    return WarpSpec(
        keys=tuple(cfg.keys),
        curve=cfg.curve,
        frames=cfg.frames,
        speed=cfg.speed,
        fps=cfg.fps,
        pin_ends=cfg.pin_ends,
        interpolation=cfg.interpolation,
        align_to=reference,
        band=cfg.dtw.band,
        max_slope=cfg.dtw.max_slope,
        weights=dict(cfg.dtw.weights),
        heading_invariant=cfg.dtw.heading_invariant,
        up_axis=up_axis,
    )
