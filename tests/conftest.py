"""Shared fixtures: where the real mocap files are, small hand-made skeletons."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO.parent / "shared" / "mocap"


def mocap_data_dir() -> Path | None:
    """``$MOCAP_DATA`` if set (it must exist), else ``../shared/mocap`` next to the repo, else None."""
    env = os.environ.get("MOCAP_DATA")
    if env:
        path = Path(env)
        if not path.is_dir():
            raise RuntimeError(f"MOCAP_DATA={env} is not a folder")
        return path
    return DEFAULT_DATA if DEFAULT_DATA.is_dir() else None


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
    from pipeline.render.variant import select_variant

    return select_variant("auto")
