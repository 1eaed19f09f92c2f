"""Output frames of a :class:`~pipeline.rendering.job.RenderJob`: panels rendered, labelled and joined.

- ``side_by_side``: two scenes (one skeleton each) rendered with the same camera relative to
  their motion, joined left (original) to right (warped), each titled and with a frame counter;
- ``overlay``: both skeletons in one scene, in two colours, the original see-through;
- ``single``: one skeleton.

Each scene is built once (:class:`~pipeline.rendering.renderer.SceneRenderer`); a frame updates its
meshes and camera and renders with seed ``job.seed + j``, so frame ``j`` always renders the
same.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.clock import Spent, now, timed
from pipeline.colors import linear_to_srgb
from pipeline.geometry.capsules import rig_mesh
from pipeline.raster.compose import hstack
from pipeline.raster.srgb import linear_to_srgb8
from pipeline.raster.text import FONT_BOLD, draw_text, label_metrics, label_panel, text_size
from pipeline.rendering.denoise import denoise
from pipeline.rendering.job import Figure, RenderJob
from pipeline.rendering.plate import PLATE_SEED, matte
from pipeline.rendering.plate_source import Plate, PlateSource, frame_plate_checksum, plate_key
from pipeline.rendering.plate_store import PlateStore, where_made
from pipeline.rendering.renderer import SceneRenderer
from pipeline.rendering.scene import MeshSpec


def paste(
    plate: NDArray[np.float32], slope: NDArray[np.float32], window: NDArray[np.float32], at: tuple[int, int, int, int]
) -> NDArray[np.float32]:
    """``plate`` ``(H, W, 3)`` with ``window`` ``(h, w, 3)`` blended in at ``(x0, y0, w, h)``
    where it differs from the plate by more than its noise (:func:`~pipeline.rendering.plate.matte`;
    ``slope``: the plate's :func:`~pipeline.rendering.plate.level_slope`)."""
    x0, y0, w, h = at
    out = plate.copy()
    under = plate[y0 : y0 + h, x0 : x0 + w]
    weight = matte(window, under, slope[y0 : y0 + h, x0 : x0 + w])[..., None]
    out[y0 : y0 + h, x0 : x0 + w] = under + weight * (window - under)
    return out


@dataclass(frozen=True)
class Frame:
    """One output frame: ``panels`` (each (H, w, 3) float32 linear, as rendered), ``image``
    (H, W, 3) uint8 sRGB with labels, and what Mitsuba's render calls took (``render``), its
    scene updates (``update``: ``params.update()`` with new vertices, the acceleration structure
    rebuilt; for a still that builds its own scene, the build too) and the plates (``plate``)."""

    panels: list[NDArray[np.float32]]
    image: NDArray[np.uint8]
    render: Spent = Spent()
    update: Spent = Spent()
    plate: Spent = Spent()  # the background plates this frame was the first to need (rendered or read)
    strips_rendered: int = 0  # plate strips this frame rendered (not read from the store)
    plate_checksum: str | None = None  # of the plates it was composited on (None: full frames)

    @property
    def linear(self) -> NDArray[np.float32]:
        """The linear panels side by side, ``(H, W, 3)`` (joined only when asked for: EXR output)."""
        return self.panels[0] if len(self.panels) == 1 else hstack(self.panels)


class FrameRenderer:
    """Renders the frames of ``job``; ``denoise`` overrides the job's choice (checks turn it off);
    ``plates`` is where background plates come from (a :class:`PlateSource`, shared by the
    renderers of a process; a :class:`PlateStore` or None: a source of this renderer's own,
    with that store or none)."""

    def __init__(
        self, job: RenderJob, denoise: bool | None = None, plates: PlateSource | PlateStore | None = None
    ) -> None:
        mark = now()
        import mitsuba as mi  # set by now: a renderer is made after the variant

        self.plates = (
            plates
            if isinstance(plates, PlateSource)
            else PlateSource(plates, where_made(mi.variant(), os.environ.get("DRJIT_LIBLLVM_PATH")))
        )
        self.job = job
        self.denoise = job.denoise if denoise is None else denoise
        self.scenes = []
        for scene, cam in zip(job.scenes, job.cameras):
            meshes = [
                MeshSpec(f"skeleton{i}", job.rig.faces, job.rig.n_vertices, p.color, p.opacity)
                for i, p in enumerate(scene)
            ]
            self.scenes.append(SceneRenderer(job.look, meshes, job.settings, job.ground, cam.fov, cam.orthographic))
        self.build = Spent.since(mark)  # the scenes' mi.load_dict
        self._plate_keys = [plate_key(job, k) for k in range(len(self.scenes))] if job.plate is not None else []
        # an overlay's titles are drawn in their skeletons' colours, as sRGB in [0, 1]
        self._title_colors = [
            [tuple(float(c) for c in linear_to_srgb(np.array(p.color, dtype=np.float32))) for p in scene]
            for scene in job.scenes
        ]

    @property
    def plates_made(self) -> dict[str, int]:
        """Plate strips ``rendered`` and ``loaded`` by this renderer's source."""
        return self.plates.made

    def render_panels(self, j: int, seed: int) -> tuple[list[NDArray[np.float32]], Spent, Spent]:
        """Linear ``(H, w, 3)`` of each scene at output frame ``j``, what the render calls took
        and what the scene updates took. With plates, only the frame's window is rendered and
        pasted into its scene's plate (:mod:`pipeline.rendering.plate`)."""
        out, rendering, updating = [], Spent(), Spent()
        windows = self.job.plate.windows if self.job.plate is not None and self.job.plate.used else None
        for k, (renderer, scene, cam) in enumerate(zip(self.scenes, self.job.scenes, self.job.cameras)):
            plate = self.plate(k) if windows else None
            verts = []
            for p in scene:
                pos, nrm = rig_mesh(self.job.rig, p.poses[[j]])
                verts.append((pos[0], nrm[0]))
            if windows:
                renderer.set_window(windows[k].at(j))
            _, spent = timed(renderer.update, verts, cam.origin[j], cam.target[j], cam.up, cam.half_height)
            updating += spent
            img, spent = renderer.render_timed(seed)
            rendering += spent
            if windows:
                img = paste(plate.image, plate.slope, img, windows[k].at(j))
            out.append(denoise(img) if self.denoise else img)
        return out, rendering, updating

    def plate_checksum(self) -> str | None:
        """What a frame composited on this job's plates records; None for full frames."""
        if self.job.plate is None or not self.job.plate.used:
            return None
        return frame_plate_checksum([self.plate(k).checksum for k in range(len(self.scenes))])

    def plate(self, k: int) -> Plate:
        """Scene ``k``'s plate: the scene without its figures at the plate's spp, from the
        source (:class:`~pipeline.rendering.plate_source.PlateSource`), rendered on first need."""
        return self.plates.plate(
            self._plate_keys[k], self.job.settings.height, self.job.settings.width, self._render_strip, k
        )

    def _render_strip(self, k: int, strip: tuple[int, int], i: int) -> NDArray[np.float32]:
        """Rows ``y0 .. y0 + h`` of scene ``k`` without its figures, from frame 0's camera, at
        the plate's spp (each strip with a seed of its own)."""
        cam, renderer, n = self.job.cameras[k], self.scenes[k], self.job.rig.n_vertices
        hidden = np.zeros((n, 3), np.float32)
        hidden[:, 1] = self.job.ground - 1.0  # every triangle a point under the floor: nothing to hit
        normals = np.tile(np.float32([0, 1, 0]), (n, 1))
        renderer.set_window((0, strip[0], self.job.settings.width, strip[1]))
        renderer.update(
            [(hidden, normals)] * len(renderer.specs), cam.origin[0], cam.target[0], cam.up, cam.half_height
        )
        return renderer.render(PLATE_SEED + i, self.job.plate.spp)

    def frame(self, j: int, labels: bool = True) -> Frame:
        """Output frame ``j`` rendered, sRGB-encoded and labelled."""
        seed = self.job.seed + int(j)
        before, rendered_before = self.plates.spent, self.plates_made["rendered"]
        panels, rendering, updating = self.render_panels(j, seed)
        plating = self.plates.spent - before
        new_strips = self.plates_made["rendered"] - rendered_before
        plate_sum = self.plate_checksum()
        images = []
        for lin, scene, colors in zip(panels, self.job.scenes, self._title_colors):
            srgb = linear_to_srgb8(lin)
            if labels:
                srgb = self._label(srgb, scene, j, colors)
            images.append(srgb)
        return Frame(
            panels,
            images[0] if len(images) == 1 else hstack(images),
            rendering,
            updating,
            plating,
            new_strips,
            plate_sum,
        )

    def _label(self, srgb: NDArray[np.uint8], scene: list[Figure], j: int, colors: list) -> NDArray[np.uint8]:
        job = self.job
        n = job.n_output
        t = j / job.fps
        if len(scene) == 1:
            p = scene[0]
            if job.counter:
                counter = f"frame {j}/{n - 1}   {t:.2f} s   input frame {p.shown[j]:.1f}{' held' if p.held[j] else ''}"
            else:
                counter = None
            return label_panel(srgb, p.title, counter)
        # overlay: titles in the skeletons' colours, one counter
        size, pad = label_metrics(srgb.shape[0])
        x = pad
        out = srgb
        for p, color in zip(scene, colors):
            out = draw_text(out, p.title, x, pad + size, size, color, FONT_BOLD)
            x += text_size(p.title, size, FONT_BOLD)[0] + size
        if job.counter:
            a, b = (f"{p.shown[j]:.1f}{' held' if p.held[j] else ''}" for p in scene)
            out = label_panel(out, None, f"frame {j}/{n - 1}   {t:.2f} s   input frames {a} | {b}")
        return out
