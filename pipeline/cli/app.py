"""The command-line application: argument parsing, logging and exit codes, nothing else.

Exit status: 0 success, 1 a check failed (``diff``/``check``), 2 bad input or usage (the message
names the file, line and what was expected; no traceback), 3 a run could not go on, 4 an internal
error (a bug: one line, and the traceback saved to a file), 130 interrupted (Ctrl-C), 143 stopped
by SIGTERM (handled like Ctrl-C: one line, unfinished files removed, workers gone). Set
``MOCAP_TRACEBACK=1`` to see the traceback of any error instead.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import signal
import sys
import tempfile
import threading
import traceback

import click

from pipeline import __version__
from pipeline.cli.status import ExitStatus
from pipeline.errors import InputError, Terminated, os_error_line, stop_signal

# Every command: where it lives and its one-line help, so that ``mocap --help`` imports none of
# them (tests/test_cli_start.py checks each line against the command's own docstring).
COMMANDS = {
    "export": ("pipeline.cli.mocap_commands", "export", "World position of every joint, every frame."),
    "warp": (
        "pipeline.cli.mocap_commands",
        "warp",
        "Retime a motion and write it as AMC or BVH (each joint's own channel order kept).",
    ),
    "align": (
        "pipeline.cli.mocap_commands",
        "align",
        "Find by dynamic time warping when each REFERENCE frame happens in MOTION.",
    ),
    "convert": (
        "pipeline.cli.mocap_commands",
        "convert",
        "Write a motion as BVH: an ASF/AMC pair converted (one joint per bone, in the ASF's length unit), "
        "or a BVH written again in this tool's layout.",
    ),
    "render": (
        "pipeline.cli.render_commands",
        "render",
        "Render CONFIG (default: configs/demo.yaml, the built-in demo) to outputs/<name>/.",
    ),
    "render-frame": (
        "pipeline.cli.render_commands",
        "render_frame",
        "Render one output frame of CONFIG (default: the built-in demo) to an image, for a quick look.",
    ),
    "validate": (
        "pipeline.cli.render_commands",
        "validate",
        "Check CONFIG without rendering: keys, types, files, warp and frame range (of every point of its "
        "sweep, if it has one).",
    ),
    "schema": (
        "pipeline.cli.render_commands",
        "schema",
        "Print the JSON Schema of run configs (point your editor's YAML support at it).",
    ),
    "diff": ("pipeline.cli.check_commands", "diff", "Compare two images, or two folders of frames matched by name."),
    "check": (
        "pipeline.cli.check_commands",
        "check",
        "Render CONFIG's check frames and compare them with its goldens (exit 1 when they differ).",
    ),
    "bench": (
        "pipeline.cli.bench_command",
        "bench",
        "Measure speed against baselines in the same run; print ratios and targets.",
    ),
}


class _Commands(click.Group):
    """The ``mocap`` group: each command imported when it runs (or its own ``--help`` is asked
    for), never for the group's help. A command whose output pipe closes (``mocap ... | head``)
    ends with :attr:`ExitStatus.OUTPUT_CLOSED`, where click would exit 1 ("differences found" here)."""

    def list_commands(self, ctx) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx, name: str):
        if name not in COMMANDS:
            return None
        module, attr, _ = COMMANDS[name]
        return getattr(importlib.import_module(module), attr)

    def format_commands(self, ctx, formatter) -> None:
        rows = [(name, COMMANDS[name][2]) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except BrokenPipeError:
            raise click.exceptions.Exit(ExitStatus.OUTPUT_CLOSED) from None


@click.group(cls=_Commands, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.option("-v", "--verbose", count=True, help="More log output (-v info, -vv debug).")
@click.option("-q", "--quiet", is_flag=True, help="Only errors.")
@click.version_option(__version__, prog_name="mocap")
def cli(verbose: int, quiet: bool) -> None:
    """Motion capture (ASF/AMC) to rendered original-vs-warped comparison clips."""
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s: %(message)s", stream=sys.stderr, force=True)


def run() -> None:
    """The ``mocap`` program: :func:`main`, then an ordinary exit (``atexit`` hooks and
    ``coverage run -m pipeline`` rely on it)."""
    status = main()
    logging.shutdown()
    try:
        sys.stdout.flush()
    except OSError:  # a closed pipe (``mocap ... | head``): the exit's own flush must not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    sys.exit(int(status))


def _raise_terminated(signum, frame) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def sigterm_as_interrupt():
    """SIGTERM raises :class:`Terminated` while the block runs (main thread only; elsewhere, and
    afterwards, it keeps its handler)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status. No traceback reaches the user: a bug is
    one line naming the file that holds its traceback."""
    try:
        return _main(argv)
    except Exception as exc:  # noqa: BLE001 - every bug ends here
        if os.environ.get("MOCAP_TRACEBACK"):
            raise
        return _internal_error(exc)


def _internal_error(exc: Exception) -> int:
    try:
        fd, path = tempfile.mkstemp(prefix="mocap-error-", suffix=".txt")
        with os.fdopen(fd, "w") as f:
            f.write(f"mocap {__version__}, {' '.join(sys.argv)}\n\n")
            traceback.print_exception(exc, file=f)
        where = f"the traceback is in {path}"
    except OSError:
        where = "MOCAP_TRACEBACK=1 shows the traceback"
    if isinstance(exc, MemoryError):  # the machine's limit, not necessarily a bug
        click.echo(
            f"error: ran out of memory ({where}); try a smaller resolution, fewer frames or fewer workers", err=True
        )
    else:
        what = f"{type(exc).__name__}: {exc}".splitlines()[0]
        click.echo(f"internal error: {what} (a bug; {where}; please report it)", err=True)
    return ExitStatus.INTERNAL_ERROR


def _main(argv: list[str] | None) -> int:
    try:
        with sigterm_as_interrupt():
            result = cli.main(args=argv, prog_name="mocap", standalone_mode=False)
    except InputError as exc:
        if os.environ.get("MOCAP_TRACEBACK"):
            raise
        click.echo(f"error: {exc}", err=True)
        return ExitStatus.BAD_INPUT
    except click.UsageError as exc:
        exc.show()
        return ExitStatus.BAD_INPUT
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except (KeyboardInterrupt, click.Abort) as exc:  # click turns the first into the second
        cause = exc.__cause__ if isinstance(exc, click.Abort) else exc
        signum = stop_signal(cause) if isinstance(cause, KeyboardInterrupt) else signal.SIGINT
        click.echo("interrupted" if signum == signal.SIGINT else f"stopped by {signal.Signals(signum).name}", err=True)
        return 128 + signum
    except OSError as exc:  # an output that cannot be written (a missing or read-only folder, a full disk)
        if os.environ.get("MOCAP_TRACEBACK") or exc.strerror is None:
            raise
        click.echo(f"error: {os_error_line(exc)}", err=True)
        return ExitStatus.RUN_FAILED
    return int(result) if isinstance(result, int) else ExitStatus.OK
