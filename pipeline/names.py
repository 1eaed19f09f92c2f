"""Names that become folders (a run's ``outputs/<name>/``, its goldens' ``<golden>/<name>/``).

Every name, whatever it comes from (``name:`` in a config, ``--set name=``, the config file's
own name), goes through :func:`check_name`: one path component of letters, digits, ``_``, ``-``
and ``.``, starting with a letter or digit, so that it can never be ``..``, a path, a hidden file
or a name with a newline in it. A config file's name is first made into one (:func:`from_stem`).
"""

from __future__ import annotations

import re

MAX_LENGTH = 100
_NAME = re.compile(rf"[A-Za-z0-9][A-Za-z0-9_.-]{{0,{MAX_LENGTH - 1}}}")
_NOT_ALLOWED = re.compile(r"[^A-Za-z0-9_.-]+")
RULE = f"letters, digits, '_', '-' and '.', starting with a letter or digit, at most {MAX_LENGTH} characters"


def check_name(name: str) -> str:
    """``name`` if it is a usable folder name; a ValueError saying the rule otherwise."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"expected a name of {RULE} (it names the output folder)")
    return name


def from_stem(stem: str) -> str:
    """The name a config file called ``stem``.yaml gives its run: characters outside the rule
    become ``_``; a ValueError when nothing usable is left (``...yaml``, ``..yaml``)."""
    name = _NOT_ALLOWED.sub("_", stem).lstrip("_.-")[:MAX_LENGTH]
    if not name:
        raise ValueError(f"the file name {stem!r} makes no usable output name: set 'name:' in the config ({RULE})")
    return check_name(name)
