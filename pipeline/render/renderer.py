"""A scene built once and re-rendered with new vertices and camera every frame.

``mi.load_dict`` per frame recompiles the llvm render kernel (~150-240 ms) and leaks memory, so
the scene is loaded once; each frame writes the meshes' vertex buffers and the sensor transform
through ``mi.traverse`` and calls ``params.update()`` once. In the llvm variant ``mi.render`` is
lazy; converting its result to numpy forces the work.
"""

from __future__ import annotations

import time

import mitsuba as mi
import numpy as np
from numpy.typing import NDArray

from pipeline.render.scene import (
    PARAM_NORMALS,
    PARAM_POSITIONS,
    PARAM_SENSOR,
    MeshSpec,
    make_mesh,
    scene_dict,
    sensor_transform,
)
from pipeline.render.settings import RenderSettings, effective_spp
from pipeline.render.templates import SceneTemplate


class SceneRenderer:
    """One Mitsuba scene: a floor, the environment, ``meshes``, one camera.

    Parameters
    ----------
    template : SceneTemplate
    meshes : list of MeshSpec
    settings : RenderSettings
    ground_height : float
        Height of the floor (Y), metres.
    fov : float
        Vertical field of view in degrees (perspective).
    orthographic : bool
    """

    def __init__(self, template: SceneTemplate, meshes: list[MeshSpec], settings: RenderSettings,
                 ground_height: float, fov: float = 30.0, orthographic: bool = False) -> None:
        self.settings = settings
        self.orthographic = orthographic
        self.aspect = settings.width / settings.height
        self.specs = list(meshes)
        objects = {m.name: make_mesh(m, template) for m in self.specs}
        start = sensor_transform([0, 1, 5], [0, 1, 0], [0, 1, 0], orthographic, 1.0, self.aspect)
        self.scene = mi.load_dict(scene_dict(template, objects, settings, ground_height, start, fov, orthographic))
        self.params = mi.traverse(self.scene)
        bg = template.background_color()
        self.background = None if bg is None else np.asarray(bg, dtype=np.float32)

    def update(self, vertices: list[tuple[NDArray[np.float32], NDArray[np.float32]]], origin, target, up,
               half_height: float = 1.0) -> None:
        """Set every mesh's ``(positions, normals)`` ``(V, 3)`` and the camera; one ``params.update()``."""
        p = self.params
        for spec, (pos, nrm) in zip(self.specs, vertices, strict=True):
            kp, kn = PARAM_POSITIONS.format(mesh=spec.name), PARAM_NORMALS.format(mesh=spec.name)
            p[kp] = type(p[kp])(np.ascontiguousarray(pos, dtype=np.float32).ravel())
            p[kn] = type(p[kn])(np.ascontiguousarray(nrm, dtype=np.float32).ravel())
        p[PARAM_SENSOR] = sensor_transform(origin, target, up, self.orthographic, half_height, self.aspect)
        p.update()

    def set_colors(self, colors: list[tuple[float, float, float]]) -> None:
        """Give each mesh a new base colour (linear RGB in [0, 1]); takes effect with the next
        :meth:`update`, so a scene serves figures of another colour without a rebuild."""
        p = self.params
        for spec, color in zip(self.specs, colors, strict=True):
            prefix = f"{spec.name}.bsdf."
            keys = [k for k in p.keys() if k.startswith(prefix) and k.endswith("reflectance.value")]
            if not keys:
                raise ValueError(f"mesh {spec.name!r} has no colour parameter")
            for k in keys:
                p[k] = type(p[k])(*map(float, color))

    def render(self, seed: int, spp: int | None = None) -> NDArray[np.float32]:
        """``(H, W, 3)`` linear RGB of the current state; ``seed`` fixes the sample pattern."""
        n = self.settings.spp if spp is None else effective_spp(self.settings.sampler, spp)
        img = np.array(mi.render(self.scene, self.params, seed=int(seed), spp=n), dtype=np.float32)
        if self.background is None:
            return img[..., :3]
        # emitters are hidden from camera rays: alpha is what the scene covers; fill the rest
        return img[..., :3] + (1.0 - img[..., 3:4]) * self.background

    def render_timed(self, seed: int) -> tuple[NDArray[np.float32], float, float]:
        """:meth:`render`, with its wall seconds and the CPU seconds this process spent in it (all
        its threads: less than the wall time when other processes took its cores meanwhile)."""
        t0, c0 = time.perf_counter(), time.process_time()
        img = self.render(seed)
        return img, time.perf_counter() - t0, time.process_time() - c0
