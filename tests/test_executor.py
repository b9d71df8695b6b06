"""The experiment executor: its options, Ctrl-C on local processes, Ray without Ray.

The Ray runs themselves (same JSON from ``--jobs 1``, ``--jobs 2`` and a local Ray
instance) are in tests/test_executor_ray.py.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from herdteam.cli import main
from herdteam.errors import ConfigError
from herdteam.experiments.executor import (
    INSTALL_RAY,
    ExecutorKind,
    ExecutorSpec,
    LocalExecutor,
    open_executor,
)
from tests.sync import HANG, LineWatch, wait_until

ROOT = Path(__file__).resolve().parents[1]

LOOPBACK_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}
TIMING = {
    "seconds", "steps_per_second", "steps_per_second_median", "game_seconds",
    "cpu_seconds", "wall_seconds",  # a goal-search trial's compute time
}


def strip_timing(value: Any) -> Any:
    """A result without the fields that measure time (they differ run to run)."""
    if isinstance(value, dict):
        return {k: strip_timing(v) for k, v in value.items() if k not in TIMING}
    if isinstance(value, list):
        return [strip_timing(v) for v in value]
    return value


def results_tree(out: Path) -> dict[str, Any]:
    """Every file a sweep wrote under ``out``: JSON parsed (timing left out), the rest as
    text."""
    tree: dict[str, Any] = {}
    for path in sorted(p for p in out.rglob("*") if p.is_file()):
        key = path.relative_to(out).as_posix()
        text = path.read_text(encoding="utf-8")
        tree[key] = strip_timing(json.loads(text)) if path.suffix == ".json" else text
    return tree


def herding_argv(out: Path, *extra: str, steps: int = 200, seeds: int = 2) -> list[str]:
    return [
        "experiment", "herding", "--scenario", "1", "--state-space", "2",
        "--steps", str(steps), "--seeds", str(seeds), "--out", str(out), *extra,
    ]


def test_spec_rejects_bad_combinations() -> None:
    with pytest.raises(ConfigError, match="only with --executor ray"):
        ExecutorSpec(ExecutorKind.LOCAL, 2, "127.0.0.1:6379")
    with pytest.raises(ConfigError, match="at least one"):
        ExecutorSpec(ExecutorKind.RAY, 0)
    with pytest.raises(ConfigError, match="empty"):
        ExecutorSpec(ExecutorKind.RAY, None, " ")
    assert ExecutorSpec(ExecutorKind.LOCAL, None).local_workers(3) == min(3, os.cpu_count() or 1)
    assert ExecutorSpec(ExecutorKind.LOCAL, 8).local_workers(3) == 3
    with open_executor(ExecutorSpec(ExecutorKind.LOCAL, 4), 2) as executor:
        assert isinstance(executor, LocalExecutor) and executor.workers == 2


@pytest.mark.parametrize(
    "argv",
    [
        ["--address", "127.0.0.1:6379"],
        ["--jobs", "0"],
    ],
)
def test_cli_option_errors_are_one_line(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(herding_argv(out, *argv)) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("herdteam: error: --")
    assert not out.exists()  # nothing was written for a bad command


@pytest.mark.parametrize(
    "command",
    [
        ["experiment", "herding", "--steps", "10", "--seeds", "1"],
        ["experiment", "goal-search", "--episodes", "1", "--trials", "1", "--no-progress"],
        ["tournament", "--policy", "random", "--policy", "baseline", "--seeds", "1"],
    ],
)
def test_ray_missing_says_how_to_install(
    command: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as when not installed
    monkeypatch.delitem(sys.modules, "herdteam.experiments.rayexec", raising=False)
    for key in LOOPBACK_ENV:
        monkeypatch.delenv(key, raising=False)
    assert main([*command, "--out", str(tmp_path / "out"), "--executor", "ray"]) == 1
    err = capsys.readouterr().err
    assert err == f"herdteam: error: {INSTALL_RAY}\n"
    assert "pip install 'herdteam[cluster]'" in err
    # set before Ray would be imported: a private instance stays on loopback, reports nothing
    assert {k: os.environ.get(k) for k in LOOPBACK_ENV} == LOOPBACK_ENV


#: the progress line a sweep prints once its N-th job (N >= 1) is finished and written
JOBS_DONE = re.compile(r"\bjobs ([1-9]\d*)/(\d+)\b")


def interrupt_and_resume(tmp_path: Path, *executor: str) -> None:
    """Ctrl-C (SIGINT to the command alone) after the first finished job: exit 130 with
    one line, the finished jobs kept as they were, and a rerun plays only the rest and
    gives what an uninterrupted run gives.

    The signal is synchronised with the sweep, not timed: the sweep prints its progress
    line ``jobs N/6`` after job N's files and results.json are written, and the signal
    goes as soon as that line with N >= 1 is read from its stderr."""
    out = tmp_path / "out"
    argv = herding_argv(out, *executor, steps=400, seeds=3)
    cmd = [sys.executable, "-m", "herdteam.cli", *argv]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("HERDTEAM_PROGRESS", None)  # plain progress lines on the pipe
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        stderr = LineWatch(proc.stderr)
        line = stderr.wait_for(lambda text: JOBS_DONE.search(text) is not None,
                               "the sweep's first finished job")
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=HANG)
        err = stderr.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    match = JOBS_DONE.search(line)
    assert match is not None and match[2] == "6", line
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == "herdteam: interrupted"
    kept = {p: p.read_bytes() for p in out.rglob("seed*.json")}
    assert int(match[1]) <= len(kept)  # every job the line counted is on disk
    assert 1 <= len(kept) < 6, "the interrupt came too late to test anything"
    stamps = {p: p.stat().st_mtime_ns for p in kept}
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert rerun.returncode == 0, rerun.stderr
    assert {p: p.stat().st_mtime_ns for p in kept} == stamps  # not played again
    assert len(list(out.rglob("seed*.json"))) == 6
    whole = tmp_path / "whole"
    assert main(herding_argv(whole, "--jobs", "1", steps=400, seeds=3)) == 0
    assert results_tree(out) == results_tree(whole)


@pytest.mark.slow
def test_ctrl_c_on_local_processes_keeps_finished_jobs(tmp_path: Path) -> None:
    interrupt_and_resume(tmp_path, "--jobs", "2")


# Each worker says its pid from inside its job (so its parent watch, started by the
# pool's initializer before any job, is running), then stays busy far longer than the
# test waits: a worker that outlives its parent is caught, not saved by its job's end.
POOL_SCRIPT = """
import time
from herdteam.experiments.jobs import WorkerPool
from tests.sync import report_then_sleep
with WorkerPool(2) as pool:
    futures = [pool.executor.submit(report_then_sleep, pool.sink, 3600) for _ in range(2)]
    pids = {pool.sink.get(timeout=120) for _ in range(2)}
    assert pids == set(pool.executor._processes), (pids, set(pool.executor._processes))
    print(" ".join(str(p) for p in [*sorted(pids), pool._manager._process.pid]), flush=True)
    time.sleep(3600)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except (ProcessLookupError, FileNotFoundError):
        return False
    return state != "Z"  # a zombie has exited


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to see the workers")
def test_workers_exit_when_their_parent_is_killed_outright() -> None:
    parent = subprocess.Popen([sys.executable, "-c", POOL_SCRIPT], stdout=subprocess.PIPE,
                              text=True, cwd=ROOT)
    workers: list[int] = []
    try:
        try:
            assert parent.stdout is not None
            workers = [int(p) for p in parent.stdout.readline().split()]
            # two workers and the manager of their progress queue
            assert len(workers) == 3 and all(_alive(p) for p in workers)
        finally:
            parent.kill()  # SIGKILL: the pool gets no chance to stop its workers
            parent.wait()
        # each checks its parent every second; the limit only catches a worker left running
        with contextlib.suppress(AssertionError):
            wait_until(lambda: not any(_alive(p) for p in workers), "workers exit", limit=60)
        assert not any(_alive(p) for p in workers), "orphaned workers still running"
    finally:
        for pid in workers:  # a failed check must not leave them busy for an hour
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
