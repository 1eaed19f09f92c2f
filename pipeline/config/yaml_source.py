"""YAML files as plain data plus the line of every key, for error messages.

ruamel.yaml's round-trip loader remembers where each mapping key and sequence item is; this
module flattens that into ``{("render", "spp"): 12, ("warp", "keys", 1): 14, ...}`` so a
validation error on ``warp.keys[1]`` can say ``config.yaml:14``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import MarkedYAMLError

from pipeline.errors import InputError

KeyPath = tuple[str | int, ...]


@dataclass
class YamlDoc:
    """Parsed YAML: ``data`` (plain dicts, lists and scalars) and ``lines`` (key path -> 1-based line)."""

    data: Any
    path: Path | None
    lines: dict[KeyPath, int] = field(default_factory=dict)

    def line_of(self, key: KeyPath) -> int | None:
        """The line of ``key`` or of its nearest enclosing key that has one."""
        key = tuple(key)
        while key:
            if key in self.lines:
                return self.lines[key]
            key = key[:-1]
        return self.lines.get((), None)


def _plain(node: Any, prefix: KeyPath, lines: dict[KeyPath, int]) -> Any:
    if isinstance(node, CommentedMap):
        out = {}
        for k, v in node.items():
            key = prefix + (str(k),)
            try:
                lines[key] = node.lc.key(k)[0] + 1
            except (KeyError, TypeError, AttributeError):
                pass
            out[str(k)] = _plain(v, key, lines)
        return out
    if isinstance(node, CommentedSeq):
        out = []
        for i, v in enumerate(node):
            key = prefix + (i,)
            try:
                lines[key] = node.lc.item(i)[0] + 1
            except (KeyError, TypeError, AttributeError, IndexError):
                pass
            out.append(_plain(v, key, lines))
        return out
    if isinstance(node, str):
        return str(node)
    return node


def parse_yaml(text: str, path: str | Path | None = None) -> YamlDoc:
    """Parse YAML text; syntax errors raise :class:`InputError` with their line."""
    yaml = YAML(typ="rt")
    try:
        node = yaml.load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = None if mark is None else mark.line + 1
        raise InputError(f"not valid YAML: {exc.problem or exc.context}", path, line) from None
    lines: dict[KeyPath, int] = {(): 1}
    data = _plain(node, (), lines)
    return YamlDoc(data if data is not None else {}, None if path is None else Path(path), lines)


def read_yaml(path: str | Path) -> YamlDoc:
    """Read and parse a YAML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read config file: {exc.strerror}", path) from None
    except UnicodeDecodeError:
        raise InputError("expected a UTF-8 text file", path) from None
    return parse_yaml(text, path)


def format_key(key: KeyPath) -> str:
    """``("warp", "keys", 1)`` -> ``"warp.keys[1]"``."""
    out = ""
    for k in key:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out
