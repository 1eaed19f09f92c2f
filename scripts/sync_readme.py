#!/usr/bin/env python3
"""Rewrite the README's config reference from the config models (``mocap schema --markdown``).

Run after changing a config field: ``.venv/bin/python scripts/sync_readme.py``. A test fails while
the README and the models disagree.
"""

from __future__ import annotations

import sys
from pathlib import Path

from pipeline import atomic
from pipeline.config.reference import END, START, markdown_reference

README = Path(__file__).resolve().parents[1] / "README.md"


def synced(text: str) -> str:
    """``text`` with the block between the reference markers replaced by the generated one."""
    i, j = text.find(START), text.find(END)
    if i < 0 or j < i:
        raise SystemExit(f"{README}: the config-reference markers are missing")
    return text[:i] + markdown_reference().rstrip("\n") + text[j + len(END):]


def main() -> int:
    old = README.read_text(encoding="utf-8")
    new = synced(old)
    if new != old:
        atomic.write_text(README, new)
        print(f"updated the config reference in {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
