"""Progress of a long run: a bar with ETA on a terminal, plain log lines otherwise."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress(total, "rendering") as p: p.advance()``.

    On a TTY (stderr) it draws a rich progress bar with elapsed time and ETA; elsewhere (CI logs,
    pipes) it writes a plain line every 10 % or 15 s, so logs stay readable.
    """

    def __init__(self, total: int, description: str, enabled: bool = True, stream=None) -> None:
        self.total, self.description, self.done = total, description, 0
        self.stream = stream or sys.stderr
        self.tty = enabled and getattr(self.stream, "isatty", lambda: False)()
        self.enabled = enabled
        self._bar = None
        self._t0 = self._last = time.monotonic()
        self._next_pct = 10

    def __enter__(self) -> Progress:
        if self.tty:
            from rich.console import Console  # rich takes a twentieth of a second; only a terminal shows a bar
            from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=Console(file=self.stream),
                transient=False,
            )
            self._bar.start()
            self._task = self._bar.add_task(self.description, total=self.total)
        return self

    def advance(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(self._task, advance=n)
            return
        if not self.enabled or not self.total:
            return
        now = time.monotonic()
        pct = 100 * self.done / self.total
        if pct >= self._next_pct or now - self._last > 15 or self.done == self.total:
            elapsed = now - self._t0
            eta = elapsed / self.done * (self.total - self.done) if self.done else float("nan")
            self.stream.write(
                f"{self.description}: {self.done}/{self.total} ({pct:.0f}%), {elapsed:.1f} s elapsed, ETA {eta:.1f} s\n"
            )
            self.stream.flush()
            self._last = now
            while self._next_pct <= pct:
                self._next_pct += 10

    def note(self, line: str) -> None:
        """A line of its own (above the bar on a terminal), e.g. for a batch's finished clip;
        thread-safe, and shown whenever the progress is."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.console.print(line, markup=False, highlight=False)
        else:
            self.stream.write(line + "\n")
            self.stream.flush()

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()
