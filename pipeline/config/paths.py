"""Where the files a config names are: its own folder, the data root, or the package.

- ``data:REL`` is ``REL`` under the data root: ``--data-root``, else ``$MOCAP_DATA``.
- ``builtin:demo`` is the demo motion that ships with the package.
- Any other relative path is relative to the config file's folder; absolute paths are used as
  they are (fine on your machine, but a config meant for others should use ``data:``).
"""

from __future__ import annotations

import os
from pathlib import Path

from pipeline.errors import InputError
from pipeline.mocap.demo import demo_paths

DATA_PREFIX = "data:"
BUILTIN_PREFIX = "builtin:"
DATA_ENV = "MOCAP_DATA"


def data_root(cli_value: str | Path | None = None) -> Path | None:
    """The data root: the CLI's ``--data-root``, else ``$MOCAP_DATA``, else none."""
    if cli_value:
        return Path(cli_value).expanduser()
    env = os.environ.get(DATA_ENV)
    return Path(env).expanduser() if env else None


def resolve_input(value: str, kind: str, base: Path | None, root: Path | None, where: dict) -> Path:
    """The file a config value names; raises :class:`InputError` (with ``where``: path, line, key)
    when it does not exist. ``kind`` is ``"asf"``, ``"amc"`` or ``"bvh"`` (for ``builtin:``)."""
    text = str(value)
    if text.startswith(BUILTIN_PREFIX):
        name = text[len(BUILTIN_PREFIX) :]
        if name != "demo":
            raise InputError(f"unknown built-in motion {name!r}; expected builtin:demo", **where)

        if kind not in ("asf", "amc"):
            raise InputError(
                f"builtin:demo is an ASF/AMC pair: expected it as motion.asf and motion.amc, not {kind}", **where
            )
        asf, amc = demo_paths()
        return asf if kind == "asf" else amc
    if text.startswith(DATA_PREFIX):
        if root is None:
            raise InputError(f"{text!r} needs a data root: pass --data-root or set MOCAP_DATA", **where)
        path = root / text[len(DATA_PREFIX) :]
    else:
        path = Path(text).expanduser()
        if not path.is_absolute():
            path = (base or Path.cwd()) / path
    if not path.is_file():
        raise InputError(f"file not found: {path}", **where)
    return path
