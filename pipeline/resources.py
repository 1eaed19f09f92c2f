"""The files that ship inside the package: scene templates, camera presets, the example configs.

They live at the top of a checkout (``scenes/``, ``configs/``) and install as the packages
``pipeline.scenes`` and ``pipeline.configs`` (``pyproject.toml`` maps them), so they are found
the same way in a wheel, an editable install or a checkout, never through the source tree's
layout. pip installs packages as plain files, so each is a real path.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def scenes_dir() -> Path:
    """The folder of the built-in scene templates (``<name>.yaml``) and ``cameras.yaml``."""
    return Path(str(resources.files("pipeline.scenes")))


def configs_dir() -> Path:
    """The folder of the example configs; ``demo.yaml`` is the default config."""
    return Path(str(resources.files("pipeline.configs")))


def default_config() -> Path:
    """The config that ``mocap render`` uses when given none: the built-in demo."""
    return configs_dir() / "demo.yaml"
