"""``manifest.json``: what a run made, from what, with what, and how long it took."""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

from pipeline import atomic

def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()



def file_entry(path: Path, root: Path) -> dict:
    return {"path": path.relative_to(root).as_posix(), "bytes": path.stat().st_size, "sha256": sha256(path)}


def write_manifest(path: Path, data: dict) -> Path:
    """Write the manifest atomically (sorted keys, stable)."""
    data = dict(data)
    data.setdefault("command", sys.argv)
    atomic.write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")
    return path
