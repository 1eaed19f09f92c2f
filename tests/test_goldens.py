"""Our own golden images: small seeded renders of the demo and of a real clip in each layout and
camera mode, compared with tests/goldens/ by the pytest plugin (`pytest --update-goldens` to
regenerate). Then the checks must catch real changes and tolerate the other CPU variant."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.checks.compare import compare
from pipeline.checks.golden import run_check
from pipeline.config.load import load_config
from pipeline.outputs.images import read_image

pytestmark = pytest.mark.render

HERE = Path(__file__).parent
CONFIGS = HERE / "golden_configs"
GOLDENS = HERE / "goldens"
DEMO = CONFIGS / "demo_side_by_side.yaml"


def _needs_data(cfg: Path, mocap_dir) -> None:
    if "data:" in cfg.read_text() and mocap_dir is None:
        pytest.skip("needs ../shared/mocap")


@pytest.mark.parametrize("cfg", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.stem)
def test_renders_match_their_goldens(golden, variant, cfg, request):
    if "data:" in cfg.read_text():
        request.getfixturevalue("mocap_dir")
    golden.check_config(cfg)


@pytest.mark.parametrize("change, sets", [
    ("capsule radius +10 %", ["view.radius_scale=1.1"]),
    ("camera turned by 1 degree", ["camera.azimuth=36"]),
    ("warp keys 110:80 -> 110:85", ["warp.keys=['110:85']"]),
])
def test_a_real_change_fails_with_a_diff_that_shows_it(tmp_path, variant, change, sets):
    result = run_check(load_config(DEMO, sets), GOLDENS, report_dir=tmp_path / "report")
    assert not result.passed, change
    for e in result.summary.failed:
        heat = read_image(tmp_path / "report" / e.images["heat"])
        diff = read_image(tmp_path / "report" / e.images["difference"])
        assert diff.max() > 0.5  # the change stands out in the scaled difference ...
        strong = (diff.max(axis=-1) > 0.5).mean()
        assert 0.0005 < strong < 0.2  # ... in a small part of the frame (the figure), not everywhere
        assert heat.shape == diff.shape


def test_the_neighbouring_frame_fails(variant):
    """Frame 21 against frame 20's golden (one frame swapped for its neighbour)."""
    from pipeline.checks.golden import render_check

    loaded = load_config(DEMO, ["check.frames=[21]"])
    _, images, _ = render_check(loaded)
    m = compare(read_image(GOLDENS / "demo_side_by_side" / "frame_00020.png"), images["frame_00021.png"],
                loaded.config.check.thresholds)
    assert not m.passed


def test_a_re_render_passes_and_is_bit_identical_in_the_same_variant(variant):
    from pipeline.checks.golden import golden_meta, render_check

    meta = golden_meta(GOLDENS / "demo_side_by_side")
    _, images, now = render_check(load_config(DEMO))
    _, again, _ = render_check(load_config(DEMO))
    for name, img in images.items():
        np.testing.assert_array_equal(img, again[name])  # two runs: the same bytes
    if meta["variant"] == now["variant"] and meta["versions"] == now["versions"]:
        for name, img in images.items():
            golden_img = (read_image(GOLDENS / "demo_side_by_side" / name) * 255).round().astype(np.uint8)
            np.testing.assert_array_equal(img, golden_img)


def test_goldens_made_with_one_variant_pass_with_the_other(variant, tmp_path):
    """The goldens were made with llvm_ad_rgb; scalar_rgb draws other samples but must pass."""
    other = "scalar_rgb" if variant.variant == "llvm_ad_rgb" else "llvm_ad_rgb"
    if other == "llvm_ad_rgb":
        pytest.skip("llvm_ad_rgb is not available here")
    r = subprocess.run([sys.executable, "-m", "pipeline", "check", str(DEMO), "--golden", str(GOLDENS),
                        "--set", f"render.variant={other}", "--report", str(tmp_path / "report")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2/2 images match" in r.stdout
