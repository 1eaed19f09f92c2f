"""Whether goldens are to be written instead of checked: ``--update`` / ``--update-goldens`` or
``MOCAP_UPDATE_GOLDENS=1``. Its own module, so that the pytest plugin asks without loading the
checks."""

from __future__ import annotations

import os

UPDATE_ENV = "MOCAP_UPDATE_GOLDENS"


def update_requested(flag: bool = False) -> bool:
    return flag or os.environ.get(UPDATE_ENV, "").lower() in ("1", "true", "yes")
