"""YAML files as plain data plus the line of every key, for error messages.

ruamel.yaml's round-trip loader remembers where each mapping key and sequence item is; this
module flattens that into ``{("render", "spp"): 12, ("warp", "keys", 1): 14, ...}`` so a
validation error on ``warp.keys[1]`` can say ``config.yaml:14``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.reader import ReaderError

from pipeline import limits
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


class _Budget:
    """Counts the values a document expands to: an alias (``*name``) is a reference, so a small
    file can stand for billions of them (the "billion laughs")."""

    def __init__(self, path: str | Path | None) -> None:
        self.left, self.path = limits.YAML_NODES, path

    def take(self, depth: int, line: int | None) -> None:
        self.left -= 1
        if self.left < 0:
            raise InputError(
                f"the config expands to more than {limits.YAML_NODES} values (YAML aliases?); "
                "expected a small file of settings",
                self.path,
                line,
            )
        if depth > limits.YAML_DEPTH:
            raise InputError(f"the config nests deeper than {limits.YAML_DEPTH} levels", self.path, line)


def _plain(node: Any, prefix: KeyPath, lines: dict[KeyPath, int], budget: _Budget) -> Any:
    budget.take(len(prefix), lines.get(prefix))
    if isinstance(node, CommentedMap):
        out = {}
        for k, v in node.items():
            key = prefix + (str(k),)
            try:
                lines[key] = node.lc.key(k)[0] + 1
            except (KeyError, TypeError, AttributeError):
                pass
            out[str(k)] = _plain(v, key, lines, budget)
        return out
    if isinstance(node, CommentedSeq):
        out = []
        for i, v in enumerate(node):
            key = prefix + (i,)
            try:
                lines[key] = node.lc.item(i)[0] + 1
            except (KeyError, TypeError, AttributeError, IndexError):
                pass
            out.append(_plain(v, key, lines, budget))
        return out
    if isinstance(node, str):
        return str(node)
    return node


def _refuse_huge(text: str, path: str | Path | None) -> None:
    """Refuse a text that is too big for the parser before it starts: ruamel.yaml takes about
    50 microseconds a value and recurses once per level, so a 1 MiB list or a deep nest would take
    it many seconds. Counts are upper bounds (a comma in a string counts too), far above what a
    config holds."""
    items = 0
    for line in text.splitlines():
        stripped = line.lstrip()
        if stripped and not stripped.startswith("#"):
            items += 1 + stripped.count(",")
    if items > 2 * limits.YAML_NODES:
        raise InputError(
            f"the config has more than {2 * limits.YAML_NODES} lines and list items; expected a small file of settings",
            path,
        )
    opened = np.frombuffer(text.encode("utf-8", "replace"), dtype=np.uint8)
    step = np.isin(opened, _OPEN).astype(np.int32) - np.isin(opened, _CLOSE).astype(np.int32)
    if step.size and np.cumsum(step).max() > 16 * limits.YAML_DEPTH:
        raise InputError(f"the config nests deeper than {limits.YAML_DEPTH} levels", path)


_OPEN, _CLOSE = np.frombuffer(b"[{", dtype=np.uint8), np.frombuffer(b"]}", dtype=np.uint8)


def parse_yaml(text: str, path: str | Path | None = None) -> YamlDoc:
    """Parse YAML text; syntax errors raise :class:`InputError` with their line."""
    _refuse_huge(text, path)
    yaml = YAML(typ="rt")
    try:
        node = yaml.load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = None if mark is None else mark.line + 1
        raise InputError(f"not valid YAML: {exc.problem or exc.context}", path, line) from None
    except ReaderError as exc:  # a character YAML does not allow (a NUL, a control byte)
        line = text.count("\n", 0, max(exc.position, 0)) + 1
        code = exc.character if isinstance(exc.character, int) else ord(exc.character)
        raise InputError(f"not valid YAML: character U+{code:04X} is not allowed in a YAML file", path, line) from None
    except YAMLError as exc:  # anything else ruamel.yaml refuses
        raise InputError(f"not valid YAML: {exc}".splitlines()[0], path) from None
    except RecursionError:  # the parser recurses once per level
        raise InputError(f"the config nests deeper than {limits.YAML_DEPTH} levels", path) from None
    lines: dict[KeyPath, int] = {(): 1}
    data = _plain(node, (), lines, _Budget(path))
    return YamlDoc(data if data is not None else {}, None if path is None else Path(path), lines)


def read_yaml(path: str | Path) -> YamlDoc:
    """Read and parse a YAML file."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > limits.CONFIG_BYTES:
            raise InputError(f"the config is {size} bytes; expected at most {limits.CONFIG_BYTES} (1 MiB)", path)
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark, as some editors write, is no error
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
