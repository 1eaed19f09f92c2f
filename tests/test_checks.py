"""The diff command: metrics, thresholds, report, exit codes."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.outputs.images import write_png


def image(seed: int = 0, noise: float = 0.0, shape=(60, 80)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0 : shape[0], 0 : shape[1]]
    base = np.stack([x / shape[1], y / shape[0], 0.5 + 0 * x], -1)
    return np.clip(base + noise * rng.standard_normal(base.shape), 0, 1).astype(np.float32)


@pytest.fixture
def folders(tmp_path):
    ref, cand = tmp_path / "ref", tmp_path / "cand"
    for j in range(3):
        write_png(ref / f"frame_{j:05d}.png", image())
        write_png(cand / f"frame_{j:05d}.png", image())
    return ref, cand


def test_identical_folders_pass(folders, tmp_path, capsys):
    ref, cand = folders
    assert main(["diff", str(ref), str(cand), "--report", str(tmp_path / "r")]) == 0
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["passed"] and len(summary["images"]) == 3
    assert summary["images"][0]["identical"] and summary["images"][0]["psnr"] is None  # strict JSON: no Infinity
    assert "3/3 images match" in capsys.readouterr().out


def test_a_changed_frame_fails_with_diff_images_and_a_report_that_references_only_existing_files(
    folders, tmp_path, capsys
):
    ref, cand = folders
    changed = image()
    changed[20:30, 30:50] = [1.0, 0.0, 0.0]  # a red bar
    write_png(cand / "frame_00001.png", changed)
    report = tmp_path / "r"
    assert main(["diff", str(ref), str(cand), "--report", str(report)]) == 1
    out = capsys.readouterr().out
    assert "FAIL frame_00001.png" in out and "2/3 images match" in out
    page = (report / "index.html").read_text()
    refs = re.findall(r"""(?:src|href)=['"]([^'"]+)['"]""", page)
    assert refs and all((report / r).is_file() for r in refs)
    assert {
        "images/frame_00001.png.reference.png",
        "images/frame_00001.png.difference.png",
        "images/frame_00001.png.heat.png",
    } <= set(refs)
    summary = json.loads((report / "summary.json").read_text())
    assert summary["failed"] == ["frame_00001.png"]
    from pipeline.outputs.images import read_image

    diff = read_image(report / "images/frame_00001.png.difference.png")
    assert diff[25, 40].max() > 0.9 and diff[5, 5].max() < 0.01  # bright where the bar is, dark elsewhere


def test_thresholds_decide(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_png(a, image())
    write_png(b, image(noise=0.03, seed=1))
    assert main(["-q", "diff", str(a), str(b), "--report", str(tmp_path / "r1")]) == 1
    assert (
        main(["-q", "diff", str(a), str(b), "--psnr", "20", "--failpercent", "5", "--report", str(tmp_path / "r2")])
        == 0
    )
    assert (
        main(
            [
                "-q",
                "diff",
                str(a),
                str(b),
                "--psnr",
                "20",
                "--fail",
                "0.01",
                "--failpercent",
                "5",
                "--report",
                str(tmp_path / "r3"),
            ]
        )
        == 1
    )


@pytest.mark.parametrize(
    "case, message",
    [
        ("size", "frame_00000.png: size mismatch: reference 80x60, candidate 40x30"),
        ("missing", "missing in the candidate: frame_00002.png"),
        ("extra", "not in the reference: frame_00009.png"),
        ("corrupt", "the PNG file is damaged or cut short"),
        ("nothing", "reference not found"),
    ],
)
def test_bad_input_exits_2_with_a_clear_message(folders, tmp_path, capsys, case, message):
    ref, cand = folders
    if case == "size":
        write_png(cand / "frame_00000.png", image(shape=(30, 40)))
    elif case == "missing":
        (cand / "frame_00002.png").unlink()
    elif case == "extra":
        write_png(cand / "frame_00009.png", image())
    elif case == "corrupt":
        (cand / "frame_00001.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 20)
    elif case == "nothing":
        ref = tmp_path / "nope"
    assert main(["diff", str(ref), str(cand), "--report", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_two_files(tmp_path):
    a = tmp_path / "a.png"
    write_png(a, image())
    assert main(["-q", "diff", str(a), str(a), "--report", str(tmp_path / "r")]) == 0


def test_pytest_plugin_works_in_a_users_own_suite(tmp_path):
    """A fresh project with one test using the ``golden`` fixture (found through the package's
    pytest11 entry point): --update-goldens writes the golden, a re-run passes, a changed image
    fails with the report's path."""
    import subprocess
    import sys

    test = tmp_path / "test_user.py"
    body = (
        "import numpy as np\n"
        "def test_still(golden):\n"
        "    img = np.zeros((32, 48, 3), np.uint8); img[:, :24] = {v}\n"
        "    golden.check('still', img)\n"
    )
    test.write_text(body.format(v=200))

    def pytest(*args):
        return subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(test), *args],
            cwd=tmp_path,
            capture_output=True,
            text=True,
        )

    assert pytest("--update-goldens").returncode == 0
    assert (tmp_path / "goldens" / "still.png").is_file()
    assert pytest().returncode == 0
    test.write_text(body.format(v=20))
    r = pytest()
    assert r.returncode == 1
    assert "still differs from its golden" in r.stdout and "index.html" in r.stdout


