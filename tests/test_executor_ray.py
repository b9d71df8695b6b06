"""Sweeps on Ray give what local processes give: the same files from ``--jobs 1``,
``--jobs 2`` and a local Ray instance, for every runner (herding, goal search, league).

The instance is started here, on 127.0.0.1 only (two CPUs, no dashboard, no usage
reports), once for the module; the CLI runs connect to it with ``--address``. Skipped
where Ray is not installed (the optional extra ``cluster``).
"""

from __future__ import annotations

import logging
import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from herdteam.cli import main
from herdteam.errors import ConfigError
from herdteam.experiments.executor import (
    Executor,
    ExecutorKind,
    ExecutorSpec,
    LocalExecutor,
    open_executor,
)
from herdteam.experiments.jobs import JobProgress, Sink
from tests.test_executor import (
    LOOPBACK_ENV,
    herding_argv,
    interrupt_and_resume,
    results_tree,
    strip_timing,
)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ray_address() -> Iterator[str]:
    """A Ray instance of this test process on loopback; its GCS address."""
    with pytest.MonkeyPatch.context() as mp:
        for key, value in LOOPBACK_ENV.items():  # read by Ray when it is imported
            mp.setenv(key, value)
        ray = pytest.importorskip(
            "ray", reason="Ray is not installed (pip install -e '.[cluster]')"
        )
        ray.init(address="local", num_cpus=2, include_dashboard=False,
                 logging_level=logging.WARNING)
        try:
            assert ray.util.get_node_ip_address() == "127.0.0.1", "Ray left loopback"
            address: str = ray.get_runtime_context().gcs_address
            assert address.startswith("127.0.0.1:")
            yield address
        finally:
            ray.shutdown()


def _executors(ray_address: str) -> Iterator[tuple[str, Executor]]:
    yield "jobs1", LocalExecutor(1)
    yield "jobs2", LocalExecutor(2)
    with open_executor(ExecutorSpec(ExecutorKind.RAY, None, ray_address), 4) as executor:
        yield "ray", executor


def whoami(job: int, sink: Sink) -> tuple[int, int]:
    sink.put(job)
    return job, os.getpid()


def test_jobs_run_on_ray_workers(ray_address: str) -> None:
    done: dict[int, int] = {}
    progress = JobProgress(sum(range(6)), 0, 6, enabled=False)
    with open_executor(ExecutorSpec(ExecutorKind.RAY, 2, ray_address), 6) as executor:
        executor.run(list(range(6)), whoami, lambda j, r: done.update([r]), progress)
    assert sorted(done) == list(range(6))
    assert os.getpid() not in done.values()  # not run in this process
    assert progress.done == sum(range(6)) and progress.jobs_done == 6  # through the actor


def fails(job: int, sink: Sink) -> None:
    if job == 3:
        raise ConfigError(f"job {job}: bad input")
    raise ValueError(f"job {job}: a bug")


def test_a_jobs_error_comes_back_as_raised_locally(ray_address: str) -> None:
    spec = ExecutorSpec(ExecutorKind.RAY, None, ray_address)
    with open_executor(spec, 1) as executor:
        with pytest.raises(ConfigError, match=r"^job 3: bad input$"):  # one line, as locally
            executor.run([3], fails, lambda j, r: None, JobProgress(1, 0, 1, enabled=False))
        with pytest.raises(ValueError, match="job 4: a bug"):  # a bug keeps its traceback
            executor.run([4], fails, lambda j, r: None, JobProgress(1, 0, 1, enabled=False))


def test_herding_same_files_everywhere(ray_address: str, tmp_path: Path) -> None:
    from herdteam.experiments.herding import Condition, Job, aggregate, run_all, write_results

    conditions = [Condition(1, 2, True), Condition(1, 2, False)]
    jobs = [Job(c, s, 150) for s in (0, 1) for c in conditions]
    trees = {}
    for name, executor in _executors(ray_address):
        out = tmp_path / name
        run_all(jobs, out, executor)
        write_results(out, aggregate(out, conditions, [0, 1], 150))
        trees[name] = results_tree(out)
    assert len(trees["jobs1"]) == 9  # 4 curves, 4 summaries, results.json
    assert trees["jobs2"] == trees["jobs1"]
    assert trees["ray"] == trees["jobs1"]


def test_goal_search_same_files_everywhere(ray_address: str, tmp_path: Path) -> None:
    from herdteam.experiments.goalsearch.configfile import load_config
    from herdteam.experiments.goalsearch.methods import Method
    from herdteam.experiments.goalsearch.runner import RunSpec, run_experiment

    spec = RunSpec(Method.PROPOSED, 6, 4, 7, load_config())
    trees = {}
    for name, executor in _executors(ray_address):
        run_experiment(spec, tmp_path / name, executor, progress=False)
        trees[name] = results_tree(tmp_path / name)
    assert len([k for k in trees["jobs1"] if k.startswith("trials/")]) == 4
    assert trees["jobs2"] == trees["jobs1"]
    assert trees["ray"] == trees["jobs1"]


def test_league_same_files_everywhere(ray_address: str, tmp_path: Path) -> None:
    from herdteam.experiments.tournament.league import run_league, tally_league
    from herdteam.experiments.tournament.play import play_inprocess_game
    from herdteam.experiments.tournament.spec import league_games, league_maps, league_policies

    policies = league_policies(["random", "baseline"])
    maps = league_maps(None, 40)
    games = league_games(policies, maps, range(2), 40)
    leagues: dict[str, Any] = {}
    for name, executor in _executors(ray_address):
        out = tmp_path / name
        run = run_league(games, out, play_inprocess_game, executor=executor, show_progress=False)
        leagues[name] = (strip_timing(tally_league(policies, maps, games, run.records)),
                         results_tree(out))
    assert leagues["jobs1"][0]["games"] == 4
    assert leagues["jobs2"] == leagues["jobs1"]
    assert leagues["ray"] == leagues["jobs1"]


def test_cli_sweep_on_ray_gives_the_local_results(ray_address: str, tmp_path: Path) -> None:
    ray_out, local_out = tmp_path / "ray", tmp_path / "local"
    run = subprocess.run(
        [sys.executable, "-m", "herdteam.cli",
         *herding_argv(ray_out, "--executor", "ray", "--address", ray_address)],
        capture_output=True, text=True, timeout=600,
    )
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr
    assert main(herding_argv(local_out, "--jobs", "1")) == 0
    assert results_tree(ray_out) == results_tree(local_out)
    assert len(results_tree(ray_out)) == 9


def test_ctrl_c_on_ray_keeps_finished_jobs(ray_address: str, tmp_path: Path) -> None:
    interrupt_and_resume(tmp_path, "--executor", "ray", "--address", ray_address)


def test_unreachable_cluster_is_one_line(ray_address: str, tmp_path: Path) -> None:
    with socket.socket() as free:  # a loopback port nothing listens on
        free.bind(("127.0.0.1", 0))
        nobody = f"127.0.0.1:{free.getsockname()[1]}"
    assert nobody != ray_address
    run = subprocess.run(
        [sys.executable, "-m", "herdteam.cli",
         *herding_argv(tmp_path / "out", "--executor", "ray", "--address", nobody)],
        capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 1
    assert run.stderr.startswith(f"herdteam: error: cannot reach the Ray cluster at {nobody} ")
    assert run.stderr.count("\n") == 1, run.stderr
