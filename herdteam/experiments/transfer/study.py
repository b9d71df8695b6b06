"""Running the transfer study and reading its statistics off the games' files.

Every game is a :class:`StudyGame` (a line of the design, an arm, a seed, the longest
budget of its line), played by the herding experiments' runner
(:func:`herdteam.experiments.herding.run_all`: the same executor, files and resuming).
:func:`aggregate` reads the curves back, cuts them to each cell's budget and compares
each sharing arm with the independent learners of the same cell and seeds: per arm the
mean and 95 % interval of the AUC (mean success over the game, Eq. 6's S) and of the
final success; per sharing arm the difference with its Welch interval, Welch's p, Hedges'
g and Holm's adjusted p across the cells (one family per arm and metric). The results
depend on the files alone, not on how many processes wrote them.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from herdteam.experiments.executor import SERIAL, Executor
from herdteam.experiments.herding import (
    Condition,
    GameBatch,
    load_curve,
    load_job,
    run_all,
    run_batch,
    scenario_config,
)
from herdteam.experiments.jobs import Sink
from herdteam.experiments.metrics import curve_metrics
from herdteam.experiments.transfer.design import KIND, Arm, Cell, Corral, Design, Setting
from herdteam.files import atomic_write
from herdteam.stats import hedges_g, holm_adjust, mean_ci, paired_t, welch_diff_ci, welch_t

RESULTS = "results.json"
METRICS = ("auc", "final")  # AUC first: the study's primary metric (Eq. 6's S)


@dataclass(frozen=True, slots=True)
class StudyGame:
    """One game: a design line (its budget the longest needed), an arm and a seed."""

    setting: Setting
    arm: Arm
    seed: int
    epsilon: tuple[float, float, int]  # the named schedule's start, end, decay steps
    gate: int

    @property
    def steps(self) -> int:
        return self.setting.steps

    @property
    def folder(self) -> str:
        return f"{self.setting.key}-{self.arm.value}"

    @property
    def stem(self) -> str:
        return f"seed{self.seed}"

    def policy_table(self) -> dict[str, Any]:
        s = self.setting
        condition = Condition(s.scenario, s.state_space, self.arm is not Arm.OFF, s.heuristics)
        start, end, decay = self.epsilon
        return {
            **condition.policy_table(s.variant.value),
            "transfer_gate": self.gate if self.arm is Arm.GATED else 0,
            "epsilon_start": start,
            "epsilon_end": end,
            "epsilon_decay_steps": decay,
        }

    def game(self) -> tuple[Any, dict[str, Any], int]:
        """The world, the learning team's ``[policy]`` keys and the team's seed."""
        s = self.setting
        rules = None if s.rules is None else s.rules.value
        config = scenario_config(
            s.scenario, self.seed, s.steps, s.scoring.value, s.agents, rules, s.corral.value
        )
        return config, self.policy_table(), self.seed

    def settings(self) -> dict[str, Any]:
        s = self.setting
        return {
            "kind": KIND,
            "scenario": s.scenario,
            "agents": s.agents,
            "scoring": s.scoring.value,
            "seed": self.seed,
            "steps": self.steps,
            "variant": s.variant.value,
            "arm": self.arm.value,
            "policy": self.policy_table(),
            # only when set: the games of studies from before the factor stay valid
            **({} if s.rules is None else {"rules": s.rules.value}),
            **({} if s.corral is Corral.SW else {"corral": s.corral.value}),
        }


def play_game(game: StudyGame, progress: Sink | None = None) -> dict[str, Any]:
    """Play one study game; its summary (the content of its seed<k>.json)."""
    return run_batch(GameBatch((game,)), progress)[0]


def games(design: Design) -> list[StudyGame]:
    """Every game the design needs; cells of one line share the games of its longest
    budget. Line by line in the design's order (the base point first), seed by seed
    within a line: an interrupted study has its first cells complete, at every seed,
    rather than every cell at a few seeds."""
    longest: dict[Setting, int] = {}
    for cell in design.cells():
        line = cell.setting.line
        longest[line] = max(longest.get(line, 0), cell.setting.steps)
    return [
        _game(design, dataclasses.replace(line, steps=steps), arm, seed)
        for line, steps in longest.items()
        for seed in range(design.seeds)
        for arm in design.arms
    ]


def _game(design: Design, setting: Setting, arm: Arm, seed: int) -> StudyGame:
    e = design.epsilons[setting.epsilon]
    return StudyGame(setting, arm, seed, (e.start, e.end, e.decay_steps), design.gate)


def _line_game(design: Design, cell: Cell, arm: Arm, seed: int) -> StudyGame:
    """The game a cell's (arm, seed) is read from (its line's longest budget)."""
    steps = max(c.setting.steps for c in design.cells() if c.setting.line == cell.setting.line)
    return _game(design, dataclasses.replace(cell.setting, steps=steps), arm, seed)


def run_study(
    design: Design,
    out: Path,
    executor: Executor = SERIAL,
    on_done: Callable[[StudyGame], None] | None = None,
    batch: int = 1,
) -> None:
    run_all(games(design), out, executor, on_done=on_done, batch=batch)


# --- statistics ------------------------------------------------------------------------


def cell_values(design: Design, out: Path, cell: Cell, arm: Arm) -> dict[str, list[float]]:
    """Per metric, one value per finished seed (in seed order), the curve cut to the
    cell's budget."""
    values: dict[str, list[float]] = {m: [] for m in (*METRICS, "seed")}
    for seed in range(design.seeds):
        game = _line_game(design, cell, arm, seed)
        if load_job(out, game) is None:
            continue
        metrics = curve_metrics(load_curve(out, game.folder, seed)[: cell.setting.steps])
        for m in METRICS:
            values[m].append(getattr(metrics, m))
        values["seed"].append(seed)
    return values


