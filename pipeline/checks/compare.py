"""Comparing a rendered image with its reference (OpenImageIO's compare), and pictures of the
difference.

Images are compared as displayed: sRGB values in [0, 1] (8-bit files scaled). An image fails
when more than ``failpercent`` % of its pixels differ by more than ``fail`` in some channel, or
when its PSNR is below ``psnr`` dB (the spirit of ``oiiotool --fail/--failpercent``), or when
either image has a pixel that is not a finite number (NaN or Inf: a broken render, never a match).

The default thresholds come from measurement (docs/golden-checks.md): at 64 spp and
320x120, llvm_ad_rgb and scalar_rgb renders of the same frame differ by Monte Carlo noise only
(PSNR >= 45.9 dB, at most 0.008 % of pixels over 0.1), while a 10 % thicker bone, the
neighbouring frame, a 1 degree camera turn or other warp keys give PSNR <= 39.2 dB and
0.2-0.6 % of pixels over 0.1.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import OpenImageIO as oiio
from numpy.typing import NDArray

from pipeline.config.models import Thresholds
from pipeline.errors import InputError
from pipeline.raster.buffers import image_buf


@dataclass(frozen=True)
class Metrics:
    """How two images differ (values in [0, 1])."""

    mean_error: float
    rms_error: float
    psnr: float
    max_error: float
    max_at: tuple[int, int]
    n_fail: int
    fail_percent: float
    n_pixels: int
    passed: bool
    reasons: tuple[str, ...]
    n_nonfinite: tuple[int, int] = (0, 0)  # pixels with a NaN or Inf in (reference, candidate)

    @property
    def identical(self) -> bool:
        return self.max_error == 0.0 and self.n_nonfinite == (0, 0)

    def as_dict(self) -> dict:
        """Strict JSON data: an infinite PSNR (identical images) is ``null`` beside ``identical``."""
        d = asdict(self)
        d["max_at"] = list(self.max_at)
        d["reasons"] = list(self.reasons)
        d["n_nonfinite"] = dict(zip(("reference", "candidate"), self.n_nonfinite))
        d["psnr"] = self.psnr if np.isfinite(self.psnr) else None
        d["identical"] = self.identical
        return d


def as_float(img: NDArray) -> NDArray[np.float32]:
    """An image as float RGB in [0, 1] (uint8 scaled; alpha dropped)."""
    a = np.asarray(img)
    a = a.astype(np.float32) / 255.0 if a.dtype == np.uint8 else a.astype(np.float32)
    if a.ndim == 2:
        a = a[..., None]
    return a[..., :3] if a.shape[-1] >= 3 else np.repeat(a[..., :1], 3, axis=-1)


def compare(reference: NDArray, candidate: NDArray, thresholds: Thresholds = Thresholds(), name: str = "image") -> Metrics:
    """Metrics of ``candidate`` against ``reference`` (both ``(H, W, C)``) and whether it passes."""
    ref, cand = as_float(reference), as_float(candidate)
    if ref.shape != cand.shape:
        raise InputError(f"size mismatch for {name}: reference {ref.shape[1]}x{ref.shape[0]}, "
                         f"candidate {cand.shape[1]}x{cand.shape[0]}")
    bad = tuple(int((~np.isfinite(a)).any(axis=-1).sum()) for a in (ref, cand))
    if any(bad):  # the metrics are of the finite pixels; the others fail below
        ref, cand = (np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0) for a in (ref, cand))
    r = oiio.ImageBufAlgo.compare(image_buf(cand), image_buf(ref), thresholds.fail, thresholds.fail / 2)
    n = ref.shape[0] * ref.shape[1]
    pct = 100.0 * r.nfail / n
    psnr = float(r.PSNR) if np.isfinite(r.PSNR) else float("inf")
    reasons = [f"{k} pixels of the {role} are not finite numbers (NaN or Inf)"
               for k, role in zip(bad, ("reference", "candidate")) if k]
    if pct > thresholds.failpercent:
        reasons.append(f"{pct:.3g}% of pixels differ by more than {thresholds.fail:g} (limit {thresholds.failpercent:g}%)")
    if psnr < thresholds.psnr:
        reasons.append(f"PSNR {psnr:.1f} dB is below {thresholds.psnr:g} dB")
    return Metrics(float(r.meanerror), float(r.rms_error), psnr, float(r.maxerror), (int(r.maxx), int(r.maxy)),
                   int(r.nfail), pct, n, not reasons, tuple(reasons), bad)


def difference_image(reference: NDArray, candidate: NDArray, fail: float) -> NDArray[np.float32]:
    """``|candidate - reference|`` scaled so that an error of ``fail`` shows at half brightness."""
    d = np.abs(as_float(candidate) - as_float(reference))
    return np.clip(d * (0.5 / fail), 0.0, 1.0)


def heat_map(reference: NDArray, candidate: NDArray, fail: float) -> NDArray[np.float32]:
    """The largest channel error per pixel through a colour map (black: none; bright: 2 x fail)."""
    from matplotlib import colormaps  # matplotlib takes over a second to import; only heat maps need it

    d = np.abs(as_float(candidate) - as_float(reference)).max(axis=-1)
    return colormaps["inferno"](np.clip(d / (2.0 * fail), 0.0, 1.0))[..., :3].astype(np.float32)
