"""Shared fixtures: where the real mocap files are, small hand-made skeletons."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

def mocap_data_dir() -> Path | None:
    """The data root the CLI would use (``$MOCAP_DATA``, else ``../shared/mocap``); a
    ``$MOCAP_DATA`` that is not a folder is an error, not a reason to skip."""
    from pipeline.config.paths import data_root

    root = data_root()
    if os.environ.get("MOCAP_DATA") and not (root and root.is_dir()):
        raise RuntimeError(f"MOCAP_DATA={os.environ['MOCAP_DATA']} is not a folder")
    return root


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
