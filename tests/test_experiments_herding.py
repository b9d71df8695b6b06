"""The herding experiment runner: metrics by hand, a smoke run, resume, --jobs independence."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from herdteam.errors import ConfigError
from herdteam.experiments import herding
from herdteam.experiments.compare import compare
from herdteam.experiments.executor import LocalExecutor
from herdteam.experiments.herding import Condition, Job, aggregate, run_all, write_results
from herdteam.experiments.metrics import (
    convergence_step,
    curve_metrics,
    estimate,
    mean_band,
    transfer_rate,
)


def test_curve_metrics_by_hand() -> None:
    curve = np.concatenate([np.linspace(0, 50, 100), np.full(100, 50.0)])
    m = curve_metrics(curve)
    assert m.final == pytest.approx(50.0)
    assert m.peak == pytest.approx(50.0)
    assert m.auc == pytest.approx((25.0 * 100 + 50.0 * 100) / 200)
    assert m.jumpstart == pytest.approx(np.linspace(0, 50, 100)[:20].mean())
    # smoothed over 2 steps (1% of 200), the ramp enters the 2-point band around 48
    smooth = (curve[:-1] + curve[1:]) / 2
    first_inside = int(np.flatnonzero(np.abs(smooth - 50) > 2.0)[-1]) + 1
    assert m.convergence == first_inside + 1 == 96


def test_convergence_of_a_curve_that_leaves_the_band_late() -> None:
    curve = np.full(100, 10.0)
    curve[90] = 20.0
    assert convergence_step(curve, 10.0) == 91
    assert convergence_step(curve, 10.0, band=10.0) == 0
    assert convergence_step(np.full(5, 3.0), 3.0) == 0


def test_estimate_and_transfer_rate() -> None:
    e = estimate([1.0, 2.0, 3.0])
    assert e.mean == 2.0 and e.n == 3
    assert e.ci95 == pytest.approx(4.303 * 1.0 / math.sqrt(3))
    assert math.isnan(estimate([5.0]).ci95) and estimate([5.0]).text() == "5.00"
    assert transfer_rate(141.4, 100.0) == pytest.approx(0.414)
    assert transfer_rate(0.0, 0.0) == 0.0


def test_mean_band_downsamples() -> None:
    steps, mean, half = mean_band([np.arange(10.0), np.arange(10.0) + 2], points=5)
    assert len(steps) == len(mean) == len(half) == 5
    assert mean.tolist() == pytest.approx([1.5, 3.5, 5.5, 7.5, 9.5])
    # two curves 2 apart: sd = sqrt(2), t(1 dof) = 12.706, half = 12.706 * sqrt(2) / sqrt(2)
    assert half.tolist() == pytest.approx([12.706] * 5)


def test_condition_keys_round_trip() -> None:
    for c in (*herding.TABLE3, *herding.FIG14):
        assert Condition.from_key(c.key) == c
    assert len(herding.TABLE3) == 8


def _run(out: Path, jobs: int, steps: int = 300) -> list[Job]:
    conds = [Condition(1, 2, True), Condition(1, 2, False)]
    job_list = [Job(c, s, steps) for c in conds for s in (0, 1)]
    run_all(job_list, out, LocalExecutor(jobs))
    write_results(out, aggregate(out, conds, [0, 1], steps))
    return job_list


@pytest.mark.slow
def test_smoke_run_resume_and_jobs_independence(tmp_path: Path) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    jobs = _run(one, 1)
    _run(two, 2)
    for job in jobs:
        a = (one / job.condition.key / f"{job.stem}.csv").read_text()
        b = (two / job.condition.key / f"{job.stem}.csv").read_text()
        assert a == b, f"{job.condition.key}/{job.stem} depends on --jobs"
        assert len(a.splitlines()) == 301
    results = json.loads((one / "results.json").read_text())
    entry = results["conditions"]["s1-ss2-transfer-heur"]
    assert entry["state_space_size"] == 882 and entry["seeds"] == [0, 1]
    for key in ("final_success", "convergence_iteration", "auc", "jumpstart"):
        assert entry[key]["n"] == 2
    # resume: nothing left to do, nothing rewritten
    stamp = {p: p.stat().st_mtime_ns for p in one.rglob("seed*.json")}
    _run(one, 1)
    assert {p: p.stat().st_mtime_ns for p in one.rglob("seed*.json")} == stamp
    text, path = compare(one)
    assert path.exists() and "| With transfer | One | 2 |" in text and "Transfer rate" in text


def test_corral_ne_swaps_the_corner_corrals_and_nothing_else() -> None:
    sw = herding.scenario_config(2, 4, 100)
    ne = herding.scenario_config(2, 4, 100, corral="ne")
    assert ne.corrals == sw.corrals[::-1] and ne.corrals[0].x0 > 0
    for name in ("obstacles", "cows", "teams", "seed", "rules", "scoring"):
        assert repr(getattr(ne, name)) == repr(getattr(sw, name)), name
    with pytest.raises(ConfigError, match="corral 'se'"):
        herding.scenario_config(1, 0, 10, corral="se")
    # the default leaves a job's settings as before the option (old games resume) ...
    job = Job(Condition(1, 2, False), 0, 50)
    assert "corral" not in job.settings()
    ne_job = Job(Condition(1, 2, False), 0, 50, corral="ne")
    assert ne_job.settings()["corral"] == "ne" and ne_job.folder == job.folder
    # ... and an NE game is another game: the team's score counts the other corner
    assert not np.array_equal(herding.run_job(job)["curve"], herding.run_job(ne_job)["curve"])


def test_interrupted_job_reruns(tmp_path: Path) -> None:
    job = Job(Condition(1, 2, False), 3, 50)
    folder = tmp_path / job.condition.key
    folder.mkdir(parents=True)
    (folder / "seed3.csv").write_text("step,success\n0,1.0\n")  # the json never came
    assert herding.load_job(tmp_path, job) is None
    (folder / "seed3.json").write_text('{"settings": {"steps": 999}}')  # other settings
    assert herding.load_job(tmp_path, job) is None


@pytest.mark.slow
def test_cli_smoke_and_clear_errors(tmp_path: Path) -> None:
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "herdteam.cli"]
    run = subprocess.run(
        [
            *cmd,
            "experiment",
            "herding",
            "--scenario",
            "1",
            "--state-space",
            "2",
            "--steps",
            "200",
            "--seeds",
            "1",
            "--jobs",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert json.loads((out / "results.json").read_text())["steps"] == 200
    cmp = subprocess.run(
        [*cmd, "experiment", "compare", str(out)], capture_output=True, text=True, timeout=60
    )
    assert cmp.returncode == 0 and "Table 3 layout" in cmp.stdout
    pytest.importorskip("matplotlib")
    plot = subprocess.run([*cmd, "plot", str(out)], capture_output=True, text=True, timeout=120)
    assert plot.returncode == 0, plot.stderr
    assert (out / "fig09-scenario1-ss2.png").stat().st_size > 5000
    missing = subprocess.run(
        [*cmd, "experiment", "compare", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert missing.returncode == 1 and "not found" in missing.stderr
    assert "Traceback" not in missing.stderr


@pytest.mark.slow
def test_herdteam_cli_dispatches_goal_search_and_its_plots(tmp_path: Path) -> None:
    from herdteam.cli import main

    out = tmp_path / "gs"
    args = [
        "experiment",
        "goal-search",
        "--method",
        "proposed",
        "--episodes",
        "2",
        "--trials",
        "1",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(args) == 0
    assert (out / "goalsearch.json").exists()
    pytest.importorskip("matplotlib")
    assert main(["plot", str(out)]) == 0
    assert (out / "goalsearch-agent1.png").exists()
    assert main(["plot", str(tmp_path / "missing")]) == 1
