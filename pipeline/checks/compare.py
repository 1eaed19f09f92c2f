"""Comparing a rendered image with its reference (OpenImageIO's compare), and pictures of the
difference.

Images are compared as displayed: sRGB values in [0, 1] (8-bit files scaled; a linear EXR set
against an 8- or 16-bit file is encoded as sRGB first, :mod:`pipeline.checks.report`). The
metrics are OpenImageIO's (``oiiotool --diff``: mean and RMS error over every channel value,
PSNR from the RMS, the largest channel error and its first pixel, the pixels with a channel
over ``fail``), summed over bands of rows so that large images need little memory. An image fails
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
from numpy.typing import NDArray

from pipeline.config.models import Thresholds
from pipeline.errors import InputError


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


@dataclass
class Sums:
    """Running sums of a comparison over bands of rows, so that two large images are compared
    without holding either whole as floats (:func:`compare_files`)."""

    n_pixels: int = 0
    abs_sum: float = 0.0
    sq_sum: float = 0.0
    max_error: float = 0.0
    max_at: tuple[int, int] = (0, 0)
    n_fail: int = 0
    n_bad: tuple[int, int] = (0, 0)
    channels: int = 3

    def add(self, ref: NDArray[np.float32], cand: NDArray[np.float32], y0: int, fail: float) -> None:
        """Rows ``y0 ..`` of both images, float RGB ``(h, W, 3)``."""
        bad = [int((~np.isfinite(a)).any(axis=-1).sum()) for a in (ref, cand)]
        if any(bad):  # the metrics are of the finite pixels; the others fail in metrics()
            ref, cand = (np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0) for a in (ref, cand))
        d = np.abs(cand.astype(np.float64) - ref)
        per_pixel = d.max(axis=-1)
        at = int(np.argmax(per_pixel))
        if per_pixel.size and per_pixel.flat[at] > self.max_error:
            self.max_error = float(per_pixel.flat[at])
            self.max_at = (at % per_pixel.shape[1], y0 + at // per_pixel.shape[1])
        self.n_pixels += per_pixel.size
        self.abs_sum += float(d.sum())
        self.sq_sum += float(np.square(d).sum())
        self.n_fail += int((per_pixel > fail).sum())
        self.n_bad = (self.n_bad[0] + bad[0], self.n_bad[1] + bad[1])
        self.channels = d.shape[-1]

    def metrics(self, thresholds: Thresholds) -> Metrics:
        n, values = self.n_pixels, max(1, self.n_pixels * self.channels)
        rms = float(np.sqrt(self.sq_sum / values))
        psnr = 20.0 * float(np.log10(1.0 / rms)) if rms > 0 else float("inf")
        pct = 100.0 * self.n_fail / max(n, 1)
        reasons = [
            f"{k} pixels of the {role} are not finite numbers (NaN or Inf)"
            for k, role in zip(self.n_bad, ("reference", "candidate"))
            if k
        ]
        if pct > thresholds.failpercent:
            reasons.append(
                f"{pct:.3g}% of pixels differ by more than {thresholds.fail:g} (limit {thresholds.failpercent:g}%)"
            )
        if psnr < thresholds.psnr:
            reasons.append(f"PSNR {psnr:.1f} dB is below {thresholds.psnr:g} dB")
        return Metrics(
            self.abs_sum / values,
            rms,
            psnr,
            self.max_error,
            self.max_at,
            self.n_fail,
            pct,
            n,
            not reasons,
            tuple(reasons),
            self.n_bad,
        )


def compare(
    reference: NDArray, candidate: NDArray, thresholds: Thresholds = Thresholds(), name: str = "image"
) -> Metrics:
    """Metrics of ``candidate`` against ``reference`` (both ``(H, W, C)``) and whether it passes."""
    ref, cand = as_float(reference), as_float(candidate)
    if ref.shape != cand.shape:
        raise InputError(
            f"size mismatch for {name}: reference {ref.shape[1]}x{ref.shape[0]}, "
            f"candidate {cand.shape[1]}x{cand.shape[0]}"
        )
    sums = Sums()
    sums.add(ref, cand, 0, thresholds.fail)
    return sums.metrics(thresholds)


def difference_image(reference: NDArray, candidate: NDArray, fail: float) -> NDArray[np.float32]:
    """``|candidate - reference|`` scaled so that an error of ``fail`` shows at half brightness."""
    d = np.abs(as_float(candidate) - as_float(reference))
    return np.clip(d * (0.5 / fail), 0.0, 1.0)


def heat_map(reference: NDArray, candidate: NDArray, fail: float) -> NDArray[np.float32]:
    """The largest channel error per pixel through a colour map (black: none; bright: 2 x fail)."""
    return heat_colors(np.abs(as_float(candidate) - as_float(reference)).max(axis=-1), fail)


def heat_colors(error: NDArray, fail: float) -> NDArray[np.float32]:
    """``(H, W)`` errors as ``(H, W, 3)`` colours of the heat map (black: none; bright: 2 x fail)."""
    from matplotlib import colormaps  # matplotlib takes over a second to import; only heat maps need it

    return colormaps["inferno"](np.clip(error / (2.0 * fail), 0.0, 1.0))[..., :3].astype(np.float32)
