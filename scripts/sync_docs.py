#!/usr/bin/env python3
"""Rewrite the config reference in ``docs/configs.md`` from the config models (``mocap schema
--markdown``).

Run after changing a config field: ``.venv/bin/python scripts/sync_docs.py``. A test fails while
the reference and the models disagree.
"""

from __future__ import annotations

import sys
from pathlib import Path

from pipeline import atomic
from pipeline.config.reference import END, START, markdown_reference

REFERENCE = Path(__file__).resolve().parents[1] / "docs" / "configs.md"


def synced(text: str) -> str:
    """``text`` with the block between the reference markers replaced by the generated one."""
    i, j = text.find(START), text.find(END)
    if i < 0 or j < i:
        raise SystemExit(f"{REFERENCE}: the config-reference markers are missing")
    return text[:i] + markdown_reference().rstrip("\n") + text[j + len(END) :]


def main() -> int:
    old = REFERENCE.read_text(encoding="utf-8")
    new = synced(old)
    if new != old:
        atomic.write_text(REFERENCE, new)
        print(f"updated the config reference in {REFERENCE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
