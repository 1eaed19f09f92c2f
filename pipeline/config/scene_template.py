"""Scene templates (``scenes/*.yaml``): the schema of a look, its defaults and ranges, and loading.

A template names a look; a run config picks one by name (or path) and overrides any field::

    scene: {template: studio, overrides: {ground: {pattern: grid}}}

Colours are three linear RGB numbers in [0, 1], one grey level, or ``'#rrggbb'`` (sRGB; see
:mod:`pipeline.colors`); angles in degrees; sizes in metres. The scene is Y-up.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError, field_validator

from pipeline.colors import RGB, parse_color
from pipeline.config.base import Model, validation_error
from pipeline.config.models import Camera
from pipeline.config.yaml_source import read_yaml
from pipeline.errors import InputError
from pipeline.memo import per_file
from pipeline.resources import scenes_dir


class Sky(Model):
    """A uniform sky: soft light from every direction above the floor, and the background."""

    color: RGB = (0.78, 0.82, 0.88)
    intensity: float = Field(1.0, ge=0, description="Radiance scale of the sky, relative to the sun.")

    @field_validator("color", mode="before")
    @classmethod
    def _colour(cls, v):
        return parse_color(v)


class Sun(Model):
    """A directional light (or several spread over ``spread`` degrees, for softer shadows)."""

    azimuth: float = Field(35.0, description="Degrees around the up axis from +Z towards +X.")
    elevation: float = Field(50.0, gt=0, le=90, description="Degrees above the horizon.")
    irradiance: float = Field(
        2.5, ge=0, description="Light it sends to a surface facing it, relative to a sky of radiance 1."
    )
    color: RGB = (1.0, 0.97, 0.92)
    lights: int = Field(1, ge=1, le=16, description="Directional lights the sun is split into (1: crisp shadows).")
    spread: float = Field(0.0, ge=0, le=60, description="Angular diameter they cover, degrees.")

    @field_validator("color", mode="before")
    @classmethod
    def _colour(cls, v):
        return parse_color(v)


class Environment(Model):
    sky: Sky = Field(default_factory=Sky)
    sun: Sun = Field(default_factory=Sun)
    exposure: float = Field(0.85, gt=0, le=4, description="Brightness of a white floor in full light (1 = white).")


class Ground(Model):
    """An (effectively) endless floor under the lowest point of the motion."""

    pattern: Literal["checker", "grid", "plain"] = "checker"
    colors: list[RGB] = Field(
        default_factory=lambda: [(0.55, 0.55, 0.53), (0.48, 0.48, 0.47)],
        description="checker: the two tiles; grid: background and lines; plain: one colour.",
    )
    tile: float = Field(0.5, gt=0, description="Checker tile or grid cell size, metres.")
    line_width: float = Field(0.02, gt=0, lt=0.5, description="Grid line width as a fraction of a cell.")
    size: float = Field(400.0, gt=0, description="Edge length, metres (large, so its edge is not seen).")

    @field_validator("colors", mode="before")
    @classmethod
    def _colors(cls, v):
        if not v:
            raise ValueError("expected at least one colour")
        return [parse_color(c) for c in v]


class Material(Model):
    """How the skeletons' surface reflects (their colours come from the run's ``view.colors``)."""

    type: Literal["diffuse", "plastic", "roughplastic"] = "roughplastic"
    roughness: float = Field(0.5, gt=0, le=1, description="roughplastic only: microfacet roughness (alpha).")


class SceneTemplate(Model):
    description: str = ""
    environment: Environment = Field(default_factory=Environment)
    ground: Ground = Field(default_factory=Ground)
    material: Material = Field(default_factory=Material)
    background: Literal["auto", "sky"] | RGB = Field(
        "auto",
        description="Behind the floor's horizon: 'auto' continues the lit floor's colour (a seamless "
        "backdrop), 'sky' shows the sky light, or a linear RGB colour.",
    )

    @field_validator("background", mode="before")
    @classmethod
    def _bg(cls, v):
        return v if v in ("auto", "sky") else parse_color(v)


def available_templates() -> list[str]:
    return sorted(p.stem for p in scenes_dir().glob("*.yaml") if p.stem != "cameras")


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def template_path(name: str, base: Path | None = None) -> Path:
    """A template by name (``scenes/<name>.yaml``) or by path (relative to ``base``)."""
    candidates = []
    if name.endswith((".yaml", ".yml")):
        p = Path(name).expanduser()
        candidates.append(p if p.is_absolute() else (base or Path.cwd()) / p)
    else:
        candidates.append(scenes_dir() / f"{name}.yaml")
    for c in candidates:
        if c.is_file():
            return c
    raise InputError(
        f"unknown scene template {name!r}; expected one of {', '.join(available_templates())} "
        "or a path to a .yaml file",
        key="scene.template",
    )


_read_template = per_file(read_yaml)  # a batch's clips mostly share a template; its doc is only read


def load_template(name: str = "studio", overrides: dict | None = None, base: Path | None = None) -> SceneTemplate:
    """Read a template and apply ``overrides`` (a nested dict merged into it) before validating."""
    return _template(template_path(name, base), json.dumps(overrides or {}, sort_keys=True))


@per_file
def _template(path: Path, overrides_json: str) -> SceneTemplate:
    """The validated template at ``path`` with its overrides; kept while the file stays the same
    (a batch's clips mostly share one; the model is frozen)."""
    overrides = json.loads(overrides_json)
    doc = _read_template(path)
    data = _merge(doc.data or {}, overrides)
    try:
        return SceneTemplate.model_validate(data)
    except ValidationError as exc:
        err = validation_error(exc, doc if not overrides else None)
        if overrides:
            err = InputError(err.message, None, None, f"scene.overrides.{err.key}" if err.key else "scene.overrides")
        raise err from None


def camera_presets() -> dict[str, dict]:
    """The named camera presets of ``scenes/cameras.yaml``: each the fields it sets, checked
    against the :class:`~pipeline.config.models.Camera` model (once per file)."""
    return copy.deepcopy(_presets(scenes_dir() / "cameras.yaml"))


@per_file
def _presets(path: Path) -> dict[str, dict]:
    doc = _read_template(path)
    presets = doc.data or {}
    for name, values in presets.items():
        try:
            Camera.model_validate(values)
        except ValidationError as exc:
            raise validation_error(exc, doc, (name,)) from None
    return {name: dict(values) for name, values in presets.items()}
