"""Render only what changes: a background plate per camera and a crop window per frame (numpy).

With a camera that does not move, most of a panel (sky, floor, checker) is the same in every
frame; only the figures, their shadows and the floor's darkening near them change. So a panel is
rendered once without its figures at :data:`PLATE_SPP` (the plate, cleaner than any frame), and
each frame renders only a window around what its figures change, pasted into the plate.

The window of a frame holds, projected into the panel: every joint of its figures grown by the
largest capsule radius; their shadows, cast along each sun direction onto the floor; and around
every point where a figure stands over or shadows the floor, a ring of :func:`darkening_reach`
metres, beyond which the sky light the figure takes from the floor darkens it by less than half
an 8-bit level. Its size is one of a few per clip (Dr.Jit compiles a kernel per film size), its
place per frame (the camera's principal point moves it; that compiles nothing). Inside it, a
difference matte (:func:`matte`) keeps the render only where it differs from the plate by more
than its noise, so the rectangle itself never shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.filters import box_mean
from pipeline.rendering.camera import CameraPath, project
from pipeline.rendering.lights import LUMA, sun_directions
from pipeline.rendering.look import Look

PLATE_SPP = 256  # chosen so the plate alone is >= 50 dB against 1024 spp on every shipped look (tests/test_plate.py)
PLATE_SEED = 1 << 20  # the plate's own seed, apart from any frame's (strip i takes PLATE_SEED + i)
PLATE_STRIPS = 4  # a plate is rendered in this many strips, which the workers share out
MOST_OF_PANEL = 0.7  # a window over this share of the panel saves too little: render full frames
WINDOW_STEP = 16  # window sizes are rounded up to this many pixels
MAX_SIZES = 3  # window sizes per clip: each compiles a kernel once per process (later runs read Dr.Jit's disk cache)
HALF_LEVEL = 0.5  # 8-bit sRGB levels: darkening below this is invisible
FIGURE_HEIGHT_M = 1.75  # the height of the figure the darkening table below comes from
# Floor darkening by one standing figure, as a share of the sky's light on the floor, at a
# distance (m) from the nearest point the figure stands over or shadows: the mean
# difference of 1024-spp renders with and without the demo figure (white look, whose bright sky
# and floor darken the most), divided by that look's sky light in levels (the model below).
DARKENING_AT_M = np.array([0.05, 0.15, 0.3, 0.5, 0.7, 0.9, 1.25, 1.75, 2.5, 4.0])
DARKENING_SHARE = np.array([3.264, 2.118, 1.385, 0.978, 0.740, 0.562, 0.365, 0.213, 0.100, 0.033]) / 59.9
CHUNK_FRAMES = 256
MAX_SHADOW_M = 50.0  # a sun at the horizon: shadows this long at most (the window is then the panel)
MATTE_BOX = 9  # pixels: the difference is averaged over this box before it is judged
MATTE_SIGMAS = 3.0  # how far above the averaged noise a difference must be to be the figure's


def largest_first(sizes) -> list[tuple[int, int]]:
    """Window sizes ``(w, h)`` by area, largest first (ties by width, then height)."""
    return sorted(sizes, key=lambda s: (-s[0] * s[1], s))


@dataclass(frozen=True)
class Windows:
    """One scene's crop windows: ``sizes`` ``(n_output, 2)`` and top-left ``offsets``
    ``(n_output, 2)`` in pixels, inside the panel; a clip uses at most :data:`MAX_SIZES` sizes."""

    sizes: NDArray[np.int64]
    offsets: NDArray[np.int64]

    def at(self, j: int) -> tuple[int, int, int, int]:
        """``(x0, y0, w, h)`` of output frame ``j``."""
        return int(self.offsets[j, 0]), int(self.offsets[j, 1]), int(self.sizes[j, 0]), int(self.sizes[j, 1])

    @property
    def distinct(self) -> list[tuple[int, int]]:
        """The clip's window sizes ``(w, h)``, largest first."""
        return largest_first({(int(w), int(h)) for w, h in self.sizes})

    @property
    def largest(self) -> tuple[int, int]:
        return self.distinct[0]


