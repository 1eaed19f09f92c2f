"""Light for a scene: a uniform sky and a sun (Mitsuba emitter descriptions).

The sky is a constant environment (soft light from everywhere, and soft contact shadows under
the figure); the sun is a directional light, or ``lights`` directional lights spread over
``spread`` degrees for softer sun shadows (noisier at low spp). This is the cheapest light to
sample in Mitsuba: an environment map (even without a sun in it) or a spherical area light cost
far more per frame for a look nobody could tell apart on a capsule figure.

Brightness is normalised: a white horizontal floor in full light (sky plus sun) renders at
``exposure`` (1 is white in an 8-bit image), whatever the sky and sun strengths are.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pipeline.rendering.camera import view_direction
from pipeline.rendering.look import Environment

LUMA = np.array([0.2126, 0.7152, 0.0722])


def sun_directions(azimuth: float, elevation: float, lights: int, spread: float) -> NDArray[np.float64]:
    """``(lights, 3)`` unit directions towards the sun: the centre, then a ring at 70 % of the
    spread's radius."""
    c = view_direction(azimuth, elevation)
    if lights <= 1 or spread <= 0:
        return c[None]
    u = np.cross(c, [0.0, 1.0, 0.0])
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-9 else np.array([1.0, 0.0, 0.0])
    v = np.cross(c, u)
    rho = 0.7 * np.deg2rad(spread) / 2
    a = 2 * np.pi * np.arange(lights - 1) / (lights - 1)
    ring = c * np.cos(rho) + np.sin(rho) * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)
    return np.vstack([c, ring])


def emitters(env: Environment) -> dict[str, dict]:
    """Mitsuba emitter descriptions for the look's sky and sun, exposure applied."""
    sky = np.array(env.sky.color) * env.sky.intensity
    sun = env.sun
    dirs = sun_directions(sun.azimuth, sun.elevation, sun.lights, sun.spread)
    sin_el = np.maximum(dirs[:, 1], 0.0).mean()
    # horizontal irradiance, in units where a uniform sky of radiance 1 gives pi
    horizontal = np.pi * float(LUMA @ sky) + np.pi * sun.irradiance * float(LUMA @ np.array(sun.color)) * sin_el
    scale = np.pi * env.exposure / horizontal if horizontal > 0 else 1.0
    out = {
        "sky": {
            "type": "constant",
            "radiance": {"type": "rgb", "value": [float(c) for c in sky * scale]},
            "sampling_weight": 1.0,
        }
    }
    per_light = np.array(sun.color) * sun.irradiance * np.pi * scale / len(dirs)
    if sun.irradiance > 0:
        for i, d in enumerate(dirs):
            out[f"sun{i}"] = {
                "type": "directional",
                "direction": [float(-c) for c in d],
                "irradiance": {"type": "rgb", "value": [float(c) for c in per_light]},
                "sampling_weight": 1.0 / len(dirs),
            }
    return out
