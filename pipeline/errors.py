"""The one exception type for bad input, and the one for a request to stop.

Everything a user can get wrong (a malformed ASF/AMC file, a bad config, an impossible warp)
raises :class:`InputError`. It carries where the problem is and what was expected, and the CLI
prints it on one line (``file:line: message``) and exits with status 2. An ``OSError`` (an output
that cannot be written) is printed as :func:`os_error_line` with status 3. Any other exception is
a bug and keeps its traceback.
"""

from __future__ import annotations

import signal
from pathlib import Path


class InputError(ValueError):
    """Bad input, located as precisely as we know.

    Parameters
    ----------
    message : str
        What is wrong and what was expected, e.g. ``"expected 3 values for 'lfemur', got 2"``.
    path : str or Path, optional
        The file the problem is in (``None`` for command-line values).
    line : int, optional
        1-based line number in ``path``.
    key : str, optional
        For configs: the dotted key path, e.g. ``"render.spp"``.
    """

    def __init__(
        self,
        message: str,
        path: str | Path | None = None,
        line: int | None = None,
        key: str | None = None,
    ) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        self.key = key
        super().__init__(str(self))

    def __str__(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path if self.line is None else f"{self.path}:{self.line}"
        if self.key:
            where = f"{where}: {self.key}" if where else self.key
        return f"{where}: {self.message}" if where else self.message


def os_error_line(exc: OSError) -> str:
    """``exc`` on one line for the user: ``file: what went wrong`` (``pipeline.atomic`` puts the
    final name there, not a temporary one)."""
    name = exc.filename2 or exc.filename
    why = exc.strerror or str(exc)
    return f"{name}: {why}" if name else why


class Terminated(KeyboardInterrupt):
    """A request to stop that came as a signal other than Ctrl-C's (SIGTERM: ``kill``, a CI
    runner's time-out, Kubernetes, systemd). A KeyboardInterrupt, so that every place that stops
    cleanly on Ctrl-C stops the same way on it; ``signum`` decides the exit status (128 + it)."""

    def __init__(self, signum: int = signal.SIGTERM) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


def stop_signal(exc: KeyboardInterrupt) -> int:
    """The signal that ``exc`` stands for: its own for :class:`Terminated`, SIGINT otherwise."""
    return getattr(exc, "signum", signal.SIGINT)
