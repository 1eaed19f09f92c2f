"""Optional denoising with Intel Open Image Denoise on the CPU (the ``mitsuba-oidn`` package).

It pays off only at very low spp, and only with the box reconstruction filter the renderer
uses (a gaussian filter correlates the noise and OIDN then barely helps); with multijitter,
the default 8 spp is clean without it, so denoising is off by default. The exception is
see-through surfaces: Mitsuba's mask BSDF lets each sample through or not by chance, which
speckles even at high spp, and there the denoiser pays for itself (docs/performance.md).
"""

from __future__ import annotations

import importlib.util

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError

NO_DENOISER = "denoising needs the mitsuba-oidn package: pip install 'mocap-pipeline[denoise]'"


def denoiser_installed() -> bool:
    """Whether :func:`denoise` can run here (checked when a run is planned, not in its workers)."""
    return importlib.util.find_spec("mitsuba_oidn") is not None


def denoise(linear: NDArray[np.float32], quality: str = "high") -> NDArray[np.float32]:
    """A denoised copy of a linear HDR image ``(H, W, 3)``."""
    try:
        import mitsuba_oidn  # optional: only a run that denoises needs it
    except ImportError:
        raise InputError(NO_DENOISER) from None
    q = {
        "high": mitsuba_oidn.Quality.High,
        "balanced": mitsuba_oidn.Quality.Balanced,
        "fast": mitsuba_oidn.Quality.Fast,
    }[quality]
    out = mitsuba_oidn.denoise(np.ascontiguousarray(linear, dtype=np.float32), hdr=True, quality=q)
    return np.asarray(out, dtype=np.float32)[..., :3]
