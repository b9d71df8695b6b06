"""Benchmark: whole-team decision time of LearningTeamPolicy.act and its Q store's update.

Runs scenario 2 (configs/scenario2.toml: 100x100, 400 cows, 160 obstacles) in process for
``--steps`` steps and reports median / p99 of act() for all six agents (wall clock, and
the thread's CPU time, which other load on the machine distorts far less), of the Q
store's learning step with its Eq. 5 merge of the touched cells, and of a full
``merge_count_weighted`` over all six behaviours of six agents for comparison.
``--variant`` picks the learning settings: ``tuned`` (the package defaults) or ``paper``
(the experiments' paper variant: team credit, no shaping, gamma 0.9); ``--paper`` is kept
as a short form of ``--variant paper``.
Usage: .venv/bin/python scripts/bench_policy.py [--steps 3000] [--variant paper] [--config PATH]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from _machine import machine  # noqa: E402

from fake_massim.tomlconfig import load_config  # noqa: E402
from herdteam.drivers.inprocess import play_inprocess  # noqa: E402
from herdteam.experiments.herding import VARIANTS  # noqa: E402
from herdteam.learning.config import LearningConfig  # noqa: E402
from herdteam.learning.qstore import QStore  # noqa: E402
from herdteam.learning.team import LearningTeamPolicy  # noqa: E402
from herdteam.learning.transfer import merge_count_weighted  # noqa: E402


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
    ap.add_argument("--variant", choices=sorted(VARIANTS), default="tuned")
    ap.add_argument("--paper", action="store_true", help="same as --variant paper")
    args = ap.parse_args()
    variant = "paper" if args.paper else args.variant
    cfg = replace(load_config(args.config), steps=args.steps)
    options = {**VARIANTS[variant], "d": args.d, "a": args.a}
    if variant == "paper":
        options["total_cows"] = len(cfg.cows)  # as the experiment runner sets it
    pol = LearningTeamPolicy(LearningConfig.from_mapping(options), cfg.weights)
    walls: list[float] = []
    cpus: list[float] = []
    act = pol.act

    def timed_act(view, perceptions):  # type: ignore[no-untyped-def]
        t, c = time.perf_counter(), time.thread_time()
        out = act(view, perceptions)
        cpus.append(time.thread_time() - c)
        walls.append(time.perf_counter() - t)
        return out

    pol.act = timed_act  # type: ignore[method-assign]
    merges: list[float] = []
    orig_learn = QStore.learn

    def timed_learn(self: QStore, *a, **k):  # type: ignore[no-untyped-def]
        t = time.perf_counter()
        out = orig_learn(self, *a, **k)
        merges.append(time.perf_counter() - t)
        return out

    QStore.learn = timed_learn  # type: ignore[method-assign]
    load_before = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    result = play_inprocess(cfg, [pol], seeds=[1])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    QStore.learn = orig_learn  # type: ignore[method-assign]
    q, m = pol.tables()
    full: list[float] = []
    for _ in range(20):
        t = time.perf_counter()
        merge_count_weighted(q, m)
        full.append(time.perf_counter() - t)
    assert pol.team is not None
    size = pol.team.settings.space.size
    print(f"machine: {machine()}")
    print(
        f"{cfg.name}, variant {variant}: {args.steps} steps in {wall:.1f} s wall, "
        f"{cpu:.1f} s CPU (simulator included), herded {result.final_herded:.1%}, "
        f"state space {size}; load average {load_before:.2f} before, "
        f"{os.getloadavg()[0]:.2f} after"
    )
    print(_stats("team act() (6 agents)", walls))
    print(_stats("team act() CPU time", cpus))
    print(_stats("Q store learn + Eq. 5 merge", merges))
    print(_stats("Eq. 5 full merge (reference)", full))


if __name__ == "__main__":
    main()