def test_golden_fixture_check_and_update(golden, tmp_path, monkeypatch):
    from pipeline.checks.pytest_plugin import GoldenChecker

    checker = GoldenChecker(tmp_path / "g", tmp_path / "reports", update=True)
    checker.check("grad", image())  # created
    assert (tmp_path / "g" / "grad.png").is_file()
    strict = GoldenChecker(tmp_path / "g", tmp_path / "reports", update=False)
    strict.check("grad", image())  # the same: passes
    bad = image()
    bad[:, :20] = 0
    with pytest.raises(pytest.fail.Exception, match=r"grad differs from its golden .* report: .*index\.html"):
        strict.check("grad", bad)
    with pytest.raises(pytest.fail.Exception, match="no golden image"):
        strict.check("other", bad)


def _linear_frame(shape=(60, 80)) -> np.ndarray:
    """A linear image whose sRGB encoding is :func:`image`."""
    from pipeline.colors import srgb_to_linear

    return srgb_to_linear(image(shape=shape))


def test_a_linear_exr_is_encoded_as_srgb_before_it_is_set_against_a_png(tmp_path, capsys):
    """One frame's own PNG and EXR match (they failed at 11.3 dB, compared as they are); an EXR
    holding the PNG's sRGB levels as if they were light does not, and the note says why."""
    from pipeline.outputs.images import write_exr

    png, exr, wrong = tmp_path / "f.png", tmp_path / "f.exr", tmp_path / "wrong.exr"
    write_png(png, image())
    write_exr(exr, _linear_frame())
    write_exr(wrong, image())  # sRGB values / 255 stored as linear: another picture on screen
    assert main(["diff", str(png), str(exr), "--report", str(tmp_path / "r1")]) == 0
    out = capsys.readouterr().out
    assert "note: the candidate holds linear light" in out and "1/1 images match" in out
    assert main(["diff", str(png), str(wrong), "--report", str(tmp_path / "r2")]) == 1
    summary = json.loads((tmp_path / "r2" / "summary.json").read_text())
    assert "encoded as sRGB" in summary["images"][0]["note"]
    capsys.readouterr()
    assert main(["diff", str(exr), str(exr), "--report", str(tmp_path / "r3")]) == 0  # both linear: as they are
    assert "note:" not in capsys.readouterr().out


