"""Golden goal-search trials: the steps of short fixed-seed trials and a hash of the tables.

Each case runs one trial of a method (a few episodes, a fixed base seed and trial index)
and records every (agent, episode) step count, which is all a results JSON holds apart
from timing, and a SHA-256 of the team's final Q-tables (every float's exact repr), so a
difference that has not yet changed a step count is seen too.
``tests/data/goalsearch_golden.json`` holds the traces re-recorded once after the
machine-independent arithmetic of issue 20 (docs/determinism.md: fixed-point state
bins, Cephes atan2 and sincos; before, the code before the speed work on [2], issue 13,
item 4); ``tests/test_goalsearch_golden.py`` replays them, so a faster
method must make the same decisions and learn the same values bit for bit. When a method
is meant to decide differently, re-record from the tree that does::

    .venv/bin/python -m tests.goalsearch_trace --write
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from herdteam.experiments.goalsearch.config import (
    EpisodeMode,
    GoalSearchConfig,
    ReplayStart,
)
from herdteam.experiments.goalsearch.env import GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.methods import Method, make_team, trial_seed
from herdteam.experiments.goalsearch.trial import run_trial

GOLDEN = Path(__file__).parent / "data" / "goalsearch_golden.json"
SEED = 2024


@dataclass(frozen=True)
class Case:
    name: str
    method: Method
    episodes: int
    trial: int = 0
    ref2: dict[str, Any] = field(default_factory=dict)  # Ref2Config fields changed
    env: dict[str, Any] = field(default_factory=dict)  # EnvConfig fields changed

    def config(self) -> GoalSearchConfig:
        base = GoalSearchConfig()
        return dataclasses.replace(
            base,
            env=dataclasses.replace(base.env, **self.env),
            ref2=dataclasses.replace(base.ref2, **self.ref2),
        )


def _ref2_grid() -> list[Case]:
    return [
        Case(
            f"ref2-dth{dth}-k{k}",
            Method.REF2,
            6 if k < 50 else 3,
            trial=k,
            ref2={"dist_threshold": dth, "replay_steps": k},
        )
        for dth in (0.1, 0.3, 1.5)
        for k in (0, 10, 50)
    ]


CASES: list[Case] = [
    *(Case(m.value, m, 10, trial=1) for m in Method),
    *_ref2_grid(),
    Case("ref2-random-start", Method.REF2, 5, ref2={"replay_start": ReplayStart.RANDOM}),
    Case(
        "ref2-share-min3-w0.5",
        Method.REF2,
        5,
        ref2={"share_min_count": 3, "share_weight": 0.5, "outcome_sample_prob": 0.6},
    ),
    Case(
        "ref2-depth1-restart",
        Method.REF2,
        5,
        ref2={"rollout_depth": 1},
        env={"episode_mode": EpisodeMode.RESTART},
    ),
    Case("ref2-no-noise", Method.REF2, 5, env={"noise_sigma": 0.0, "slip_prob": 0.0}),
    Case("proposed-restart", Method.PROPOSED, 10, env={"episode_mode": EpisodeMode.RESTART}),
]


def table_hash(q: Any) -> str:
    return hashlib.sha256(json.dumps(q).encode()).hexdigest()


def trace(case: Case) -> dict[str, Any]:
    cfg = case.config()
    rs = RandomStream(np.random.default_rng(trial_seed(SEED, case.trial)))
    env = GoalSearchEnv(cfg.env)
    team = make_team(case.method, env, cfg, rs)
    steps = run_trial(env, team, cfg.learning, case.episodes, rs)
    return {"name": case.name, "steps": steps, "q": table_hash(team.q)}  # type: ignore[attr-defined]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help=f"write {GOLDEN}")
    args = p.parse_args()
    traces = []
    for case in CASES:
        t0 = time.process_time()
        traces.append(trace(case))
        print(f"{case.name}: {time.process_time() - t0:.2f} CPU s", flush=True)
    if args.write:
        GOLDEN.write_text(json.dumps({"seed": SEED, "traces": traces}, indent=0) + "\n")


if __name__ == "__main__":
    main()
