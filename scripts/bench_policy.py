"""Benchmark: whole-team decision time of LearningTeamPolicy.act and the Eq. 5 merge.

Runs scenario 2 (configs/scenario2.toml: 100x100, 400 cows, 160 obstacles) in process for
``--steps`` steps and reports median / p99 of act() for all six agents, of the incremental
Eq. 5 merge per step, and of a full ``merge_count_weighted`` over all six behaviours for
comparison. Usage: .venv/bin/python scripts/bench_policy.py [--steps 3000] [--config PATH] [--paper]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from fake_massim.tomlconfig import load_config
from herdteam.drivers.inprocess import play_inprocess
from herdteam.learning.config import CreditKind, LearningConfig
from herdteam.learning.coordinator import ConflictManager
from herdteam.learning.team import LearningTeamPolicy

ROOT = Path(__file__).resolve().parents[1]


def _stats(name: str, seconds: list[float]) -> str:
    ms = np.array(seconds) * 1e3
    return (
        f"{name:28s} n={len(ms):6d} median {np.median(ms):7.3f} ms  "
        f"p99 {np.percentile(ms, 99):7.3f} ms  max {ms.max():7.2f} ms"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "scenario2.toml")
    ap.add_argument("--d", type=int, default=20)
    ap.add_argument("--a", type=int, default=10)
    ap.add_argument(
        "--paper",
        action="store_true",
        help="the paper's reward (team credit, no shaping, gamma 0.9) instead of the defaults",
    )
    args = ap.parse_args()
    cfg = replace(load_config(args.config), steps=args.steps)
    learning = LearningConfig(d=args.d, a=args.a)
    if args.paper:
        learning = replace(learning, credit=CreditKind.TEAM, shaping=False, gamma=0.9)
    pol = LearningTeamPolicy(learning)
    pol.record_timing = True
    merges: list[float] = []
    t0 = time.perf_counter()
    orig_merge = ConflictManager.merge

    def timed_merge(self: ConflictManager):  # type: ignore[no-untyped-def]
        t = time.perf_counter()
        out = orig_merge(self)
        merges.append(time.perf_counter() - t)
        return out

    ConflictManager.merge = timed_merge  # type: ignore[method-assign]
    result = play_inprocess(cfg, [pol], seeds=[1])
    wall = time.perf_counter() - t0
    ConflictManager.merge = orig_merge  # type: ignore[method-assign]
    assert pol.transfer_unit is not None
    cm = pol.transfer_unit.conflict_manager
    full: list[float] = []
    for _ in range(20):
        t = time.perf_counter()
        cm.full_merge()
        full.append(time.perf_counter() - t)
    print(
        f"{cfg.name}: {args.steps} steps in {wall:.1f} s wall (simulator included), "
        f"herded {result.final_herded:.1%}, state space {pol.settings.space.size}"
    )
    print(_stats("team act() (6 agents)", pol.decision_seconds))
    print(_stats("Eq. 5 incremental merge", merges))
    print(_stats("Eq. 5 full merge (reference)", full))


if __name__ == "__main__":
    main()
