"""How a scene looks: light, floor and surface, as the renderer takes them.

Plain frozen values, built from a validated scene template (:mod:`pipeline.config.scene_template`
holds the schema, its defaults and its ranges). Colours are linear RGB in [0, 1]; angles in
degrees; sizes in metres; the scene is Y-up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Sky:
    """A uniform sky: soft light from every direction above the floor."""

    color: RGB
    intensity: float  # radiance scale, relative to the sun


@dataclass(frozen=True)
class Sun:
    """Directional light, split into ``lights`` lights over ``spread`` degrees for softer shadows."""

    azimuth: float  # degrees around the up axis from +Z towards +X
    elevation: float  # degrees above the horizon, (0, 90]
    irradiance: float  # relative to a sky of radiance 1
    color: RGB
    lights: int
    spread: float  # angular diameter, degrees


@dataclass(frozen=True)
class Environment:
    sky: Sky
    sun: Sun
    exposure: float  # brightness of a white floor in full light


@dataclass(frozen=True)
class Ground:
    """An (effectively) endless floor under the lowest point of the motion."""

    pattern: Literal["checker", "grid", "plain"]
    colors: tuple[RGB, ...]  # checker: two tiles; grid: background and lines; plain: one
    tile: float  # checker tile or grid cell, metres
    line_width: float  # grid line width, fraction of a cell
    size: float  # edge length, metres


@dataclass(frozen=True)
class Material:
    type: Literal["diffuse", "plastic", "roughplastic"]
    roughness: float  # roughplastic's microfacet alpha


@dataclass(frozen=True)
class Look:
    """Everything about a scene but its figures and its camera."""

    environment: Environment
    ground: Ground
    material: Material
    background: Literal["auto", "sky"] | RGB  # behind the floor's horizon

    def background_color(self) -> RGB | None:
        """Linear RGB to composite behind the scene, or ``None`` to show the sky itself.

        ``auto`` continues the lit floor's mean colour, so the horizon disappears."""
        if self.background == "sky":
            return None
        if self.background == "auto":
            mean = [sum(c[i] for c in self.ground.colors) / len(self.ground.colors) for i in range(3)]
            return tuple(self.environment.exposure * m for m in mean)
        return self.background
