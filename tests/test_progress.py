"""The one status line (TTY and plain), and what ``herdteam run`` shows with it."""

from __future__ import annotations

import io
import socket
import subprocess
import sys
from pathlib import Path

from herdteam.experiments.jobs import JobProgress
from herdteam.progress import StatusLine
from tests.sync import HANG, LineWatch


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_on_a_terminal_one_line_is_rewritten_in_place_and_rate_limited() -> None:
    out, clock = io.StringIO(), Clock()
    line = StatusLine(out, tty=True, interval=0.2, clock=clock)
    line.update("step 1")
    line.update("step 2")  # too soon: skipped
    clock.now = 0.3
    line.update("step 3")
    line.line("simulation ended")
    line.close()
    text = out.getvalue()
    assert "step 2" not in text and "\n" not in text.split("simulation ended")[0]
    assert text.count("\r\x1b[K") == 3 and text.endswith("step 3\n")


def test_elsewhere_plain_periodic_lines() -> None:
    out, clock = io.StringIO(), Clock()
    line = StatusLine(out, tty=False, plain_interval=5.0, clock=clock)
    for t in range(12):
        clock.now = float(t)
        line.update(f"step {t}")
    line.update("forced", force=True)
    assert out.getvalue().splitlines() == ["step 0", "step 5", "step 10", "forced"]
    assert "\r" not in out.getvalue()


def test_job_progress_counts_units_and_jobs() -> None:
    out = io.StringIO()
    bar = JobProgress(100, 1, 3, unit="steps", line=StatusLine(out, tty=False))
    bar.put(50)
    bar.job_done()
    assert "50.0%" in bar.text() and "jobs 2/3" in bar.text()
    assert "jobs 2/3" in out.getvalue()


ROOT = Path(__file__).resolve().parents[1]


def test_run_waits_for_a_server_that_is_not_up_yet_then_shows_progress(tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    team = tmp_path / "team.toml"
    team.write_text(
        '[team]\npolicy = "random"\naccounts = [{ username = "red1", password = "1" }]\n'
    )
    world = tmp_path / "world.toml"
    world.write_text(
        'name = "tiny"\nsteps = 30\n[map]\nkind = "random"\nwidth = 20\nheight = 20\n'
        "cows = 5\nobstacles = 4\ncorral_width = 4\ncorral_height = 4\n"
        '[[teams]]\nname = "red"\nagents = 1\n'
    )
    run = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "herdteam.cli",
            "run",
            "--team",
            str(team),
            "--port",
            str(port),
            "--no-record",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        out_lines, err_lines = LineWatch(run.stdout), LineWatch(run.stderr)
        # the team has tried, failed and said so before the server comes up (a line the
        # team writes, not a sleep that hopes it started by then)
        err_lines.wait_for(
            lambda line: "waiting for the server: cannot connect" in line, "the first retry"
        )
        server = subprocess.Popen(
            [sys.executable, "-m", "fake_massim.cli", "--config", str(world), "--port",
             str(port)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            run.wait(timeout=HANG)
            out, err = out_lines.close(), err_lines.close()
            server.communicate(timeout=HANG)
        finally:
            server.kill()
    finally:
        run.kill()
    assert run.returncode == 0, err
    assert "Traceback" not in err
    assert f"waiting for the server: cannot connect to 127.0.0.1:{port}" in err
    assert "retrying in" in err
    assert "simulation 0 vs (no opponent): 20x20, 30 steps" in err
    assert "simulation 0 vs (no opponent): win" in out