def _interval(values: list[float]) -> dict[str, Any]:
    ci = mean_ci(values)
    return {"mean": ci.mean, "low": ci.low, "high": ci.high, "n": ci.n}


def _compare(
    shared: list[float], alone: list[float], paired: tuple[list[float], list[float]]
) -> dict[str, Any] | None:
    """Sharing arm against no sharing: Welch (the study's test) and, over the seeds both
    arms finished, the paired t-test (same maps: a check, not corrected)."""
    if len(shared) < 2 or len(alone) < 2:
        return None
    diff = welch_diff_ci(shared, alone)
    test = welch_t(shared, alone)
    return {
        "p_paired": paired_t(*paired) if len(paired[0]) >= 2 else None,
        "diff": diff.mean,
        "low": diff.low,
        "high": diff.high,
        "t": test.t,
        "df": test.df,
        "p": test.p,
        "hedges_g": hedges_g(shared, alone),
    }


def _pairs(
    a: dict[str, list[float]], b: dict[str, list[float]], metric: str
) -> tuple[list[float], list[float]]:
    """The metric's values of the seeds both arms have, in seed order."""
    va = dict(zip(a["seed"], a[metric], strict=True))
    vb = dict(zip(b["seed"], b[metric], strict=True))
    both = sorted(set(va) & set(vb))
    return [va[s] for s in both], [vb[s] for s in both]


def aggregate(design: Design, out: Path) -> dict[str, Any]:
    """results.json: per cell and arm the intervals, per sharing arm the tests."""
    cells = []
    for cell in design.cells():
        per_arm = {arm: cell_values(design, out, cell, arm) for arm in design.arms}
        entry: dict[str, Any] = {
            "key": cell.key,
            "label": cell.label(),
            "factor": cell.factor,
            "steps": cell.setting.steps,
            "folders": {a.value: _line_game(design, cell, a, 0).folder for a in design.arms},
            "arms": {
                a.value: {
                    "seeds": v["seed"],
                    **{m: {**_interval(v[m]), "values": v[m]} for m in METRICS},
                }
                for a, v in per_arm.items()
            },
            "vs_off": {},
        }
        alone = per_arm[Arm.OFF]
        for arm in design.arms:
            if arm is not Arm.OFF:
                shared = per_arm[arm]
                entry["vs_off"][arm.value] = {
                    m: _compare(shared[m], alone[m], _pairs(shared, alone, m)) for m in METRICS
                }
        cells.append(entry)
    _holm(cells, design)
    return {"kind": KIND, "design": design.to_json(), "cells": cells}


def _holm(cells: list[dict[str, Any]], design: Design) -> None:
    """Holm's correction over the cells, one family per sharing arm and metric."""
    for arm in design.arms:
        if arm is Arm.OFF:
            continue
        for m in METRICS:
            tests = [c["vs_off"][arm.value][m] for c in cells]
            done = [t for t in tests if t is not None]
            for t, adjusted in zip(done, holm_adjust([t["p"] for t in done]), strict=True):
                t["p_holm"] = adjusted


def write_results(out: Path, results: dict[str, Any]) -> Path:
    path = out / RESULTS
    atomic_write(path, (json.dumps(results, indent=1) + "\n").encode())
    return path


def timing(design: Design, out: Path) -> dict[str, Any]:
    """Core-seconds of the finished games (kept out of results.json: it varies by run)."""
    seconds = []
    steps = 0
    for game in games(design):
        summary = load_job(out, game)
        if summary is not None:
            seconds.append(float(summary["seconds"]))
            steps += game.steps
    return {"games": len(seconds), "steps": steps, "seconds": sum(seconds)}
