"""``manifest.json``: what a run made, from what, with what, and how long it took; and reading
other runs' manifests and the batch index back, which anything may have written.

A manifest under the output root may be another version's, hand-edited, truncated or hostile:
:func:`read_summary` validates the part a page uses (:class:`RunSummary`) and says why it
cannot, instead of raising into the run that reads it.
"""

from __future__ import annotations

import hashlib
import json
import posixpath
import sys
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pipeline import atomic

MANIFEST = "manifest.json"
BATCH_INDEX = "index.json"
MAX_RECORD_BYTES = 64 * 2**20  # a manifest of 100 000 frames is about 20 MB


class _Lenient(BaseModel):
    """A record another version may have written: unknown keys are kept out, not refused."""

    model_config = ConfigDict(extra="ignore", frozen=True)


class FileRecord(_Lenient):
    path: str = Field(min_length=1)


class FramesRecord(_Lenient):
    count: int = Field(ge=0)
    video_fps: float = Field(gt=0, allow_inf_nan=False)
    files: list[FileRecord] = []


class WarpRecord(_Lenient):
    keys: list[tuple[str | int | float, str | int | float]] | None = None
    curve: str = ""
    align_to: str | None = None


class ConfigRecord(_Lenient):
    warp: WarpRecord = WarpRecord()


class RunSummary(_Lenient):
    """What the index of an output root reads of a run's manifest."""

    config_hash: str | None = None
    frames: FramesRecord
    config: ConfigRecord = ConfigRecord()


class ClipRecord(_Lenient):
    name: str = Field(min_length=1)
    status: str = ""
    error: str | None = None
    out_dir: str | None = None


class BatchRecord(_Lenient):
    """What the index of an output root reads of the last batch's ``index.json``."""

    clips: list[ClipRecord]


def _load(path: Path, model: type[BaseModel]):
    """``model`` from the JSON file at ``path``; :class:`ValueError` saying why it cannot be."""
    try:
        data = json.loads(atomic.read_regular(path, MAX_RECORD_BYTES))
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise ValueError(f"cannot read it: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ValueError(f"not JSON: {exc}") from None
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "the top level"
        raise ValueError(f"{where}: {first['msg']}") from None


def read_summary(folder: Path) -> RunSummary:
    """The :class:`RunSummary` of the run in ``folder``; :class:`FileNotFoundError` when it has no
    manifest, :class:`ValueError` (the reason, one line) when it is not one."""
    return _load(folder / MANIFEST, RunSummary)


def read_batch(out_root: Path) -> BatchRecord:
    """The last batch's ``index.json`` in ``out_root`` (errors as :func:`read_summary`'s)."""
    return _load(out_root / BATCH_INDEX, BatchRecord)


def safe_relative(path: str) -> str | None:
    """``path`` (POSIX, from a record) if it is relative and stays where it is put, else None:
    no absolute path, no ``..``, no empty or dot segment, no backslash or control character."""
    if not path or path.startswith("/") or "\\" in path or any(ord(c) < 32 for c in path):
        return None
    parts = path.split("/")
    if any(p in ("", ".", "..") for p in parts) or posixpath.normpath(path) != path:
        return None
    return path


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
