"""Running many trials of a method, resumably, and averaging them.

Layout of an output directory::

    DIR/goalsearch.json                   marker {"kind": "goal-search", ...}
    DIR/trials/<method>/trial-007.json    one trial, written atomically
    DIR/<method>-steps.csv / .json        per agent, mean (and std) steps per episode

A trial file is reused when present and written with the same method, episodes, base
seed and digest of the config sections the method reads (``Method.config_sections``);
anything else is recomputed. So an interrupted run continues where it stopped, and
``--jobs`` changes nothing in the numbers (a trial's seed depends on the base seed and
its index only).
"""

from __future__ import annotations

import csv
import json
import os
import sys
import tempfile
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from herdteam.experiments.goalsearch.config import GoalSearchConfig
from herdteam.experiments.goalsearch.methods import Method, run_method_trial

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
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(data, fh)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
    if any(data.get(k) != v for k, v in header.items()):
        return None
    steps = data.get("steps")
    n_agents = len(spec.config.env.starts)
    if not isinstance(steps, list) or len(steps) != n_agents:
        return None
    if any(not isinstance(s, list) or len(s) != spec.episodes for s in steps):
        return None
    return steps


def _compute(spec: RunSpec, trial: int) -> tuple[int, list[list[int]]]:
    return trial, run_method_trial(spec.method, spec.config, spec.episodes, spec.seed, trial)


def _results(spec: RunSpec, missing: list[int], jobs: int) -> Iterator[tuple[int, list[list[int]]]]:
    if jobs <= 1 or len(missing) <= 1:
        for t in missing:
            yield _compute(spec, t)
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_compute, spec, t) for t in missing]
        for fut in as_completed(futures):
            yield fut.result()


def run_experiment(spec: RunSpec, out: Path, jobs: int = 1, progress: bool = True) -> Path:
    """Run (or resume) every trial of ``spec`` into ``out``; returns the CSV path."""
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / MARKER, {"kind": KIND, "format": 1})
    runs: dict[int, list[list[int]]] = {}
    missing = []
    for t in range(spec.trials):
        stored = load_trial(out, spec, t)
        if stored is None:
            missing.append(t)
        else:
            runs[t] = stored
    bar = _progress(spec, len(runs), progress)
    for t, steps in _results(spec, missing, jobs):
        write_json_atomic(trial_path(out, spec.method, t), {**spec.trial_header(t), "steps": steps})
        runs[t] = steps
        bar.update(1)
    bar.close()
    return write_summary(out, spec, [runs[t] for t in range(spec.trials)])


class _Bar:
    """tqdm if installed, else a plain counter on stderr (or nothing)."""

    def __init__(self, total: int, done: int, desc: str, enabled: bool) -> None:
        self._tqdm: Any = None
        self._enabled = enabled
        self._n, self._total, self._desc = done, total, desc
        if not enabled:
            return
        try:
            from tqdm import tqdm  # type: ignore[import-untyped]
        except ImportError:
            print(f"{desc}: {done}/{total} trials", file=sys.stderr)
            return
        self._tqdm = tqdm(total=total, initial=done, desc=desc, unit="trial", file=sys.stderr)

    def update(self, n: int) -> None:
        self._n += n
        if self._tqdm is not None:
            self._tqdm.update(n)
        elif self._enabled:
            print(f"{self._desc}: {self._n}/{self._total} trials", file=sys.stderr)

    def close(self) -> None:
        if self._tqdm is not None:
            self._tqdm.close()


def _progress(spec: RunSpec, done: int, enabled: bool) -> _Bar:
    return _Bar(spec.trials, done, f"goal-search {spec.method.value}", enabled)


def summarise(trials: Iterable[list[list[int]]]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std over trials: arrays of shape (agents, episodes)."""
    arr = np.asarray(list(trials), dtype=np.float64)  # (trials, agents, episodes)
    return arr.mean(axis=0), arr.std(axis=0)


def write_summary(out: Path, spec: RunSpec, trials: list[list[list[int]]]) -> Path:
    mean, std = summarise(trials)
    n_agents, n_episodes = mean.shape
    csv_path = out / f"{spec.method.value}-steps.csv"
    tmp = csv_path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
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
    os.replace(tmp, csv_path)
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
    """Every method's summary JSON found in ``out``, in Method order."""
    found: dict[Method, dict[str, Any]] = {}
    for m in Method:
        path = out / f"{m.value}-steps.json"
        if path.exists():
            found[m] = json.loads(path.read_text())
    return found


def is_goal_search_dir(path: Path) -> bool:
    try:
        return bool(json.loads((path / MARKER).read_text()).get("kind") == KIND)
    except (OSError, ValueError, AttributeError):
        return False
