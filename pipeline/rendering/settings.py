"""How an image is sampled: size, samples per pixel, integrator, sampler.

Plain data without Mitsuba, so a process that only plans a run (the CLI's parent of the render
workers, ``validate``, ``--dry-run``) never imports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SAMPLERS = ("multijitter", "ldsampler", "stratified", "independent")


def effective_spp(sampler: str, spp: int) -> int:
    """The sample count a Mitsuba sampler really takes for a requested ``spp``.

    multijitter uses ``x * ceil(spp / x)`` with ``x = floor(sqrt(spp))`` (32 -> 35), stratified
    the next square, ldsampler the next power of 4; independent takes any count.
    """
    spp = max(1, int(spp))
    if sampler == "multijitter":
        x = math.isqrt(spp)
        return x * -(-spp // x)
    if sampler == "stratified":
        r = math.isqrt(spp)
        return (r if r * r == spp else r + 1) ** 2
    if sampler == "ldsampler":
        p = 4
        while p < spp:
            p *= 4
        return p
    return spp


@dataclass(frozen=True)
class RenderSettings:
    """Image size and how it is sampled.

    ``sampler`` defaults to ``multijitter``: at the same cost per sample it is about 15 dB less
    noisy than Mitsuba's default ``independent`` (see docs/performance.md). The film uses
    the ``box`` reconstruction filter: faster than the default gaussian, and renders are then
    bit-identical across runs and thread counts.
    """

    width: int
    height: int
    spp: int = 16
    integrator: str = "path"
    max_depth: int = 4
    sampler: str = "multijitter"

    def __post_init__(self) -> None:
        # the count the sampler really takes, so what is recorded is what ran
        object.__setattr__(self, "spp", effective_spp(self.sampler, self.spp))
