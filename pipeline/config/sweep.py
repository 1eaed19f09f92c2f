"""Sweeps: one config, many clips. ``sweep:`` maps config keys to lists of values; each point
(every combination, or the lists zipped) is a config of its own, validated like any other, named
from its values and rendered into ``outputs/<name>/<point>/``.

    name: punch_kick_course
    sweep:
      warp.keys: [["160:150"], ["175:135"]]
      camera.preset: [front, side]
    # -> punch_kick_course/warp.keys-175-135_camera.preset-side, and three more
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from pathlib import Path

from pipeline.config.load import LoadedConfig, load_config
from pipeline.errors import InputError
from pipeline.names import MAX_LENGTH

_UNSAFE = re.compile(r"[^A-Za-z0-9_.]+")


@dataclass(frozen=True)
class Clip:
    """One clip of a batch: its validated config and the folder its ``<name>/`` goes in,
    relative to the output root (``""``, or a sweep's name)."""

    loaded: LoadedConfig
    folder: str = ""


@dataclass(frozen=True)
class ClipError:
    """A config of a batch that could not be read: it fails as a clip, the others go on."""

    name: str
    message: str


def point_name(values: dict[str, object]) -> str:
    """A folder name from a point's values: ``warp.keys-175-135_camera.preset-side``. Too long
    a name keeps its start and gets a hash of the whole, so that it stays unique."""
    parts = [f"{key}-{_UNSAFE.sub('-', json.dumps(v) if not isinstance(v, str) else v).strip('-')}"
             for key, v in values.items()]
    name = "_".join(parts).strip("._-") or "point"
    if len(name) > MAX_LENGTH:
        digest = hashlib.sha256(name.encode()).hexdigest()[:10]
        name = f"{name[:MAX_LENGTH - 11].rstrip('._-')}-{digest}"
    return name if name[0].isalnum() else f"p{name}"[:MAX_LENGTH]


def points(sweep: dict[str, list], mode: str) -> list[dict[str, object]]:
    """The sweep's points, each a mapping of key -> value, in order (the last key varies fastest)."""
    keys = list(sweep)
    rows = zip(*sweep.values()) if mode == "zip" else itertools.product(*sweep.values())
    return [dict(zip(keys, row)) for row in rows]


def expand(path: str | Path | None, sets: list[str] | tuple[str, ...] = (), root: str | Path | None = None) -> list[Clip]:
    """The clips of a config: itself, or one per point of its sweep (each validated here, so a
    bad point stops the batch before anything renders)."""
    base = load_config(path, sets, root)
    sweep = base.config.sweep
    if not sweep:
        return [Clip(base)]
    clips, seen = [], set()
    for values in points(sweep, base.config.sweep_mode):
        name = point_name(values)
        if name in seen:
            raise InputError(f"two sweep points are both named {name!r}: give them values that differ",
                             base.path, base.doc.line_of(("sweep",)), "sweep")
        seen.add(name)
        clips.append(Clip(_point(base, path, sets, root, values, name), base.name))
    return clips


def _point(base: LoadedConfig, path, sets, root, values: dict[str, object], name: str) -> LoadedConfig:
    extra = [f"{key}={json.dumps(value)}" for key, value in values.items()]
    try:
        return load_config(path, [*sets, *extra, "sweep={}", f"name={name}"], root)
    except InputError as exc:
        key = next((k for k in values if (exc.key or "").startswith(k.split("[")[0])), next(iter(values)))
        raise InputError(f"sweep point {name}: {exc.message.removesuffix(' (from --set)')}", base.path, base.doc.line_of(("sweep", key)),
                         f"sweep.{key}") from None
