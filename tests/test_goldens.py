"""Our own golden images: small seeded renders of the demo and of a real clip in each layout and
camera mode, compared with tests/goldens/ by the pytest plugin (`pytest --update-goldens` to
regenerate). Then the checks must catch real changes and tolerate another CPU and the other variant."""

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


@pytest.mark.parametrize(
    "change, sets",
    [
        ("capsule radius +10 %", ["view.radius_scale=1.1"]),
        ("camera turned by 1 degree", ["camera.azimuth=36"]),
        ("warp keys 110:80 -> 110:85", ["warp.keys=['110:85']"]),
    ],
)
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
    m = compare(
        read_image(GOLDENS / "demo_side_by_side" / "frame_00020.png"),
        images["frame_00021.png"],
        loaded.config.check.thresholds,
    )
    assert not m.passed


def test_two_renders_in_one_run_are_bit_identical_and_pass_the_goldens(variant):
    """Exact pixels hold on one machine: two renders here are the same bytes. The goldens were
    made on some machine, perhaps another CPU or libLLVM, whose kernels round a few pixels
    otherwise: against them, the thresholds decide."""
    from pipeline.checks.golden import render_check

    _, images, _ = render_check(load_config(DEMO))
    _, again, _ = render_check(load_config(DEMO))
    for name, img in images.items():
        np.testing.assert_array_equal(img, again[name])
    assert run_check(load_config(DEMO), GOLDENS).passed


def test_goldens_say_where_they_were_made_and_a_check_elsewhere_says_why_bytes_differ(tmp_path, variant):
    import json
    import shutil

    shutil.copytree(GOLDENS / "demo_side_by_side", tmp_path / "demo_side_by_side")
    meta_path = tmp_path / "demo_side_by_side" / "golden.json"
    meta = json.loads(meta_path.read_text())
    assert {"cpu", "isa", "libllvm", "mitsuba", "drjit", "variant"} <= set(meta["pixels"])
    meta["pixels"].update(cpu="Another CPU", isa=["avx", "avx2", "sse4_2"])
    meta_path.write_text(json.dumps(meta))
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipeline",
            "check",
            str(DEMO),
            "--golden",
            str(tmp_path),
            "--report",
            str(tmp_path / "report"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2/2 images match" in r.stdout
    assert "note: exact pixels are not expected here (CPU Another CPU there" in r.stdout
    assert "instruction sets differ (only here:" in r.stdout


ANOTHER_CPU = """
import ctypes, json, sys
from pathlib import Path
import numpy as np
from pipeline.rendering.variant import select_variant
select_variant("llvm_ad_rgb")
import drjit as dr
dr.eval(dr.llvm.Float(1.0) + 1)  # the LLVM backend is up
core = ctypes.CDLL(str(Path(dr.__file__).parent / "libdrjit-core.so"))
set_target = getattr(core, "_Z19jit_llvm_set_targetPKcS0_j", None)  # jit_llvm_set_target(cpu, features, width)
if set_target is None:
    print(json.dumps({"skip": "this Dr.Jit exports no jit_llvm_set_target"}))
    sys.exit()
set_target(b"haswell", b"+avx,+avx2,+fma,+f16c,+bmi,+bmi2,+sse4.2,-avx512f", ctypes.c_uint(8))
from pipeline.checks.golden import render_check, run_check
from pipeline.config.load import load_config
from pipeline.outputs.images import read_image
cfg, goldens = Path(sys.argv[1]), Path(sys.argv[2])
_, images, _ = render_check(load_config(cfg))
off = sum(int((img != (read_image(goldens / cfg.stem / n) * 255).round().astype(np.uint8)).sum())
          for n, img in images.items())
print(json.dumps({"off": off, "passed": run_check(load_config(cfg), goldens).passed}))
"""


def test_goldens_pass_when_the_kernels_are_compiled_for_another_cpu(variant):
    """The issue's red CI, reproduced on one machine: Dr.Jit compiles the kernels for an
    AVX2-only Haswell instead of this CPU. A few values then differ from the goldens by a level or
    three (as on a real AVX2 machine), and the check passes."""
    import json

    if variant.variant != "llvm_ad_rgb":
        pytest.skip("needs llvm_ad_rgb")
    r = subprocess.run(
        [sys.executable, "-c", ANOTHER_CPU, str(DEMO), str(GOLDENS)], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    if "skip" in out:
        pytest.skip(out["skip"])
    assert out["off"] > 0, "the other target made the same bytes: the test proves nothing here"
    assert out["passed"]


def test_goldens_made_with_one_variant_pass_with_the_other(variant, tmp_path):
    """The goldens were made with llvm_ad_rgb; scalar_rgb draws other samples but must pass."""
    other = "scalar_rgb" if variant.variant == "llvm_ad_rgb" else "llvm_ad_rgb"
    if other == "llvm_ad_rgb":
        pytest.skip("llvm_ad_rgb is not available here")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipeline",
            "check",
            str(DEMO),
            "--golden",
            str(GOLDENS),
            "--set",
            f"render.variant={other}",
            "--report",
            str(tmp_path / "report"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2/2 images match" in r.stdout


@pytest.mark.parametrize("text", ["[]", "{", '"made"'])
def test_a_golden_json_that_is_no_mapping_is_bad_input_naming_it(tmp_path, text):
    from pipeline.checks.golden import META, golden_meta
    from pipeline.errors import InputError

    (tmp_path / META).write_text(text)
    with pytest.raises(InputError, match="golden.json") as err:
        golden_meta(tmp_path)
    assert "expected" in str(err.value)
    (tmp_path / META).write_text('{"pixels": {}}')
    assert golden_meta(tmp_path) == {"pixels": {}}
