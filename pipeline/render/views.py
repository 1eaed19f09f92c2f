"""Output frames of a :class:`~pipeline.render.job.RenderJob`: panels rendered, labelled and joined.

- ``side_by_side``: two scenes (one skeleton each) rendered with the same camera relative to
  their motion, joined left (original) to right (warped), each titled and with a frame counter;
- ``overlay``: both skeletons in one scene, in two colours, the original see-through;
- ``single``: one skeleton.

Each scene is built once (:class:`~pipeline.render.renderer.SceneRenderer`); a frame updates its
meshes and camera and renders with seed ``job.seed + j``, so frame ``j`` always renders the
same.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.clock import Spent, now, timed
from pipeline.colors import linear_to_srgb
from pipeline.geometry.capsules import rig_mesh
from pipeline.raster.compose import hstack
from pipeline.raster.srgb import linear_to_srgb8
from pipeline.raster.text import FONT_BOLD, draw_text, label_metrics, label_panel, text_size
from pipeline.render.denoise import denoise
from pipeline.render.job import Figure, RenderJob
from pipeline.render.renderer import SceneRenderer
from pipeline.render.plate import PLATE_SEED, PLATE_STRIPS, level_slope, matte, plate_strips
from pipeline.render.plate_store import PlateStore, digest
from pipeline.render.scene import MeshSpec


PLATE_VERSION = 2  # (2: rendered in strips) raise when what a plate looks like changes: stored plates of before are not used
KEPT_PLATES = 4  # per process: a few cameras' worth (each 640x360 plate is 2.8 MB)
_PLATES: dict[tuple, tuple[NDArray[np.float32], NDArray[np.float32]]] = {}  # by what decides them, oldest first


def paste(plate: NDArray[np.float32], slope: NDArray[np.float32], window: NDArray[np.float32],
          at: tuple[int, int, int, int]) -> NDArray[np.float32]:
    """``plate`` ``(H, W, 3)`` with ``window`` ``(h, w, 3)`` blended in at ``(x0, y0, w, h)``
    where it differs from the plate by more than its noise (:func:`~pipeline.render.plate.matte`;
    ``slope``: the plate's :func:`~pipeline.render.plate.level_slope`)."""
    x0, y0, w, h = at
    out = plate.copy()
    under = plate[y0:y0 + h, x0:x0 + w]
    weight = matte(window, under, slope[y0:y0 + h, x0:x0 + w])[..., None]
    out[y0:y0 + h, x0:x0 + w] = under + weight * (window - under)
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

    @property
    def linear(self) -> NDArray[np.float32]:
        """The linear panels side by side, ``(H, W, 3)`` (joined only when asked for: EXR output)."""
        return self.panels[0] if len(self.panels) == 1 else hstack(self.panels)


class FrameRenderer:
    """Renders the frames of ``job``; ``denoise`` overrides the job's choice (checks turn it off);
    ``plates`` keeps background plates between processes (none: rendered once per process)."""

    def __init__(self, job: RenderJob, denoise: bool | None = None, plates: PlateStore | None = None) -> None:
        mark = now()
        self.store = plates
        self.job = job
        self.denoise = job.denoise if denoise is None else denoise
        self.scenes = []
        for scene, cam in zip(job.scenes, job.cameras):
            meshes = [MeshSpec(f"skeleton{i}", job.rig.faces, job.rig.n_vertices, p.color, p.opacity)
                      for i, p in enumerate(scene)]
            self.scenes.append(SceneRenderer(job.look, meshes, job.settings, job.ground, cam.fov, cam.orthographic))
        self.build = Spent.since(mark)  # the scenes' mi.load_dict
        self.plate_spent = Spent()  # rendering the plates or reading them from the store
        self.plates_made = {"rendered": 0, "loaded": 0}  # plate strips
        self._plate_keys = [self.plate_key(k) for k in range(len(self.scenes))] if job.plate is not None else []
        # an overlay's titles are drawn in their skeletons' colours, as sRGB in [0, 1]
        self._title_colors = [[tuple(float(c) for c in linear_to_srgb(np.array(p.color, dtype=np.float32)))
                               for p in scene] for scene in job.scenes]

    def render_panels(self, j: int, seed: int) -> tuple[list[NDArray[np.float32]], Spent, Spent]:
        """Linear ``(H, w, 3)`` of each scene at output frame ``j``, what the render calls took
        and what the scene updates took. With plates, only the frame's window is rendered and
        pasted into its scene's plate (:mod:`pipeline.render.plate`)."""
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
                img = paste(*plate, img, windows[k].at(j))
            out.append(denoise(img) if self.denoise else img)
        return out, rendering, updating

    def plate(self, k: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Scene ``k``'s plate: the scene without its figures at the plate's spp, read from the
        store or rendered on first use. It is kept by what decides it (look, film, camera, floor,
        spp), so scenes seen from the same camera (side by side), the clips of a batch this
        process renders next and, with a store, every process on this machine (the other
        workers, a sweep over warps of one take, which share their framing, a resumed run)
        render it once. Returns the plate ``(H, W, 3)`` linear and its
        :func:`~pipeline.render.plate.level_slope` ``(H, W)``."""
        key = self._plate_keys[k]
        if key not in _PLATES:
            mark = now()
            image = self._fetch_plate(k, digest(key) if self.store is not None else None)
            _PLATES[key] = image, level_slope(image)
            while len(_PLATES) > KEPT_PLATES:
                _PLATES.pop(next(iter(_PLATES)))
            self.plate_spent += Spent.since(mark)
        return _PLATES[key]

    def plate_key(self, k: int) -> tuple:
        """What decides scene ``k``'s plate: its look, film (at the plate's spp: the frames'
        does not decide it), camera, floor and meshes, and how plates are made."""
        cam, job = self.job.cameras[k], self.job
        film = dataclasses.replace(job.settings, spp=job.plate.spp)
        return (PLATE_VERSION, PLATE_SEED, PLATE_STRIPS, repr(job.look), film, cam.origin[0].tobytes(),
                cam.target[0].tobytes(), cam.up.tobytes(), cam.fov, job.ground, len(self.scenes[k].specs),
                job.rig.n_vertices)

    def _fetch_plate(self, k: int, name: str | None) -> NDArray[np.float32]:
        """Scene ``k``'s plate ``(H, W, 3)``, strip by strip (:func:`plate_strips`): from the
        store where another process has rendered one, else rendered here. A first pass takes
        the strips nobody is rendering; a second waits for the others (or renders them, if
        their process died). Without a store, every strip is rendered here."""
        strips = plate_strips(self.job.settings.height)
        parts: list[NDArray[np.float32] | None] = [None] * len(strips)
        for wait in (False, True):
            for i, strip in enumerate(strips):
                if parts[i] is None:
                    parts[i] = self._strip(k, strip, i, None if name is None else f"{name}-{i}", wait)
        return np.concatenate(parts, axis=0)

    def _strip(self, k: int, strip: tuple[int, int], i: int, name: str | None, wait: bool) -> NDArray[np.float32] | None:
        """Strip ``i`` ``(y0, h)`` of scene ``k``'s plate, kept in the store as ``name``; None
        when another process is rendering it and ``wait`` is False."""
        if name is None:
            return self._render_strip(k, strip, i)
        part = self._stored(name, strip[1])
        if part is None:
            with self.store.claim(name, wait) as mine:
                if not mine:
                    return None
                part = self._stored(name, strip[1])  # rendered while this process waited for it
                if part is None:
                    part = self._render_strip(k, strip, i)
                    self.store.save(name, part)
                    return part
        self.plates_made["loaded"] += 1
        return part

    def _stored(self, name: str, rows: int) -> NDArray[np.float32] | None:
        """The store's strip ``name`` if it has one of ``rows`` rows of this film's width."""
        part = self.store.load(name)
        return part if part is not None and part.shape == (rows, self.job.settings.width, 3) else None

    def _render_strip(self, k: int, strip: tuple[int, int], i: int) -> NDArray[np.float32]:
        """Rows ``y0 .. y0 + h`` of scene ``k`` without its figures, from frame 0's camera, at
        the plate's spp (each strip with a seed of its own)."""
        cam, renderer, n = self.job.cameras[k], self.scenes[k], self.job.rig.n_vertices
        hidden = np.zeros((n, 3), np.float32)
        hidden[:, 1] = self.job.ground - 1.0  # every triangle a point under the floor: nothing to hit
        normals = np.tile(np.float32([0, 1, 0]), (n, 1))
        renderer.set_window((0, strip[0], self.job.settings.width, strip[1]))
        renderer.update([(hidden, normals)] * len(renderer.specs), cam.origin[0], cam.target[0], cam.up, cam.half_height)
        self.plates_made["rendered"] += 1
        return renderer.render(PLATE_SEED + i, self.job.plate.spp)

    def frame(self, j: int, labels: bool = True) -> Frame:
        """Output frame ``j`` rendered, sRGB-encoded and labelled."""
        seed = self.job.seed + int(j)
        before, rendered_before = self.plate_spent, self.plates_made["rendered"]
        panels, rendering, updating = self.render_panels(j, seed)
        plating = self.plate_spent - before
        new_strips = self.plates_made["rendered"] - rendered_before
        images = []
        for lin, scene, colors in zip(panels, self.job.scenes, self._title_colors):
            srgb = linear_to_srgb8(lin)
            if labels:
                srgb = self._label(srgb, scene, j, colors)
            images.append(srgb)
        return Frame(panels, images[0] if len(images) == 1 else hstack(images), rendering, updating, plating, new_strips)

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
