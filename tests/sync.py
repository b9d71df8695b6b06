"""Explicit synchronisation for tests that drive a child process or a live server.

A test waits for what it needs to have happened (a line the child wrote, a file, a
counter) instead of sleeping for a time that assumes the machine's speed. Each wait has
one overall limit, :data:`HANG`, that only a real hang reaches: on a loaded machine the
wait is longer, never wrong.
"""

from __future__ import annotations

import os
import subprocess
import threading
import time
from collections.abc import Callable
from typing import IO, Any

#: seconds: a wait that lasts this long is a hang, not a slow machine
HANG = 120.0


def wait_until(
    predicate: Callable[[], bool],
    what: str,
    *,
    limit: float = HANG,
    proc: subprocess.Popen[Any] | None = None,
    every: float = 0.05,
) -> None:
    """Poll ``predicate`` until it holds; fail after ``limit`` seconds, or as soon as
    ``proc`` (the child that should make it hold) has exited."""
    deadline = time.monotonic() + limit
    while not predicate():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"{what}: the child exited first (code {proc.returncode})")
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {limit:.0f} s (a hang?)")
        time.sleep(every)


class LineWatch:
    """Reads a child's output stream line by line in a thread, keeping every line, so a
    test can wait for a line the child writes when it has reached some point."""

    def __init__(self, stream: IO[str] | None) -> None:
        assert stream is not None, "the stream must be a pipe"
        self.lines: list[str] = []
        self._eof = False
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream: IO[str]) -> None:
        try:
            for line in stream:
                with self._cond:
                    self.lines.append(line)
                    self._cond.notify_all()
        finally:
            with self._cond:
                self._eof = True
                self._cond.notify_all()

    def wait_for(self, predicate: Callable[[str], bool], what: str, limit: float = HANG) -> str:
        """The first line (from the start of the output) for which ``predicate`` holds,
        waiting for the child to write it; fails if the stream closes first."""
        deadline = time.monotonic() + limit
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    if predicate(line):
                        return line
                seen = len(self.lines)
                if self._eof:
                    raise AssertionError(f"{what}: the output ended first:\n{self.text()}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"{what}: not within {limit:.0f} s:\n{self.text()}")
                self._cond.wait(left)

    def text(self) -> str:
        with self._cond:
            return "".join(self.lines)

    def close(self, limit: float = HANG) -> str:
        """Everything the child wrote, once its stream has closed."""
        self._thread.join(limit)
        assert not self._thread.is_alive(), "the child's output never closed"
        return self.text()


def report_then_sleep(sink: Any, seconds: float) -> None:
    """A worker-pool job: say which process runs it (on ``sink``), then stay busy."""
    sink.put(os.getpid())
    time.sleep(seconds)
