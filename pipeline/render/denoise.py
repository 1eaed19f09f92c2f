"""Optional denoising with Intel Open Image Denoise on the CPU (the ``mitsuba-oidn`` package).

Measured on this project's scenes: it pays off only at very low spp (4 spp + OIDN is about
40 dB), and only with the box reconstruction filter the renderer uses (a gaussian filter
correlates the noise and OIDN then barely helps). With the multijitter sampler, 8 spp without a
denoiser already reaches about 41 dB, so denoising is off by default. The exception is
see-through surfaces: Mitsuba's mask BSDF lets each sample through or not by chance, which
speckles even at 64 spp, and there the denoiser pays for itself (docs/performance.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError


def denoise(linear: NDArray[np.float32], quality: str = "high") -> NDArray[np.float32]:
    """A denoised copy of a linear HDR image ``(H, W, 3)``."""
    try:
        import mitsuba_oidn
    except ImportError:
        raise InputError("render.denoise needs the mitsuba-oidn package: pip install 'mocap-pipeline[denoise]'",
                         key="render.denoise") from None
    q = {"high": mitsuba_oidn.Quality.High, "balanced": mitsuba_oidn.Quality.Balanced, "fast": mitsuba_oidn.Quality.Fast}[quality]
    out = mitsuba_oidn.denoise(np.ascontiguousarray(linear, dtype=np.float32), hdr=True, quality=q)
    return np.asarray(out, dtype=np.float32)[..., :3]
