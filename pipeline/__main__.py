"""``python -m pipeline``: the same as the ``mocap`` command."""

import sys

from pipeline.cli import main

sys.exit(main())
