"""Golden-image checks of a config: render its ``check`` frames and compare them with goldens.

Goldens live in ``GOLDEN_DIR/<name>/frame_NNNNN.png`` with a ``golden.json`` saying how they
were made (variant, versions, size, spp, seed) and on what (``pixels``: the CPU, its instruction
sets, libLLVM, Mitsuba and Dr.Jit, which decide exact pixels: :mod:`pipeline.machine`). Check
renders are small, unlabelled, seeded and rendered at the ``check`` section's size and spp; the
thresholds tolerate the Monte Carlo difference between Mitsuba's CPU variants (so goldens made
with llvm_ad_rgb pass on a machine that only has scalar_rgb) but not a real change of the
pictures.

Updating (``--update`` or ``MOCAP_UPDATE_GOLDENS=1``) first compares and reports, then rewrites
only the goldens that differ or are missing, and removes those no longer checked.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline import atomic
from pipeline.checks.report import Summary, diff_images
from pipeline.checks.update import UPDATE_ENV
from pipeline.config.load import LoadedConfig, load_config, where
from pipeline.errors import InputError
from pipeline.jobs.plan import make_plan
from pipeline.machine import differences, package_versions, pixel_identity
from pipeline.outputs.images import read_image, write_png
from pipeline.rendering.variant import select_variant

META = "golden.json"


@dataclass
class CheckResult:
    name: str
    summary: Summary
    golden_dir: Path
    updated: list[str]
    created: list[str]
    removed: list[str]
    elsewhere: list[str]  # how the goldens' machine differs from this one (empty: exact pixels expected)

    @property
    def passed(self) -> bool:
        return self.summary.passed


def check_settings(loaded: LoadedConfig) -> LoadedConfig:
    """The config as its check renders it: the check section's size, spp and seed, no denoiser."""
    c = loaded.config.check
    w, h = c.resolution
    sets = [f"render.resolution=[{w},{h}]", f"render.spp={c.spp}", f"render.seed={c.seed}", "render.denoise=false"]
    return load_config(loaded.path, list(loaded.sets) + sets, loaded.data_root)


def render_check(loaded: LoadedConfig) -> tuple[str, dict[str, np.ndarray], dict]:
    """``(name, {file name: (H, W, 3) uint8}, metadata)`` of the config's check frames."""
    from pipeline.rendering.views import FrameRenderer  # loads Mitsuba: after the variant is set

    checked = check_settings(loaded)
    plan = make_plan(checked)
    frames = loaded.config.check.frames
    if frames is None:
        frames = sorted({0, plan.n_output // 2, plan.n_output - 1})
    for j in frames:
        if not 0 <= j < plan.n_output:
            raise InputError(
                f"check frame {j} is outside the output (frames 0..{plan.n_output - 1})",
                **where(loaded, "check", "frames"),
            )
    choice = select_variant(checked.config.render.variant)
    renderer = FrameRenderer(plan.job, denoise=False)
    images = {f"frame_{j:05d}.png": renderer.frame(int(j), labels=False).image for j in frames}

    v = package_versions()
    meta = {
        "config": loaded.name,
        "frames": list(map(int, frames)),
        "resolution": list(plan.resolution),
        "spp": plan.settings.spp,
        "seed": checked.config.render.seed,
        "variant": choice.variant,
        "versions": {k: v[k] for k in ("mitsuba", "drjit", "OpenImageIO") if k in v},
        "render_key": plan.render_key,
        "pixels": pixel_identity(choice.variant, choice.llvm_version, v),
    }
    return loaded.name, images, meta


def run_check(
    loaded: LoadedConfig, golden_root: Path, update: bool = False, report_dir: Path | None = None
) -> CheckResult:
    """Render the check frames of ``loaded`` and compare them with ``golden_root/<name>/``."""
    name, images, meta = render_check(loaded)
    gdir = Path(golden_root) / name
    atomic.inside(golden_root, gdir)
    have = {n for n in images if (gdir / n).is_file()}
    missing = sorted(set(images) - have)
    if missing and not update:
        raise InputError(f"no golden for {', '.join(missing)} in {gdir}; create them with --update (or {UPDATE_ENV}=1)")
    pairs = [(n, read_image(gdir / n), images[n]) for n in sorted(have)]
    summary = diff_images(pairs, loaded.config.check.thresholds, str(gdir), f"{name} (rendered now)", report_dir)
    made = golden_meta(gdir) or {}
    updated, created, removed = [], [], []
    if update:
        gdir.mkdir(parents=True, exist_ok=True)
        for e in summary.failed:
            write_png(gdir / e.name, images[e.name])
            updated.append(e.name)
        for n in missing:
            write_png(gdir / n, images[n])
            created.append(n)
        for old in sorted(gdir.glob("frame_*.png")):
            if re.fullmatch(r"frame_\d{5}\.png", old.name) and old.name not in images:
                old.unlink()
                removed.append(old.name)
        if updated or created or removed or "pixels" not in made:
            atomic.write_text(gdir / META, json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return CheckResult(name, summary, gdir, updated, created, removed, differences(made.get("pixels"), meta["pixels"]))


def golden_meta(gdir: Path) -> dict | None:
    """What ``golden.json`` says of how the goldens were made; None when there is none, an
    :class:`InputError` naming it when it is not a JSON mapping."""
    p = Path(gdir) / META
    if not p.is_file():
        return None
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read it as JSON ({exc}): expected the file a check writes", p) from None
    if not isinstance(data, dict):
        raise InputError(f"holds a JSON {type(data).__name__}: expected a mapping (the file a check writes)", p)
    return data
