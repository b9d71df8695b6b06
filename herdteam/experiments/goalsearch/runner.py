"""Running many trials of a method, resumably, and averaging them.

Layout of an output directory::

    DIR/goalsearch.json                   marker {"kind": "goal-search", ...}
    DIR/trials/<method>/trial-007.json    one trial (steps, CPU and wall seconds), atomically
    DIR/<method>-steps.csv / .json        per agent, mean (and std) steps per episode

A trial file is reused when present and written with the same method, episodes, base
seed and digest of the config sections the method reads (``Method.config_sections``);
anything else is recomputed. So an interrupted run continues where it stopped, and
``--jobs`` and ``--executor`` change nothing in the numbers (a trial's seed depends on
the base seed and its index only).
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from herdteam.errors import ResultsError
from herdteam.experiments.executor import SERIAL, Executor
from herdteam.experiments.folders import GOAL_SEARCH, claim_folder
from herdteam.experiments.goalsearch.config import GoalSearchConfig
from herdteam.experiments.goalsearch.methods import Method, run_method_trial
from herdteam.experiments.jobs import JobProgress, Sink
from herdteam.files import atomic_write, make_out_folder

MARKER = "goalsearch.json"
KIND = "goal-search"


@dataclass(frozen=True)
class RunSpec:
    method: Method
    episodes: int
    trials: int
    seed: int
    config: GoalSearchConfig

    def digest(self) -> str:
        """Digest of the settings the method uses (others do not invalidate its trials)."""
        return self.config.digest(self.method.config_sections)

    def trial_header(self, trial: int) -> dict[str, Any]:
        return {
            "method": self.method.value,
            "trial": trial,
            "episodes": self.episodes,
            "seed": self.seed,
            "config_digest": self.digest(),
        }


def write_json_atomic(path: Path, data: Any) -> None:
    atomic_write(path, json.dumps(data))


def trial_path(out: Path, method: Method, trial: int) -> Path:
    return out / "trials" / method.value / f"trial-{trial:03d}.json"


def load_trial(out: Path, spec: RunSpec, trial: int) -> list[list[int]] | None:
    """The stored steps of a trial if the file exists and matches ``spec``; else None."""
    path = trial_path(out, spec.method, trial)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    header = spec.trial_header(trial)
    if not isinstance(data, dict) or any(data.get(k) != v for k, v in header.items()):
        return None
    steps = data.get("steps")
    n_agents = len(spec.config.env.starts)
    if not isinstance(steps, list) or len(steps) != n_agents:
        return None
    if any(not isinstance(s, list) or len(s) != spec.episodes for s in steps):
        return None
    return steps


@dataclass(frozen=True)
class TrialResult:
    steps: list[list[int]]
    cpu_seconds: float  # the worker's CPU time for the trial (little affected by the load)
    wall_seconds: float


def _compute(job: tuple[RunSpec, int], progress: Sink) -> TrialResult:
    spec, trial = job
    wall, cpu = time.perf_counter(), time.process_time()
    steps = run_method_trial(spec.method, spec.config, spec.episodes, spec.seed, trial)
    result = TrialResult(steps, time.process_time() - cpu, time.perf_counter() - wall)
    progress.put(1)
    return result


def run_experiment(
    spec: RunSpec, out: Path, executor: Executor = SERIAL, progress: bool = True
) -> Path:
    """Run (or resume) every trial of ``spec`` into ``out``; returns the CSV path."""
    claim_folder(out, GOAL_SEARCH)
    make_out_folder(out)
    write_json_atomic(out / MARKER, {"kind": KIND, "format": 1})
    runs: dict[int, list[list[int]]] = {}
    missing = []
    for t in range(spec.trials):
        stored = load_trial(out, spec, t)
        if stored is None:
            missing.append(t)
        else:
            runs[t] = stored

    def done(job: tuple[RunSpec, int], result: TrialResult) -> None:
        t = job[1]
        timing = {
            "cpu_seconds": round(result.cpu_seconds, 3),
            "wall_seconds": round(result.wall_seconds, 3),
        }
        record = {**spec.trial_header(t), **timing, "steps": result.steps}
        write_json_atomic(trial_path(out, spec.method, t), record)
        runs[t] = result.steps

    bar = JobProgress(
        len(missing),
        len(runs),
        spec.trials,
        unit="trials",
        label=f"goal-search {spec.method.value} ",
        enabled=progress,
    )
    executor.run([(spec, t) for t in missing], _compute, done, bar)
    return write_summary(out, spec, [runs[t] for t in range(spec.trials)])


def summarise(trials: Iterable[list[list[int]]]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std over trials: arrays of shape (agents, episodes)."""
    arr = np.asarray(list(trials), dtype=np.float64)  # (trials, agents, episodes)
    return arr.mean(axis=0), arr.std(axis=0)


def write_summary(out: Path, spec: RunSpec, trials: list[list[list[int]]]) -> Path:
    mean, std = summarise(trials)
    n_agents, n_episodes = mean.shape
    csv_path = out / f"{spec.method.value}-steps.csv"
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(
        ["episode"]
        + [f"agent{i + 1}_mean" for i in range(n_agents)]
        + [f"agent{i + 1}_std" for i in range(n_agents)]
    )
    for e in range(n_episodes):
        w.writerow(
            [e + 1]
            + [f"{mean[i, e]:.2f}" for i in range(n_agents)]
            + [f"{std[i, e]:.2f}" for i in range(n_agents)]
        )
    atomic_write(csv_path, text.getvalue())
    write_json_atomic(
        out / f"{spec.method.value}-steps.json",
        {
            "kind": KIND,
            "method": spec.method.value,
            "trials": spec.trials,
            "episodes": spec.episodes,
            "seed": spec.seed,
            "config_digest": spec.digest(),
            "config": spec.config.to_dict(),
            "mean_steps": np.round(mean, 2).tolist(),
            "std_steps": np.round(std, 2).tolist(),
        },
    )
    return csv_path


def load_summaries(out: Path) -> dict[Method, dict[str, Any]]:
    """Every method's summary JSON found in ``out``, in Method order; a ResultsError
    names a file that is unreadable or not a summary."""
    found: dict[Method, dict[str, Any]] = {}
    for m in Method:
        path = out / f"{m.value}-steps.json"
        if path.exists():
            found[m] = _load_summary(path)
    return found


def _load_summary(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{path}: unreadable ({exc})") from None
    if not _is_summary(data):
        raise ResultsError(f"{path}: damaged goal-search summary (not one this code wrote)")
    return dict(data)


def _is_summary(data: Any) -> bool:
    """Has what the tables and figures read (a hand-edited file may not)."""
    if not isinstance(data, dict) or data.get("kind") != KIND:
        return False
    config, means = data.get("config"), data.get("mean_steps")
    if not isinstance(config, dict) or not isinstance(config.get("env"), dict):
        return False
    if not isinstance(data.get("trials"), int) or not isinstance(means, list) or not means:
        return False
    return all(isinstance(row, list) and row for row in means)


def is_goal_search_dir(path: Path) -> bool:
    """Whether ``path`` holds goal-search results (its marker); a marker that is there
    but damaged is a ResultsError, not another kind of folder."""
    marker = path / MARKER
    if not marker.exists():
        return False
    try:
        data = json.loads(marker.read_text())
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{marker}: unreadable ({exc})") from None
    if not isinstance(data, dict) or data.get("kind") != KIND:
        raise ResultsError(f"{marker}: damaged goal-search marker (no kind {KIND!r})")
    return True
