"""Mitsuba scene descriptions: the look's floor and light, the skeleton meshes, the camera.

Every name a renderer updates per frame lives here (``PARAM_*``), so a Mitsuba upgrade that
renames scene parameters touches one module. Requires a variant to be set (see ``variant``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mitsuba as mi
import numpy as np
from numpy.typing import NDArray

from pipeline.rendering.lights import emitters
from pipeline.rendering.look import Ground, Look, Material
from pipeline.rendering.settings import SAMPLERS, RenderSettings

RGB = tuple[float, float, float]
PARAM_POSITIONS = "{mesh}.vertex_positions"
PARAM_NORMALS = "{mesh}.vertex_normals"
PARAM_FACES = "faces"
PARAM_SENSOR = "sensor.to_world"
PARAM_CROP_SIZE = "sensor.film.crop_size"
PARAM_CROP_OFFSET = "sensor.film.crop_offset"
PARAM_SHIFT_X = "sensor.principal_point_offset_x"  # in film widths
PARAM_SHIFT_Y = "sensor.principal_point_offset_y"  # in film heights


@dataclass(frozen=True)
class MeshSpec:
    """A triangle mesh whose vertices change every frame (its topology never does)."""

    name: str
    faces: NDArray[np.uint32]
    n_vertices: int
    color: RGB
    opacity: float = 1.0


def _rgb(c) -> dict:
    return {"type": "rgb", "value": [float(v) for v in c]}


def material(m: Material, color: RGB, opacity: float = 1.0) -> dict:
    """A BSDF description for a skeleton of ``color`` (and ``opacity`` < 1 for see-through)."""
    if m.type == "diffuse":
        bsdf = {"type": "diffuse", "reflectance": _rgb(color)}
    elif m.type == "plastic":
        bsdf = {"type": "plastic", "diffuse_reflectance": _rgb(color), "int_ior": 1.5}
    else:
        bsdf = {"type": "roughplastic", "diffuse_reflectance": _rgb(color), "alpha": float(m.roughness), "int_ior": 1.5}
    if opacity < 1.0:
        bsdf = {"type": "mask", "opacity": {"type": "rgb", "value": [float(opacity)] * 3}, "material": bsdf}
    return bsdf


def _grid_image(ground: Ground, px: int = 256) -> NDArray[np.float32]:
    bg, line = np.array(ground.colors[0]), np.array(ground.colors[-1])
    t = (np.arange(px) + 0.5) / px
    edge = np.minimum(t, 1 - t)  # distance to the cell border, in cells
    on = (edge[:, None] < ground.line_width / 2) | (edge[None, :] < ground.line_width / 2)
    return np.where(on[..., None], line, bg).astype(np.float32)


def ground_shape(ground: Ground, height: float) -> dict:
    """A large square floor at ``y = height`` with the look's pattern."""
    half = ground.size / 2
    to_world = (
        mi.ScalarTransform4f().translate([0.0, height, 0.0])
        @ mi.ScalarTransform4f().rotate([1, 0, 0], -90)
        @ mi.ScalarTransform4f().scale([half, half, 1.0])
    )
    if ground.pattern == "checker":
        c0, c1 = ground.colors[0], ground.colors[-1]
        k = ground.size / (2.0 * ground.tile)  # the checkerboard has two tiles per unit of uv
        refl = {
            "type": "checkerboard",
            "color0": _rgb(c0),
            "color1": _rgb(c1),
            "to_uv": mi.ScalarTransform3f().scale([k, k]),
        }
    elif ground.pattern == "grid":
        k = ground.size / ground.tile
        refl = {
            "type": "bitmap",
            "bitmap": mi.Bitmap(_grid_image(ground)),
            "wrap_mode": "repeat",
            "raw": True,
            "to_uv": mi.ScalarTransform3f().scale([k, k]),
        }
    else:
        refl = _rgb(ground.colors[0])
    return {"type": "rectangle", "to_world": to_world, "bsdf": {"type": "diffuse", "reflectance": refl}}


def sensor_transform(origin, target, up, orthographic: bool, half_height: float, aspect: float):
    """The sensor's ``to_world``; for orthographic views it also scales to the view's size."""
    t = mi.ScalarTransform4f().look_at(
        origin=[float(v) for v in origin], target=[float(v) for v in target], up=[float(v) for v in up]
    )
    if orthographic:
        s = half_height * aspect  # x spans +-s, y spans +-s / aspect = +-half_height
        t = t @ mi.ScalarTransform4f().scale([s, s, 1.0])
    return t


def make_mesh(spec: MeshSpec, look: Look) -> mi.Mesh:
    """A Mitsuba mesh with the spec's faces and placeholder vertices (updated per frame)."""
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(material(look.material, spec.color, spec.opacity))
    mesh = mi.Mesh(spec.name, spec.n_vertices, len(spec.faces), props=props, has_vertex_normals=True)
    p = mi.traverse(mesh)
    p[PARAM_FACES] = type(p[PARAM_FACES])(np.ascontiguousarray(spec.faces, dtype=np.uint32).ravel())
    # a valid (tiny, spread out) placeholder so the first build has a proper bounding box
    pos = np.zeros((spec.n_vertices, 3), np.float32)
    pos[:, 0] = np.linspace(-1e-3, 1e-3, spec.n_vertices)
    p["vertex_positions"] = type(p["vertex_positions"])(pos.ravel())
    p["vertex_normals"] = type(p["vertex_normals"])(np.tile(np.float32([0, 1, 0]), spec.n_vertices))
    p.update()
    return mesh


def scene_dict(
    look: Look,
    meshes: dict[str, mi.Mesh],
    settings: RenderSettings,
    ground_height: float,
    sensor_to_world,
    fov: float,
    orthographic: bool,
) -> dict:
    """The whole scene for ``mi.load_dict``."""
    if settings.sampler not in SAMPLERS:
        raise ValueError(f"unknown sampler {settings.sampler!r}")
    backdrop = look.background_color() is not None
    integrator = {"type": settings.integrator, "hide_emitters": backdrop}
    if settings.integrator == "path":
        integrator["max_depth"] = int(settings.max_depth)
    film = {
        "type": "hdrfilm",
        "width": int(settings.width),
        "height": int(settings.height),
        "rfilter": {"type": "box"},
        "pixel_format": "rgba" if backdrop else "rgb",
    }
    sampler = {"type": settings.sampler, "sample_count": int(settings.spp)}
    if orthographic:
        sensor = {
            "type": "orthographic",
            "to_world": sensor_to_world,
            "film": film,
            "sampler": sampler,
            "near_clip": 0.01,
            "far_clip": 10000.0,
        }
    else:
        sensor = {
            "type": "perspective",
            "fov": float(fov),
            "fov_axis": "y",
            "to_world": sensor_to_world,
            "film": film,
            "sampler": sampler,
            "near_clip": 0.01,
            "far_clip": 10000.0,
        }
    scene = {
        "type": "scene",
        "integrator": integrator,
        "sensor": sensor,
        "ground": ground_shape(look.ground, ground_height),
    }
    scene.update(emitters(look.environment))
    scene.update(meshes)
    return scene