@dataclass(frozen=True)
class PlatePlan:
    """How a run renders its panels: with a plate and windows per scene, or full frames
    (``windows`` None) for ``reason``."""

    windows: tuple[Windows, ...] | None
    reason: str
    spp: int = PLATE_SPP
    reach_m: float = 0.0

    @property
    def used(self) -> bool:
        return self.windows is not None

    def as_dict(self) -> dict:
        out = {"used": self.used, "reason": self.reason}
        if self.used:
            out.update(
                spp=self.spp,
                darkening_reach_m=round(self.reach_m, 3),
                window_sizes=[list(s) for s in largest_first({s for w in self.windows for s in w.distinct})],
            )
        return out


def sky_light_levels(look: Look) -> float:
    """8-bit levels by which the lit floor would darken if a figure took all of its sky light:
    the sky's share of the floor's light, times the floor's brightness, times the slope of the
    sRGB curve there."""
    env = look.environment
    sky = np.pi * float(LUMA @ (np.array(env.sky.color) * env.sky.intensity))
    dirs = sun_directions(env.sun.azimuth, env.sun.elevation, env.sun.lights, env.sun.spread)
    sun = np.pi * env.sun.irradiance * float(LUMA @ np.array(env.sun.color)) * np.maximum(dirs[:, 1], 0).mean()
    share = sky / (sky + sun) if sky + sun > 0 else 0.0
    albedo = float(np.mean([LUMA @ np.array(c) for c in look.ground.colors]))
    floor = max(env.exposure * albedo, 1e-4)  # linear
    slope = 1.055 / 2.4 * floor ** (1 / 2.4 - 1) if floor > 0.0031308 else 12.92
    return 255.0 * slope * floor * share


def darkening_reach(look: Look, figure_height: float) -> float:
    """Metres around a figure's footprint and shadow beyond which it darkens the floor by less
    than half an 8-bit level (the share in the table above, scaled by the figure's height)."""
    levels = sky_light_levels(look) * DARKENING_SHARE
    scale = figure_height / FIGURE_HEIGHT_M
    if levels[0] <= HALF_LEVEL:
        return float(DARKENING_AT_M[0] * scale)
    if levels[-1] > HALF_LEVEL:
        return float(DARKENING_AT_M[-1] * scale * np.sqrt(levels[-1] / HALF_LEVEL))  # the tail falls as 1/d^2
    k = int(np.argmax(levels <= HALF_LEVEL))
    a, b = np.log(levels[k - 1]), np.log(levels[k])
    t = (a - np.log(HALF_LEVEL)) / (a - b)
    d = np.exp((1 - t) * np.log(DARKENING_AT_M[k - 1]) + t * np.log(DARKENING_AT_M[k]))
    return float(d * scale)


def _ring(n: int = 8) -> NDArray[np.float64]:
    a = 2 * np.pi * np.arange(n) / n
    return np.stack([np.cos(a), np.zeros(n), np.sin(a)], axis=1) / np.cos(np.pi / n)  # circumscribes the circle


_BOX = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float64)


def changed_points(
    points: NDArray[np.float64], ground: float, suns: NDArray[np.float64], radius: float, reach: float
) -> NDArray[np.float64]:
    """``(..., M, 3)`` world points whose projection bounds what a figure changes in a frame:
    ``points`` ``(..., N, 3)`` (its joints) grown by ``radius``, and a ring of ``reach`` around
    each joint's footprint on the floor and its shadow along each sun direction ``suns`` ``(L, 3)``."""
    lead = points.shape[:-2]
    body = (points[..., :, None, :] + radius * _BOX).reshape(*lead, -1, 3)
    feet = points.copy()
    feet[..., 1] = ground
    shade = [feet]
    for s in suns:
        if s[1] <= 0:
            continue  # a sun below the horizon lights nothing
        length = np.minimum((points[..., 1] - ground) / s[1], MAX_SHADOW_M)
        shade.append(feet - length[..., None] * np.array([s[0], 0.0, s[2]]))
    floor = np.concatenate(shade, axis=-2)
    ring = (floor[..., :, None, :] + reach * _ring()).reshape(*lead, -1, 3)
    return np.concatenate([body, floor, ring], axis=-2)


