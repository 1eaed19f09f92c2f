"""Shared fixtures: where the real mocap files are, small hand-made skeletons."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED_MOCAP = Path(__file__).resolve().parents[2] / "shared" / "mocap"  # beside the checkout, as in CI


def mocap_data_dir() -> Path | None:
    """The real clips: ``$MOCAP_DATA``, else ``../shared/mocap`` beside the checkout. The tests
    find them; the package knows only ``$MOCAP_DATA`` and ``--data-root``. A ``$MOCAP_DATA`` that
    is not a folder is an error, not a reason to skip."""
    env = os.environ.get("MOCAP_DATA")
    if env:
        if not Path(env).expanduser().is_dir():
            raise RuntimeError(f"MOCAP_DATA={env} is not a folder")
        return Path(env).expanduser()
    return SHARED_MOCAP if SHARED_MOCAP.is_dir() else None


def pytest_configure(config) -> None:
    """Point ``$MOCAP_DATA`` at the clips found, for the commands the tests run (in this process
    and in the ones they start)."""
    root = mocap_data_dir()
    if root is not None:
        os.environ["MOCAP_DATA"] = str(root)


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    path = mocap_data_dir()
    if path is None:
        pytest.skip("real mocap data not found: set MOCAP_DATA or put it at ../shared/mocap")
    return path


@pytest.fixture(scope="session")
def variant():
    """Mitsuba's variant for this test session: llvm_ad_rgb when a libLLVM >= 16 works, else
    scalar_rgb (set once; the variant is global to the process)."""
    from pipeline.rendering.variant import select_variant

    return select_variant("auto")
