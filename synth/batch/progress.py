"""A one-line progress bar with an ETA, on stderr."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: float) -> str:
    """``h:mm:ss`` or ``m:ss``.

    Parameters
    ----------
    seconds : float
        Duration (s); negative values count as 0, ``nan`` and ``inf`` give ``"?"``.
    """
    if seconds != seconds or seconds == float("inf"):
        return "?"
    s = int(round(max(0.0, seconds)))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Progress of a batch: ``done/total``, a bar, ok/error counts, elapsed and ETA.

    On a terminal the line is redrawn in place; otherwise (logs, CI) a line is
    printed every tenth of the work or every ``interval`` seconds.

    Parameters
    ----------
    total : int
        Runs in the suite.
    already : int
        Runs found finished in the store (counted as done, not in the ETA).
    label : str
        Prefix of the line.
    stream : file, optional
        Default ``sys.stderr``.
    enabled : bool
        False prints nothing.
    interval : float
        Off a terminal, longest time (s) between two printed lines.
    width : int
        Number of characters of the bar.
    """

    def __init__(self, total: int, already: int = 0, label: str = "synth batch", stream: TextIO | None = None,
                 enabled: bool = True, interval: float = 10.0, width: int = 24):
        self.total, self.already, self.label = total, already, label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.interval, self.width = interval, width
        self.ok = self.errors = 0
        self.t0 = time.perf_counter()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_print = -1e9
        self._last_step = -1
        self._t_first: float | None = None

    @property
    def done(self) -> int:
        return self.already + self.ok + self.errors

    def eta(self) -> float:
        """Seconds left, from this session's rate (``inf`` before the first result).

        The rate is measured from the first result on, so that the start-up of
        the executor (spawning workers, importing) does not inflate the ETA.
        """
        n = self.ok + self.errors
        if n == 0:
            return float("inf")
        left = self.total - self.done
        if n == 1 or self._t_first is None:
            return (time.perf_counter() - self.t0) / n * left
        return (time.perf_counter() - self._t_first) / (n - 1) * left

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        elapsed = time.perf_counter() - self.t0
        return (f"{self.label}: {self.done}/{self.total} {100 * frac:3.0f}% [{bar}] "
                f"{self.ok} ok, {self.errors} error | {format_duration(elapsed)} elapsed, "
                f"ETA {format_duration(self.eta())}")

    def update(self, status: str) -> None:
        """Count one finished run (``"ok"`` or ``"error"``) and redraw.

        Parameters
        ----------
        status : str
            Status of the finished run: ``"ok"`` counts as ok, anything else as an error.
        """
        if self._t_first is None:
            self._t_first = time.perf_counter()
        if status == "ok":
            self.ok += 1
        else:
            self.errors += 1
        self._draw()

    def _draw(self, final: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self._tty:
            if final or now - self._last_print > 0.1:
                self.stream.write("\r\033[K" + self.line() + ("\n" if final else ""))
                self.stream.flush()
                self._last_print = now
            return
        step = (10 * self.done) // self.total if self.total else 10
        if final or step > self._last_step or now - self._last_print > self.interval:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last_print, self._last_step = now, step

    def start(self) -> None:
        self._draw()

    def finish(self) -> None:
        """Draw the last line (ends the in-place line on a terminal)."""
        if self.enabled and (self._tty or self._last_step < 10):
            self._draw(final=True)
