"""A pytest plugin: assert that a render matches its golden image in one line.

Installed with the package (entry point ``pytest11``), so any test suite in the environment gets
it. In a test::

    def test_walk_still_looks_right(golden):
        golden.check_config("configs/walk.yaml")          # the config's check frames
        golden.check("walk_frame_40", image)              # or any (H, W, 3) image / image file

Goldens live in ``goldens/`` next to the test file (set ``mocap_golden_dir`` in the pytest ini
file to change that). ``pytest --update-goldens`` (or ``MOCAP_UPDATE_GOLDENS=1``) writes or
rewrites them; on a failure the assertion message names the HTML report with the reference, the
candidate and their difference.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.checks.update import update_requested  # nothing else loads until a test uses ``golden``


def pytest_addoption(parser) -> None:
    group = parser.getgroup("mocap", "golden-image checks of renders")
    group.addoption(
        "--update-goldens",
        action="store_true",
        default=False,
        help="write or rewrite golden images instead of failing on differences",
    )
    parser.addini("mocap_golden_dir", "folder of golden images (default: goldens/ beside each test file)")


class GoldenChecker:
    """What the ``golden`` fixture hands a test."""

    def __init__(self, golden_dir: Path, report_root: Path, update: bool) -> None:
        self.golden_dir, self.report_root, self.update = Path(golden_dir), Path(report_root), update

    def check(self, name: str, image, thresholds=None) -> None:
        """Compare an ``(H, W, 3)`` image (uint8 or float in [0, 1]) or an image file with
        ``<golden_dir>/<name>.png``."""

        import numpy as np  # a plugin loads in every pytest session of the venv: its imports wait for use

        from pipeline.checks.report import diff_images
        from pipeline.config.models import Thresholds
        from pipeline.outputs.images import read_image, write_png
        from pipeline.raster.srgb import to_uint8

        img = read_image(image) if isinstance(image, (str, Path)) else np.asarray(image)
        img8 = img if img.dtype == np.uint8 else to_uint8(img)
        path = self.golden_dir / f"{name}.png"
        if not path.is_file():
            if self.update:
                write_png(path, img8)
                return
            pytest.fail(f"no golden image {path}; run pytest --update-goldens to create it", pytrace=False)
        report = self.report_root / name
        summary = diff_images(
            [(f"{name}.png", read_image(path), img8)], thresholds or Thresholds(), str(path), name, report
        )
        if summary.passed:
            return
        if self.update:
            write_png(path, img8)
            return
        why = "; ".join(summary.entries[0].metrics.reasons)
        pytest.fail(f"{name} differs from its golden ({why}); report: {report / 'index.html'}", pytrace=False)

    def check_config(self, config, sets=(), data_root=None) -> None:
        """Render a config's ``check`` frames and compare them with ``<golden_dir>/<name>/``."""
        from pipeline.checks.golden import (
            run_check,  # a plugin loads in every pytest session of the venv: its imports wait for use
        )
        from pipeline.config.load import load_config

        loaded = load_config(config, list(sets), data_root)
        report = self.report_root / loaded.name
        result = run_check(loaded, self.golden_dir, update=self.update, report_dir=report)
        if not result.passed and not self.update:
            names = ", ".join(e.name for e in result.summary.failed)
            where = f" (made elsewhere: {'; '.join(result.elsewhere)})" if result.elsewhere else ""
            pytest.fail(
                f"{loaded.name}: {names} differ from the goldens in {result.golden_dir}{where}; "
                f"report: {report / 'index.html'}",
                pytrace=False,
            )


@pytest.fixture
def golden(request, tmp_path_factory) -> GoldenChecker:
    configured = request.config.getini("mocap_golden_dir")
    folder = Path(request.config.rootpath) / configured if configured else Path(request.path).parent / "goldens"
    update = update_requested(request.config.getoption("--update-goldens"))
    reports = tmp_path_factory.mktemp("golden-reports", numbered=True)
    return GoldenChecker(folder, reports, update)
