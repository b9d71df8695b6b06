"""Start ``fake-massim`` in its own process and learn its port (for tests and benchmarks).

The CLI prints ``fake-massim: serving NAME on 127.0.0.1:PORT; waiting ...`` on stderr
as soon as it listens, so callers can pass ``--port 0`` and read the port from there.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from herdteam.errors import HerdteamError


def spawn_server(
    config: Path | str, *args: str, cwd: Path | None = None, python: list[str] | None = None
) -> tuple[subprocess.Popen[str], int]:
    """Run ``fake_massim.cli --config CONFIG --port 0 ARGS`` and return (process, port).

    ``python`` replaces the interpreter prefix (e.g. ``[sys.executable, "-m", "cProfile",
    "-o", path]``). stdout keeps the server's result; the caller owns the process.
    """
    cmd = [*(python or [sys.executable]), "-m", "fake_massim.cli", "--config", str(config)]
    cmd += ["--port", "0", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd)
    assert proc.stderr is not None
    line = proc.stderr.readline()
    if "127.0.0.1:" not in line:
        proc.kill()
        raise HerdteamError(f"fake-massim did not start: {line.strip() or 'no output'}")
    return proc, int(line.split("127.0.0.1:")[1].split(";")[0])


def server_result(proc: subprocess.Popen[str], timeout: float = 60.0) -> dict[str, Any]:
    """Wait for a ``--json`` server started by :func:`spawn_server`; its result object."""
    out, err = proc.communicate(timeout=timeout)
    if proc.returncode != 0:
        raise HerdteamError(f"the server failed: {err.strip()}")
    result: dict[str, Any] = json.loads(out)
    return result
