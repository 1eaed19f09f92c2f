"""The base of every config model, and turning pydantic's errors into ours."""

from __future__ import annotations

import typing
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from pipeline.config.yaml_source import KeyPath, YamlDoc, format_key
from pipeline.errors import InputError


class Model(BaseModel):
    """A config section: unknown keys are errors (typos must not pass silently), defaults are
    validated like given values, ``true``/``false`` are no numbers, and instances are immutable."""

    model_config = ConfigDict(extra="forbid", validate_default=True, frozen=True, str_strip_whitespace=True)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_a_number(cls, v, info):
        """pydantic reads ``spp: true`` as 1; a yes/no where a number goes is a mistake."""
        if isinstance(v, bool) and _wants_number(cls.model_fields[info.field_name].annotation):
            raise ValueError("expected a number, not true/false")
        return v


def _wants_number(annotation) -> bool:
    """A field typed int or float (or either or None), but not bool."""
    args = set(typing.get_args(annotation)) or {annotation}
    return bool(args & {int, float}) and bool not in args


def _message(err: dict) -> str:
    kind = err.get("type", "")
    msg = err.get("msg", "invalid value")
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key is missing"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    given = err.get("input")
    if kind != "missing" and not isinstance(given, (dict, list)) and given is not None and ", got " not in msg:
        return f"{msg}, got {given!r}"
    return msg


class ConfigProblems(InputError):
    """Several problems in one config file, each with its own line and key; ``line`` and ``key``
    are the first problem's."""

    def __init__(self, problems: list[str], path: str | Path | None, line: int | None, key: str | None) -> None:
        self.problems = problems
        super().__init__(f"{len(problems)} problems:\n  " + "\n  ".join(problems), path, line, key)

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message


def validation_error(exc: ValidationError, doc: YamlDoc | None, prefix: KeyPath = ()) -> InputError:
    """One :class:`InputError` for all problems pydantic found, each with its key and line.

    The first problem gives the error's path and line; the message lists every problem so a
    user can fix them in one pass.
    """
    problems = []
    first_key, first_line = None, None
    for err in exc.errors():
        loc = prefix + tuple(
            p for p in err["loc"] if not (isinstance(p, str) and p.startswith(("function-", "tagged-")))
        )
        # pydantic names union members ("str", "AlignTo"): keep only real keys
        loc = tuple(
            p
            for p in loc
            if isinstance(p, int) or not p[:1].isupper() and p not in ("str", "int", "float", "list", "tuple")
        )
        line = doc.line_of(loc) if doc else None
        key = format_key(loc) or "(top level)"
        where = f"line {line}: " if line else ""
        problems.append(f"{where}{key}: {_message(err)}")
        if first_key is None:
            first_key, first_line = key, line
    path = doc.path if doc else None
    if len(problems) == 1:
        return InputError(_message(exc.errors()[0]), path, first_line, first_key)
    return ConfigProblems(problems, path, first_line, first_key)
