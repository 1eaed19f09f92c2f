"""A scene built once and re-rendered with new vertices and camera every frame.

``mi.load_dict`` per frame recompiles the llvm render kernel (a large part of a frame), so
the scene is loaded once; each frame writes the meshes' vertex buffers and the sensor transform
through ``mi.traverse`` and calls ``params.update()`` once. In the llvm variant ``mi.render`` is
lazy: the film is evaluated before a render call counts as done.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np
from numpy.typing import NDArray

from pipeline.clock import Spent, timed
from pipeline.rendering.look import Look
from pipeline.rendering.scene import (
    PARAM_CROP_OFFSET,
    PARAM_CROP_SIZE,
    PARAM_NORMALS,
    PARAM_POSITIONS,
    PARAM_SENSOR,
    PARAM_SHIFT_X,
    PARAM_SHIFT_Y,
    MeshSpec,
    make_mesh,
    scene_dict,
    sensor_transform,
)
from pipeline.rendering.settings import RenderSettings, effective_spp


class SceneRenderer:
    """One Mitsuba scene: a floor, the environment, ``meshes``, one camera.

    Parameters
    ----------
    look : Look
    meshes : list of MeshSpec
    settings : RenderSettings
    ground_height : float
        Height of the floor (Y), metres.
    fov : float
        Vertical field of view in degrees (perspective).
    orthographic : bool
    """

    def __init__(
        self,
        look: Look,
        meshes: list[MeshSpec],
        settings: RenderSettings,
        ground_height: float,
        fov: float = 30.0,
        orthographic: bool = False,
    ) -> None:
        self.settings = settings
        self.orthographic = orthographic
        self.aspect = settings.width / settings.height
        self.specs = list(meshes)
        objects = {m.name: make_mesh(m, look) for m in self.specs}
        start = sensor_transform([0, 1, 5], [0, 1, 0], [0, 1, 0], orthographic, 1.0, self.aspect)
        self.scene = mi.load_dict(scene_dict(look, objects, settings, ground_height, start, fov, orthographic))
        self.params = mi.traverse(self.scene)
        bg = look.background_color()
        self.background = None if bg is None else np.asarray(bg, dtype=np.float32)

    def update(
        self,
        vertices: list[tuple[NDArray[np.float32], NDArray[np.float32]]],
        origin,
        target,
        up,
        half_height: float = 1.0,
    ) -> None:
        """Set every mesh's ``(positions, normals)`` ``(V, 3)`` and the camera; one ``params.update()``."""
        p = self.params
        for spec, (pos, nrm) in zip(self.specs, vertices, strict=True):
            kp, kn = PARAM_POSITIONS.format(mesh=spec.name), PARAM_NORMALS.format(mesh=spec.name)
            p[kp] = type(p[kp])(np.ascontiguousarray(pos, dtype=np.float32).ravel())
            p[kn] = type(p[kn])(np.ascontiguousarray(nrm, dtype=np.float32).ravel())
        p[PARAM_SENSOR] = sensor_transform(origin, target, up, self.orthographic, half_height, self.aspect)
        p.update()

    def set_window(self, window: tuple[int, int, int, int] | None) -> None:
        """Render only ``(x0, y0, w, h)`` of the film from the next :meth:`update` on (None: all
        of it). The film's crop stays at the corner and the principal point moves the view, so
        that a window moving between frames recompiles nothing (a crop offset would: Dr.Jit
        bakes it into the kernel); a new size compiles once. Perspective sensors only."""
        x0, y0, w, h = window or (0, 0, self.settings.width, self.settings.height)
        p = self.params
        p[PARAM_CROP_SIZE] = [int(w), int(h)]
        p[PARAM_CROP_OFFSET] = [0, 0]
        if not self.orthographic:
            p[PARAM_SHIFT_X] = x0 / self.settings.width
            p[PARAM_SHIFT_Y] = y0 / self.settings.height
        elif x0 or y0:
            raise ValueError("an orthographic sensor has no principal point to move a window with")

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
        return self.fill_background(self.render_rgba(seed, spp))

    def render_rgba(self, seed: int, spp: int | None = None) -> mi.TensorXf:
        """``(H, W, 4)`` linear RGB and alpha, as Mitsuba's film holds them, evaluated (in the
        llvm variant ``mi.render`` only records the work)."""
        n = self.settings.spp if spp is None else effective_spp(self.settings.sampler, spp)
        img = mi.render(self.scene, self.params, seed=int(seed), spp=n)
        dr.eval(img)
        dr.sync_thread()
        return img

    def fill_background(self, rgba) -> NDArray[np.float32]:
        """``(H, W, 3)`` of ``rgba`` (Mitsuba's tensor or an ``(H, W, 4)`` array): the look's
        flat background where the scene does not cover a pixel.

        Emitters are hidden from camera rays, so alpha is what the scene covers. A JIT variant's
        film is filled by one Dr.Jit kernel before it is copied out (cheaper than copying all four
        channels out for numpy); otherwise numpy works a channel at a time (cheaper than
        broadcasting over the last axis). Both do the same
        float32 operations, so the values are the same (tested).
        """
        if self.background is None:
            return np.array(rgba, dtype=np.float32)[..., :3]
        if not isinstance(rgba, np.ndarray) and dr.is_jit_v(rgba):
            return _fill_jit(rgba, self.background)
        rgba = np.asarray(rgba, dtype=np.float32)
        out = np.empty(rgba.shape[:2] + (3,), dtype=np.float32)
        uncovered = np.subtract(np.float32(1.0), rgba[..., 3], dtype=np.float32)
        for c in range(3):
            np.multiply(uncovered, self.background[c], out=out[..., c])
            out[..., c] += rgba[..., c]
        return out

    def render_timed(self, seed: int) -> tuple[NDArray[np.float32], Spent]:
        """:meth:`render`, and what Mitsuba's render call took (filling the background and
        copying the pixels out are ours, so they are not counted)."""
        rgba, spent = timed(self.render_rgba, seed)
        return self.fill_background(rgba), spent


def _fill_jit(rgba: mi.TensorXf, background: NDArray[np.float32]) -> NDArray[np.float32]:
    """``rgb + (1 - alpha) * background`` of a JIT variant's ``(H, W, 4)`` film, as ``(H, W, 3)``
    numpy (one kernel over the output's values: pixel ``i // 3``, channel ``i % 3``)."""
    h, w, _ = rgba.shape
    i = dr.arange(mi.UInt32, h * w * 3)
    pixel = i // 3
    channel = i - pixel * 3
    rgb = dr.gather(mi.Float, rgba.array, pixel * 4 + channel)
    alpha = dr.gather(mi.Float, rgba.array, pixel * 4 + 3)
    fill = dr.gather(mi.Float, mi.Float(background), channel)
    return np.array(mi.TensorXf(rgb + (1.0 - alpha) * fill, (h, w, 3)), dtype=np.float32)
