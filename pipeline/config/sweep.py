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

import copy
import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from pathlib import Path

from pipeline.config.load import LoadedConfig, load_config, set_value, validate_doc
from pipeline.config.yaml_source import YamlDoc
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
    parts = [
        f"{key}-{_UNSAFE.sub('-', json.dumps(v) if not isinstance(v, str) else v).strip('-')}"
        for key, v in values.items()
    ]
    name = "_".join(parts).strip("._-") or "point"
    if len(name) > MAX_LENGTH:
        digest = hashlib.sha256(name.encode()).hexdigest()[:10]
        name = f"{name[: MAX_LENGTH - 11].rstrip('._-')}-{digest}"
    return name if name[0].isalnum() else f"p{name}"[:MAX_LENGTH]


def points(sweep: dict[str, list], mode: str) -> list[dict[str, object]]:
    """The sweep's points, each a mapping of key -> value, in order (the last key varies fastest)."""
    keys = list(sweep)
    rows = zip(*sweep.values()) if mode == "zip" else itertools.product(*sweep.values())
    return [dict(zip(keys, row)) for row in rows]


def point_names(values: list[dict[str, object]]) -> list[str]:
    """A unique folder name for each point (:func:`point_name`); points whose names coincide
    (``-30`` and ``30`` both read ``30``) each get a short hash of their values."""
    names = [point_name(v) for v in values]
    counts = {n: names.count(n) for n in set(names)}
    out = []
    for name, v in zip(names, values):
        if counts[name] > 1:
            tag = hashlib.sha256(json.dumps(v, sort_keys=True).encode()).hexdigest()[:6]
            name = f"{name[: MAX_LENGTH - 7]}-{tag}"
        out.append(name)
    return out


def expand(
    path: str | Path | None, sets: list[str] | tuple[str, ...] = (), root: str | Path | None = None
) -> list[Clip]:
    """The clips of a config: itself, or one per point of its sweep (each validated here, so a
    bad point stops the batch before anything renders). The file is read once; each point is
    the config's data with its values set, said to come from the sweep's lines."""
    return expand_config(load_config(path, sets, root))


def expand_config(base: LoadedConfig) -> list[Clip]:
    """The clips of a loaded config (see :func:`expand`)."""
    sweep = base.config.sweep
    if not sweep:
        return [Clip(base)]
    template = {k: v for k, v in base.doc.data.items() if k not in ("sweep", "sweep_mode")}
    values = points(sweep, base.config.sweep_mode)
    return [Clip(_point(base, template, v, name), base.name) for v, name in zip(values, point_names(values))]


def _point(base: LoadedConfig, template: dict, values: dict[str, object], name: str) -> LoadedConfig:
    """The config of one sweep point: ``template`` (the base's data) with ``values`` set."""
    doc = YamlDoc(copy.deepcopy(template), base.doc.path, dict(base.doc.lines))
    sweep_line = base.doc.line_of(("sweep",))
    try:
        for key, value in values.items():
            set_value(doc.data, key.split("."), copy.deepcopy(value), doc, base.doc.line_of(("sweep", key)))
        set_value(doc.data, ["name"], name, doc, sweep_line)
        # the point as --set options too, so that a check re-reads the file as this point
        sets = [*base.sets, *(f"{k}={json.dumps(v)}" for k, v in values.items()), "sweep={}", f"name={name}"]
        return validate_doc(doc, base.path, doc.data, sets, base.data_root)
    except InputError as exc:
        swept = next((k for k in values if (exc.key or "").startswith(k.split("[")[0])), None)
        raise InputError(
            f"sweep point {name}: {exc.message.removesuffix(' (from --set)')}",
            exc.path or base.path,
            exc.line or sweep_line,
            f"sweep.{swept}" if swept else exc.key,
        ) from None
