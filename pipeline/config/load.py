"""Reading a run config: YAML file + ``--set key.path=value`` overrides -> validated :class:`Config`.

Errors name the key's full path and its line (``config.yaml:12: render.spp: ...``); values given
with ``--set`` are reported as coming from the command line.
"""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError
from ruamel.yaml import YAML

from pipeline.config.base import validation_error
from pipeline.config.models import Config
from pipeline.config.paths import data_root
from pipeline.config.yaml_source import YamlDoc, format_key, read_yaml
from pipeline.errors import InputError
from pipeline.names import from_stem
from pipeline.resources import default_config

COMMAND_LINE = 0  # the "line" of values from --set


@dataclass(frozen=True)
class LoadedConfig:
    """A validated config and where its relative paths point."""

    config: Config
    path: Path | None
    base: Path
    data_root: Path | None
    doc: YamlDoc
    sets: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The run's name: ``name:``, else made from the config file's name (both checked)."""
        return self.config.name or (from_stem(self.path.stem) if self.path is not None else "run")

    def resolved(self) -> dict:
        """Every value, defaults included, as plain JSON data (what the hash covers)."""
        return self.config.model_dump(mode="json")

    def hash(self) -> str:
        return config_hash(self.resolved())


def config_hash(data: dict) -> str:
    """A short stable hash of JSON-able data (sorted keys)."""
    blob = json.dumps(data, sort_keys=True, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _parse_value(text: str):
    """A --set value as YAML would read it: numbers, booleans, lists, null, or a string."""
    try:
        return YAML(typ="safe").load(text) if text.strip() else ""
    except Exception:
        return text


def apply_sets(data: dict, sets: list[str], doc: YamlDoc) -> dict:
    """``data`` with each ``a.b.c=value`` set (creating sections as needed)."""
    for item in sets:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise InputError(f"expected --set KEY.PATH=VALUE, got {item!r}")
        parts = [p for p in key.strip().split(".")]
        if any(not p for p in parts):
            raise InputError(f"expected --set KEY.PATH=VALUE with a dotted key, got {item!r}")
        set_value(data, parts, _parse_value(value), doc, COMMAND_LINE)
    return data


def set_value(data: dict, parts: list[str], value, doc: YamlDoc, line: int) -> None:
    """``data[parts[0]][parts[1]]... = value`` (creating sections as needed), said to come from
    ``line`` (:data:`COMMAND_LINE` for ``--set``)."""
    node = data
    for p in parts[:-1]:
        if isinstance(node.get(p), bool):  # the shorthand 'onion_skin: false' for {enabled: false}
            node[p] = {"enabled": node[p]}
        if not isinstance(node.get(p, {}), dict):
            raise InputError(f"--set {'.'.join(parts)}: {p!r} is not a section")
        node = node.setdefault(p, {})
    replaced = node.get(parts[-1])
    node[parts[-1]] = value
    key = tuple(parts)
    if isinstance(replaced, (dict, list)):  # the lines of the values inside the one it replaces
        for stale in [k for k in doc.lines if len(k) > len(key) and k[: len(key)] == key]:
            del doc.lines[stale]
    for i in range(1, len(parts) + 1):
        doc.lines[tuple(parts[:i])] = line


def load_config(
    path: str | Path | None = None, sets: list[str] | tuple[str, ...] = (), root: str | Path | None = None
) -> LoadedConfig:
    """Read, override and validate a run config; ``path=None`` is the built-in demo config."""
    path = Path(path) if path is not None else default_config()
    doc = read_yaml(path)
    if not isinstance(doc.data, dict):
        raise InputError("expected a mapping of sections (motion, warp, view, ...) at the top level", doc.path, 1)
    return validate_doc(doc, path, apply_sets(doc.data, list(sets), doc), sets, root)


def config_from_data(
    data: dict, sets: list[str] | tuple[str, ...] = (), root: str | Path | None = None, base: str | Path | None = None
) -> LoadedConfig:
    """A config given as data (the dict a YAML file would hold) instead of a file, overridden by
    ``sets`` and validated; relative paths in it are relative to ``base`` (default: the current
    folder). Without a ``name`` it renders as ``run``."""
    if not isinstance(data, dict):
        raise InputError(
            f"expected a config as a mapping of sections (motion, warp, view, ...), got {type(data).__name__}"
        )
    doc = YamlDoc(copy.deepcopy(data), None, {})
    apply_sets(doc.data, list(sets), doc)
    return validate_doc(doc, None, doc.data, tuple(sets), root, Path(base) if base is not None else Path.cwd())


def validate_doc(
    doc: YamlDoc,
    path: Path | None,
    data: dict,
    sets: list[str] | tuple[str, ...] = (),
    root: str | Path | None = None,
    base: Path | None = None,
) -> LoadedConfig:
    """``data`` (``doc``'s, overridden) validated as the config at ``path`` (None: given as data,
    its relative paths under ``base``)."""
    base = path.resolve().parent if path is not None else (base or Path.cwd()).resolve()
    try:
        config = Config.model_validate(data)
    except ValidationError as exc:
        err = validation_error(exc, doc)
        if err.line == COMMAND_LINE:
            err = InputError(f"{err.message} (from --set)", None, None, err.key)
        raise err from None
    loaded = LoadedConfig(config, path, base, data_root(root), doc, tuple(sets))
    try:
        loaded.name  # noqa: B018 - checked here, once, so that validate says it too
    except ValueError as exc:
        raise InputError(str(exc), path, None, None) from None
    return loaded


def where(loaded: LoadedConfig, *key) -> dict:
    """``path``/``line``/``key`` keyword arguments of an :class:`InputError` about ``key``
    (the line of the key, or of the section around it, when the file has them)."""
    line = loaded.doc.line_of(tuple(key))
    text = format_key(key)
    if line == COMMAND_LINE:
        return {"path": None, "line": None, "key": f"{text} (from --set)"}
    if tuple(key[:1]) not in loaded.doc.lines:
        line = None
    return {"path": loaded.path, "line": line, "key": text}
