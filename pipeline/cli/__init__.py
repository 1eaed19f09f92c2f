"""The ``mocap`` command line (also ``python -m pipeline``)."""

from pipeline.cli.app import main

__all__ = ["main"]
