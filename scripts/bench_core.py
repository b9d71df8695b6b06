"""Steps per second of the simulator core on the scenario-2 map.

100x100 grid, 400 cows, 160 obstacles, one team of 6 agents doing random moves, and the 6
perceptions of every step built (with 10% distortion), as the in-process experiments do.
Prints the median over a few repeats and the machine. Target: >= 2,000 steps/s on one core.

    .venv/bin/python scripts/bench_core.py [--steps 3000] [--repeats 5] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import platform
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fake_massim.core import World, simulation_rng  # noqa: E402
from fake_massim.tomlconfig import load_config  # noqa: E402
from herdteam.protocol.messages import ALL_DIRECTIONS  # noqa: E402


def run(steps: int, seed: int) -> tuple[float, float]:
    """(steps per wall-clock second, steps per CPU second of this process)."""
    cfg = load_config(ROOT / "configs" / "scenario2.toml").with_changes(steps=steps, seed=seed)
    world = World(cfg, simulation_rng(cfg))
    n = cfg.n_agents
    picks = np.random.default_rng(seed).integers(0, 9, size=(steps, n)).tolist()
    start, cpu = time.perf_counter(), time.process_time()
    for row in picks:
        world.perceptions(deadline=0)
        world.step([ALL_DIRECTIONS[i] for i in row])
    return steps / (time.perf_counter() - start), steps / (time.process_time() - cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="cProfile one run instead")
    args = ap.parse_args()
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(run, args.steps, 0)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
        return
    run(200, 99)  # warm caches and imports
    results = [run(args.steps, seed) for seed in range(args.repeats)]
    rates = [wall for wall, _ in results]
    cpu_rates = [cpu for _, cpu in results]
    print(
        f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
        f"cpu_count={os.cpu_count()} | python {platform.python_version()} | "
        f"numpy {np.__version__}"
    )
    print(
        f"scenario2 (100x100, 400 cows, 6 agents, 6 perceptions/step), {args.steps} steps "
        f"x {args.repeats}: " + ", ".join(f"{r:.0f}" for r in rates)
    )
    print(
        f"median: {statistics.median(rates):.0f} steps/s wall-clock (target >= 2000); "
        f"{statistics.median(cpu_rates):.0f} steps per CPU-second "
        f"(differs from wall-clock when other processes share the cores; load average "
        f"{os.getloadavg()[0]:.2f})"
    )


if __name__ == "__main__":
    main()
