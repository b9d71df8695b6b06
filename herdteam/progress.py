"""One progress display for every long job: a status line on a terminal, lines elsewhere.

On a TTY the status is one line rewritten in place (at most every ``interval`` seconds);
in a log or a pipe it is a plain line every ``plain_interval`` seconds, so CI logs stay
short. :meth:`StatusLine.line` prints a permanent line (a simulation started, a job
finished) above the status. Used by ``herdteam run``/``match`` and the experiment runners.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import TextIO

_CLEAR = "\r\x1b[K"


class StatusLine:
    def __init__(
        self,
        stream: TextIO | None = None,
        *,
        tty: bool | None = None,
        interval: float = 0.2,
        plain_interval: float = 5.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stream = stream if stream is not None else sys.stderr
        if tty is None:
            tty = self.stream.isatty() or os.environ.get("HERDTEAM_PROGRESS") == "1"
        self.tty = tty
        self.interval = interval if tty else plain_interval
        self.clock = clock
        self._last = -float("inf")
        self._shown = ""  # the status text on screen (TTY) or last printed (plain)

    def update(self, text: str, *, force: bool = False) -> None:
        """Show ``text`` as the current status (rate-limited unless ``force``; the same
        text twice in a row is shown once)."""
        now = self.clock()
        if text == self._shown or (not force and now - self._last < self.interval):
            return
        self._last = now
        self._shown = text
        if self.tty:
            self.stream.write(_CLEAR + text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def line(self, text: str, *, redraw: bool = True) -> None:
        """A permanent line; on a TTY the status line is redrawn below it (or dropped)."""
        if self.tty:
            if not redraw:
                self._shown = ""
            self.stream.write(_CLEAR + text + "\n" + self._shown)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()
        self._shown = ""
