"""Steps per second of the PettingZoo environment (herdteam.env) on the 2008 map.

Six learning agents (the map's first team) act at random (the actions drawn beforehand, so
only the env is timed); the other side is absent, the random policy or the rule-based
baseline, played through the team core as in every in-process game. One env step is one
step of the simulation: six observations built, the opponent's decision, the world's
step, rewards. Prints the median over a few episodes of wall-clock and CPU time (the
process's own: load does not distort it) and the load. Target: >= 1,000 env steps/s with
six agents on one core (with the random opponent).

    .venv/bin/python scripts/bench_env.py [--steps 700] [--repeats 5] [--opponents none,random]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from herdteam.env import parallel_env  # noqa: E402


def run(opponent: str | None, steps: int, seed: int) -> tuple[float, float]:
    """(env steps per wall-clock second, per CPU second of this process)."""
    env = parallel_env("map2008", opponent=opponent, steps=steps)
    env.reset(seed=seed)
    agents = list(env.agents)
    picks = np.random.default_rng(seed).integers(0, 9, size=(steps, len(agents))).tolist()
    actions = [dict(zip(agents, row, strict=True)) for row in picks]
    start, cpu = time.perf_counter(), time.process_time()
    for act in actions:
        env.step(act)
    assert not env.agents  # the episode ended after exactly `steps` steps
    return steps / (time.perf_counter() - start), steps / (time.process_time() - cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=700, help="steps per episode (the contest's)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--opponents", default="none,random,baseline")
    args = ap.parse_args()
    print(
        f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
        f"cpu_count={os.cpu_count()} | python {platform.python_version()} | "
        f"numpy {np.__version__}"
    )
    run(None, 50, 99)  # warm caches and imports
    for name in args.opponents.split(","):
        opponent = None if name == "none" else name
        load = os.getloadavg()[0]
        results = [run(opponent, args.steps, seed) for seed in range(args.repeats)]
        wall = [w for w, _ in results]
        cpu = [c for _, c in results]
        print(
            f"opponent {name:<9} {args.steps} steps x {args.repeats}: median "
            f"{statistics.median(wall):.0f} env steps/s wall-clock "
            f"({min(wall):.0f}-{max(wall):.0f}), {statistics.median(cpu):.0f} per CPU-second "
            f"(target >= 1000; load average {load:.2f} before, {os.getloadavg()[0]:.2f} after)"
        )


if __name__ == "__main__":
    main()