def test_report_pictures_of_two_files_with_one_stem_do_not_collide(tmp_path):
    """``frame.png`` and ``frame.exr`` in one folder (the layout with EXR on) each get pictures."""
    from pipeline.outputs.images import write_exr

    ref, cand = tmp_path / "ref", tmp_path / "cand"
    write_png(ref / "frame.png", image())
    write_exr(ref / "frame.exr", _linear_frame())
    changed, lin = image(), _linear_frame()
    changed[20:30, 30:50] = [1.0, 0.0, 0.0]
    lin[40:50, 10:20] = [0.0, 0.0, 1.0]
    write_png(cand / "frame.png", changed)
    write_exr(cand / "frame.exr", lin)
    assert main(["diff", str(ref), str(cand), "--report", str(tmp_path / "r")]) == 1
    from pipeline.outputs.images import read_image

    red = read_image(tmp_path / "r/images/frame.png.candidate.png")
    blue = read_image(tmp_path / "r/images/frame.exr.candidate.png")
    assert red[25, 40, 0] > 0.9 and blue[45, 15, 2] > 0.9 and blue[25, 40, 0] < 0.9


def test_large_images_are_compared_a_band_at_a_time(tmp_path, monkeypatch):
    """Bands give the metrics and pictures of the whole: a pair split into 7-row bands."""
    from pipeline.checks import report as rep
    from pipeline.checks.compare import Thresholds, compare

    a, b = image(1, 0.05, (61, 90)), image(2, 0.05, (61, 90))
    write_png(tmp_path / "a.png", a)
    write_png(tmp_path / "b.png", b)
    whole = rep.diff_paths(tmp_path / "a.png", tmp_path / "b.png", Thresholds(), tmp_path / "whole")
    monkeypatch.setattr(rep, "BAND_BYTES", 7 * 90 * 3 * 4)
    banded = rep.diff_paths(tmp_path / "a.png", tmp_path / "b.png", Thresholds(), tmp_path / "banded")
    m, n = whole.entries[0].metrics, banded.entries[0].metrics
    assert (m.n_fail, m.max_error, m.max_at, m.passed) == (n.n_fail, n.max_error, n.max_at, n.passed)
    assert m.rms_error == pytest.approx(n.rms_error, rel=1e-12) and m.psnr == pytest.approx(n.psnr, rel=1e-12)
    from pipeline.outputs.images import read_image

    assert read_image(tmp_path / "banded/images/b.png.heat.png").shape == (61, 90, 3)
    assert np.array_equal(
        read_image(tmp_path / "banded/images/b.png.heat.png"), read_image(tmp_path / "whole/images/b.png.heat.png")
    )
    assert compare(read_image(tmp_path / "a.png"), read_image(tmp_path / "b.png")).psnr == pytest.approx(
        m.psnr, rel=1e-9
    )


def test_a_one_pixel_difference_shows_in_the_pictures_of_a_large_pair(tmp_path, monkeypatch):
    """Past one band, the pictures are reduced block by block, the heat map by the largest
    error of each block: a one-pixel change of a 1000-wide pair is a bright thumbnail pixel."""
    from pipeline.checks import report as rep
    from pipeline.checks.compare import Thresholds
    from pipeline.outputs.images import read_image

    a = image(shape=(90, 1000))
    b = a.copy()
    b[47, 611] = [1.0, 1.0, 1.0] if a[47, 611].mean() < 0.5 else [0.0, 0.0, 0.0]
    write_png(tmp_path / "a.png", a)
    write_png(tmp_path / "b.png", b)
    monkeypatch.setattr(rep, "BAND_BYTES", 10 * 1000 * 3 * 4)
    summary = rep.diff_paths(
        tmp_path / "a.png", tmp_path / "b.png", Thresholds(fail=0.1, failpercent=0.0, psnr=0), tmp_path / "r"
    )
    assert not summary.passed
    heat = read_image(tmp_path / "r/images/b.png.heat.png")
    assert heat.shape == (30, 334, 3)  # blocks of 3 x 3: at most 480 wide
    y, x = np.unravel_index(heat.sum(axis=-1).argmax(), heat.shape[:2])
    assert (y, x) == (47 // 3, 611 // 3) and heat[y, x].max() > 0.9
