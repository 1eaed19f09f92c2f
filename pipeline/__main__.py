"""``python -m pipeline``: the same as the ``mocap`` command."""

from pipeline.cli import run

if __name__ == "__main__":  # guarded: spawned render workers import this module
    run()
