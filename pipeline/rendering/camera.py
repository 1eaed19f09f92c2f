"""Camera paths: where the camera is and looks in every frame (pure numpy, no Mitsuba).

Modes:

- ``fixed``: one view framing everything the panels show over the whole clip (both motions
  when they are shown together), so the motions move through a still frame;
- ``track``: follows the root, smoothed over time (a Gaussian of ``smoothing`` seconds) so it
  does not shake, at a fixed height, distance and angle;
- ``orbit``: circles the framed box by ``orbit`` degrees over the clip.

Angles are in degrees: ``azimuth`` around the up (Y) axis from +Z towards +X, ``elevation``
above the horizon, ``fov`` the vertical field of view. ``distance`` defaults to what frames the
subject with ``margin`` to spare. ``orthographic`` projection keeps the same framing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

MODES = ("fixed", "track", "orbit")
PROJECTIONS = ("perspective", "orthographic")


@dataclass(frozen=True)
class CameraSpec:
    """How a camera frames its scene (see the module docstring); the config's ``Camera`` model
    holds the defaults and the ranges."""

    mode: str  # one of MODES
    projection: str  # one of PROJECTIONS
    fov: float  # vertical, degrees
    azimuth: float  # degrees
    elevation: float  # degrees
    distance: float | None  # metres; None: what frames the subject
    smoothing: float  # track: seconds
    orbit: float  # orbit: degrees over the clip
    margin: float  # framing margin, >= 1
    target_height: float | None  # metres; None: the subject's centre

    def __post_init__(self) -> None:
        if self.mode not in MODES or self.projection not in PROJECTIONS:
            raise ValueError(
                f"expected a mode of {MODES} and a projection of {PROJECTIONS}, "
                f"got {self.mode!r} and {self.projection!r}"
            )


@dataclass(frozen=True)
class CameraPath:
    """Per-frame camera.

    Attributes
    ----------
    origin, target : (F, 3) float64
        Camera position and the point it looks at, metres.
    up : (3,) float64
    fov : float
        Vertical field of view, degrees (perspective).
    half_height : float
        Half the view's height at the target, metres (the orthographic scale).
    orthographic : bool
    """

    origin: NDArray[np.float64]
    target: NDArray[np.float64]
    up: NDArray[np.float64]
    fov: float
    half_height: float
    orthographic: bool

    def __getitem__(self, frame: int) -> tuple[NDArray, NDArray]:
        return self.origin[frame], self.target[frame]


def view_direction(azimuth: ArrayLike, elevation: ArrayLike) -> NDArray[np.float64]:
    """Unit vectors ``(..., 3)`` at ``azimuth`` degrees around the up (Y) axis from +Z towards +X
    and ``elevation`` degrees above the horizon (from the target towards the camera, or towards
    a light)."""
    az, el = np.deg2rad(np.asarray(azimuth, dtype=np.float64)), np.deg2rad(np.asarray(elevation, dtype=np.float64))
    return np.stack(np.broadcast_arrays(np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)), axis=-1)


def _fit_distance(radius: float, spec: CameraSpec, aspect: float) -> float:
    """Distance at which a sphere of ``radius`` fills the narrower field of view (with margin)."""
    half_v = np.deg2rad(spec.fov) / 2
    half_h = np.arctan(np.tan(half_v) * aspect)
    return spec.margin * radius / np.sin(min(half_v, half_h))


def camera_paths(
    spec: CameraSpec,
    roots: list[NDArray[np.float64]],
    bounds: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    reach: float,
    fps: float,
    aspect: float,
    shared: bool,
) -> list[CameraPath]:
    """One camera path per panel.

    Parameters
    ----------
    roots : list of (F, 3)
        Root trajectory of each panel's motion, resampled to the output frames.
    bounds : list of (lo, hi)
        Box around each panel's geometry over all output frames.
    reach : float
        Radius around the root that holds the figure in any frame (for ``track``), metres.
    fps : float
        Output frame rate (for the smoothing time).
    aspect : float
        Panel width / height.
    shared : bool
        Whether the panels frame the union of all boxes with one camera (``fixed`` and ``orbit``
        in side-by-side views, where the two motions share a still frame).
    """
    n = len(roots[0])
    up = np.array([0.0, 1.0, 0.0])
    if spec.elevation > 89.0:
        up = np.array([0.0, 0.0, -1.0])  # looking straight down: "up" on screen is -Z
    paths = []
    if spec.mode in ("fixed", "orbit"):
        boxes = [(np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0))] if shared else bounds
        for lo, hi in boxes * len(roots) if shared else boxes:
            centre = (lo + hi) / 2
            if spec.target_height is not None:
                centre = centre.copy()
                centre[1] = spec.target_height
            radius = float(np.linalg.norm(hi - lo) / 2)
            dist = spec.distance or _fit_distance(radius, spec, aspect)
            turn = spec.orbit if spec.mode == "orbit" else 0.0
            dirs = view_direction(spec.azimuth + turn * np.arange(n) / max(n - 1, 1), spec.elevation)  # (n, 3)
            target = np.tile(centre, (n, 1))
            paths.append(
                CameraPath(
                    target + dist * dirs, target, up, spec.fov, spec.margin * radius, spec.projection == "orthographic"
                )
            )
        return paths

    # track: follow each panel's own root
    sigma = max(spec.smoothing * fps, 0.0)
    dist = spec.distance or _fit_distance(reach, spec, aspect)
    d = view_direction(spec.azimuth, spec.elevation)
    from scipy.ndimage import gaussian_filter1d  # here: render workers unpickle cameras, never smooth them

    for root, (lo, hi) in zip(roots, bounds):
        smooth = gaussian_filter1d(root, sigma, axis=0, mode="nearest") if sigma > 0 and n > 1 else root.copy()
        target = smooth.copy()
        target[:, 1] = spec.target_height if spec.target_height is not None else float(np.mean(root[:, 1]))
        paths.append(
            CameraPath(target + dist * d, target, up, spec.fov, spec.margin * reach, spec.projection == "orthographic")
        )
    return paths


def project(path: CameraPath, frame: int, points: NDArray[np.float64], width: int, height: int) -> NDArray[np.float64]:
    """Pixel coordinates ``(N, 2)`` (x right, y down, pixel centres at .5) of world ``points`` (N, 3)."""
    origin, target = path[frame]
    fwd = target - origin
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, path.up)
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, fwd)
    rel = points - origin
    x, y, z = rel @ right, rel @ cam_up, rel @ fwd
    if path.orthographic:
        scale = height / (2.0 * path.half_height)
        return np.stack([width / 2 + x * scale, height / 2 - y * scale], -1)
    f = (height / 2) / np.tan(np.deg2rad(path.fov) / 2)
    return np.stack([width / 2 + f * x / z, height / 2 - f * y / z], -1)
