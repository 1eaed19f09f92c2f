"""The ``mocap`` command line (also ``python -m pipeline``)."""

from pipeline.cli.app import main, run

__all__ = ["main", "run"]
