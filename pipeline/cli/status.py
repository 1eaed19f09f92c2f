"""The command line's exit statuses (README: "Exit status")."""

from __future__ import annotations

import enum


class ExitStatus(enum.IntEnum):
    OK = 0
    CHECK_FAILED = 1  # diff / check found a difference over the thresholds
    BAD_INPUT = 2  # malformed file, bad config, impossible warp, usage error
    RUN_FAILED = 3  # a render could not go on (a worker died, a file could not be written); its frames so far are kept
    INTERNAL_ERROR = 4  # a bug: the traceback is saved, not shown
    INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)
    TERMINATED = 143  # SIGTERM (128 + it), handled as Ctrl-C is
    OUTPUT_CLOSED = 141  # the pipe reading the output closed (``| head``): 128 + SIGPIPE, as a shell reports it
