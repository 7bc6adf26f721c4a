"""What feedmix prints while it works: one mechanism for every command.

:class:`Echo` writes lines at three verbosities (``-q`` errors and warnings
only, default, ``-v`` details), warnings with a ``warning:`` prefix, and the
progress of long work.  It sits on top of :mod:`logging`: every line and
warning is also a record of the ``feedmix`` logger (details at DEBUG, lines at
INFO, warnings at WARNING), so a library user routes or silences them as any
library's; verbosity -2 prints nothing and leaves the messages to the logger.
Progress:

* on a terminal, one bar redrawn in place with the percentage and the time
  left (ETA, once it means something: :data:`ETA_MIN_FRACTION` of the work
  done and :data:`ETA_MIN_SECONDS` elapsed);
* off a terminal (a pipe, a log file, CI) or with ``TERM=dumb``, no escape
  codes: a plain line at a steady pace, every ``interval`` seconds or every
  10 %, whichever comes first, with the percentage and the ETA.

Examples
--------
>>> import io
>>> out = io.StringIO()
>>> e = Echo(0, out, interval=0.0, quiet_start=0.0)
>>> e.progress("[3/6] gain", 5, 10)
>>> out.getvalue().startswith("[3/6] gain ... 50 % (5/10)")
True
"""

from __future__ import annotations

import logging
import os
import sys
import time

LOG = logging.getLogger("feedmix")
"""The package's logger: every line an :class:`Echo` prints is also one of its records."""

#: No time left is estimated before this share of the work is done: the first units (imports, a
#: numba compilation, a pool's start) run at a rate that says nothing about the rest.
ETA_MIN_FRACTION = 0.1
#: ... nor before the task has run this long [s].
ETA_MIN_SECONDS = 2.0
#: An estimate below this is not shown ("ETA 0 s" at 13 % says nothing) [s].
ETA_MIN_SHOWN = 1.0


def _duration(seconds: float) -> str:
    """``75`` -> ``'1 min 15 s'``."""
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    m, s = divmod(int(round(seconds)), 60)
    if m < 60:
        return f"{m} min {s:02d} s"
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min"


class Echo:
    """Terminal output of a command (see the module docstring).

    Parameters
    ----------
    verbosity : int
        -2 silent (only the ``feedmix`` logger's records), -1 quiet (errors and warnings
        only), 0 normal, 1 verbose.
    stream : file, optional
        Where to write; standard error by default (standard output stays for results).
    interval : float
        Seconds between two progress lines off a terminal [s].
    quiet_start : float
        No progress line off a terminal before the task has run this long [s].
    """

    def __init__(self, verbosity: int = 0, stream=None, interval: float = 10.0, quiet_start: float = 3.0):
        self.quiet_start = quiet_start
        self.verbosity = verbosity
        self.stream = stream or sys.stderr
        self.tty = (hasattr(self.stream, "isatty") and self.stream.isatty()
                    and os.environ.get("TERM", "") not in ("dumb", ""))
        self.interval = interval
        self._bar = False
        self._task = None  # (prefix, started, last printed time, last printed decile)

    def line(self, text: str, level: int = 0) -> None:
        """Print ``text`` when the verbosity is at least ``level``; log it in any case."""
        LOG.log(logging.DEBUG if level > 0 else logging.INFO, text.strip())
        self._print(text, level)

    def detail(self, text: str) -> None:
        """A detail line, shown with ``-v``."""
        self.line(f"      {text}", level=1)

    def warn(self, text: str) -> None:
        """A warning: shown at every verbosity, ``-q`` included."""
        LOG.warning(text)
        self._print(f"feedmix: warning: {text}", -1)

    def _print(self, text: str, level: int) -> None:
        if self.verbosity >= level and self.verbosity > -2:
            self._clear()
            print(text, file=self.stream, flush=True)

    def progress(self, prefix: str, done: int, total: int) -> None:
        """Report ``done`` of ``total`` units of the task named ``prefix``."""
        if self.verbosity < 0 or total <= 0:
            return
        now = time.monotonic()
        if self._task is None or self._task[0] != prefix:
            self._task = [prefix, now, now, -1]
        started = self._task[1]
        frac = min(1.0, done / total)
        eta = ""
        if done < total and frac >= ETA_MIN_FRACTION and now - started >= ETA_MIN_SECONDS:
            left = (total - done) / (done / (now - started))
            eta = f", ETA {_duration(left)}" if left >= ETA_MIN_SHOWN else ""
        text = f"{prefix} ... {frac * 100:.0f} % ({done}/{total}){eta}"
        if self.tty:
            width = 30
            fill = int(width * frac)
            self.stream.write(f"\r{prefix} [{'#' * fill}{'.' * (width - fill)}] {frac * 100:3.0f} % {done}/{total}{eta}\033[K")
            self.stream.flush()
            self._bar = True
            return
        decile = int(frac * 10)
        if now - started < self.quiet_start:  # short work stays quiet: its done line says enough
            return
        if done < total and (now - self._task[2] >= self.interval or decile > self._task[3]):
            self._task[2], self._task[3] = now, decile
            print(text, file=self.stream, flush=True)

    def _clear(self) -> None:
        if self._bar:
            self.stream.write("\r\033[K")
            self._bar = False
