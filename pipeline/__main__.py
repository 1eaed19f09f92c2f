"""``python -m pipeline``: the same as the ``mocap`` command."""

import sys

from pipeline.cli import main

if __name__ == "__main__":  # guarded: render workers start with "spawn" and import this module
    sys.exit(main())