def frame_boxes(cam: CameraPath, points: NDArray[np.float64], width: int, height: int) -> NDArray[np.int64] | None:
    """``(F, 4)`` pixel boxes ``(x0, y0, x1, y1)`` bounding ``points`` ``(F, M, 3)`` of each frame
    from a camera that stays put (its frame 0), or None when a point is behind it."""
    origin, target = cam[0]
    fwd = (target - origin) / np.linalg.norm(target - origin)
    if not cam.orthographic and ((points - origin) @ fwd).min() <= 0.01:
        return None
    px = project(cam, 0, points.reshape(-1, 3), width, height).reshape(*points.shape[:-1], 2)
    lo, hi = np.floor(px.min(axis=-2)) - 2, np.ceil(px.max(axis=-2)) + 2
    return np.stack(
        [np.maximum(lo[:, 0], 0), np.maximum(lo[:, 1], 0), np.minimum(hi[:, 0], width), np.minimum(hi[:, 1], height)],
        axis=1,
    ).astype(np.int64)


def window_sizes(need: NDArray[np.int64], k: int = MAX_SIZES) -> NDArray[np.int64]:
    """``(F, 2)`` window size of each frame, multiples of :data:`WINDOW_STEP` at least its
    ``need`` ``(F, 2)`` ``(w, h)``, from at most ``k`` sizes for the clip (each size is a kernel
    Dr.Jit compiles). The sizes are picked greedily for the fewest pixels in all: the largest
    first (every frame fits it), then each time the size that saves the most."""
    rounded = -(-need // WINDOW_STEP) * WINDOW_STEP
    candidates = np.unique(rounded, axis=0)
    chosen = [rounded.max(axis=0)]

    def areas(sizes: list[NDArray[np.int64]]) -> NDArray[np.float64]:
        """Each frame's pixels in the smallest chosen size it fits."""
        best = np.full(len(rounded), np.inf)
        for w, h in sizes:
            fits = (rounded[:, 0] <= w) & (rounded[:, 1] <= h)
            best = np.where(fits, np.minimum(best, float(w * h)), best)
        return best

    for _ in range(k - 1):
        total = areas(chosen).sum()
        saving, pick = max(((total - areas([*chosen, c]).sum(), tuple(c)) for c in candidates), key=lambda t: t[0])
        if saving <= 0:
            break
        chosen.append(np.array(pick))
    options = np.array(chosen)
    cost = np.where(
        (rounded[:, None, 0] <= options[None, :, 0]) & (rounded[:, None, 1] <= options[None, :, 1]),
        options[None, :, 0] * options[None, :, 1],
        np.iinfo(np.int64).max,
    )
    return options[np.argmin(cost, axis=1)]


def scene_windows(boxes: NDArray[np.int64] | None, width: int, height: int) -> Windows | None:
    """Each frame's window (:func:`window_sizes`, within the panel) centred on its box; None
    when the largest would cover most of the panel."""
    if boxes is None:
        return None
    b = boxes
    sizes = np.minimum(window_sizes(np.stack([b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], axis=1)), [width, height])
    if sizes[:, 0].max() * sizes[:, 1].max() > MOST_OF_PANEL * width * height:
        return None
    cx, cy = (b[:, 0] + b[:, 2]) // 2, (b[:, 1] + b[:, 3]) // 2
    offsets = np.stack(
        [
            np.clip(cx - sizes[:, 0] // 2, 0, width - sizes[:, 0]),
            np.clip(cy - sizes[:, 1] // 2, 0, height - sizes[:, 1]),
        ],
        axis=1,
    )
    return Windows(sizes.astype(np.int64), offsets.astype(np.int64))


def plate_strips(height: int, n: int = PLATE_STRIPS) -> list[tuple[int, int]]:
    """``(y0, h)`` of the horizontal strips a plate of ``height`` rows is rendered in: ``n`` of
    near-equal height (two sizes at most, so two kernels), always the same, whoever renders them."""
    edges = np.linspace(0, height, min(n, height) + 1).round().astype(int)
    return [(int(a), int(b - a)) for a, b in zip(edges[:-1], edges[1:])]


def static(cam: CameraPath) -> bool:
    """Whether the camera stays where it is over the whole clip (a fixed preset, not track or orbit)."""
    return bool(np.all(cam.origin == cam.origin[0]) and np.all(cam.target == cam.target[0]))


def plan_plates(job, mode: str = "auto") -> PlatePlan:
    """Whether ``job`` (a :class:`~pipeline.rendering.job.RenderJob`) renders with plates, and its
    windows: ``mode`` ``off`` never; ``auto`` when every scene's camera stays put and its window
    leaves most of the panel to the plate."""
    if mode == "off":
        return PlatePlan(None, "render.plate is off")
    if job.denoise:
        return PlatePlan(None, "the denoiser works on whole frames")
    if not all(static(cam) for cam in job.cameras):
        return PlatePlan(None, "the camera moves")
    if any(cam.orthographic for cam in job.cameras):
        return PlatePlan(None, "an orthographic camera has no principal point to move a window with")
    w, h = job.settings.width, job.settings.height
    suns = _suns(job.look)
    radius = float(max(job.rig.radii.max(initial=0.0), job.rig.joint_radii.max(initial=0.0)))
    height = max(float(np.max(p.poses.end[..., 1])) - job.ground for scene in job.scenes for p in scene)
    reach = darkening_reach(job.look, max(height, 0.1))
    out = []
    for scene, cam in zip(job.scenes, job.cameras):
        boxes = np.zeros((job.n_output, 4), np.int64)
        for a in range(0, job.n_output, CHUNK_FRAMES):  # a few MB of points at a time
            joints = np.concatenate(
                [
                    np.concatenate([p.poses.start[a : a + CHUNK_FRAMES], p.poses.end[a : a + CHUNK_FRAMES]], axis=1)
                    for p in scene
                ],
                axis=1,
            )
            got = frame_boxes(cam, changed_points(joints, job.ground, suns, radius, reach), w, h)
            if got is None:
                return PlatePlan(None, "a figure comes behind the camera", reach_m=reach)
            boxes[a : a + CHUNK_FRAMES] = got
        windows = scene_windows(boxes, w, h)
        if windows is None:
            return PlatePlan(None, "the figures' windows would cover most of the panel", reach_m=reach)
        out.append(windows)
    return PlatePlan(tuple(out), "a fixed camera", reach_m=reach)


def _suns(look: Look) -> NDArray[np.float64]:
    sun = look.environment.sun
    if sun.irradiance <= 0:
        return np.zeros((0, 3))
    return sun_directions(sun.azimuth, sun.elevation, sun.lights, sun.spread)


def level_slope(plate: NDArray[np.float32]) -> NDArray[np.float32]:
    """``(H, W)`` 8-bit sRGB levels per unit of linear light at each pixel of ``plate``
    ``(H, W, 3)`` (the sRGB curve's slope there, channels averaged): a frame's small differences
    from the plate, times this, are in levels."""
    x = np.clip(plate.mean(axis=-1), 1e-4, 1.0)
    return np.where(x <= 0.0031308, 12.92, 1.055 / 2.4 * np.power(x, 1 / 2.4 - 1)).astype(np.float32) * 255


def matte(window: NDArray[np.float32], plate: NDArray[np.float32], slope: NDArray[np.float32]) -> NDArray[np.float32]:
    """``(h, w)`` weight of the rendered ``window`` against the ``plate``'s pixels under it (both
    ``(h, w, 3)`` linear; ``slope`` their :func:`level_slope`): 1 where the figures change the
    picture, 0 where the difference is only the frame's noise, a ramp between (a difference
    matte). So the rectangle's floor away from the figure shows the clean plate, and no noisy
    box follows the figure.

    The difference is judged in 8-bit sRGB levels, averaged over :data:`MATTE_BOX` pixels; a
    pixel's noise is estimated in the window itself (the median absolute difference of every
    third pixel: most of a window is floor). Averaged differences under :data:`MATTE_SIGMAS`
    times the averaged noise, and under half a level, are noise."""
    d = (window - plate).mean(axis=-1) * slope
    sample = d[::3, ::3]
    sigma = 1.4826 * float(np.median(np.abs(sample - np.median(sample))))
    low = max(MATTE_SIGMAS * sigma / MATTE_BOX, HALF_LEVEL)
    level = np.abs(box_mean(d, MATTE_BOX))
    return np.clip((level - low) / low, 0.0, 1.0).astype(np.float32)
