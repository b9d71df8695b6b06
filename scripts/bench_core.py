"""Steps per second of the simulator core on the scenario-2 map.

100x100 grid, 400 cows, 160 obstacles, one team of 6 agents doing random moves.

- ``World``: the 6 perceptions of every step built (with 10% distortion), as the in-process
  experiments do. Target: >= 2,000 steps/s on one core.
- ``WorldBatch``: G games of scenario 2 (each its own map, from map seeds 0..G-1) stepped
  at once, with the array observations of every step (``observe()``, the same 10%
  distortion); figures are game-steps per second, i.e. per game. G = 1 and G = 16 by default.

Prints medians over a few repeats, the machine and its load.

    .venv/bin/python scripts/bench_core.py [--steps 3000] [--batch-steps 1000] [--repeats 5]
        [--games 1,16] [--profile]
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

from fake_massim.batch import WorldBatch  # noqa: E402
from fake_massim.config import WorldConfig  # noqa: E402
from fake_massim.core import World, simulation_rng  # noqa: E402
from fake_massim.tomlconfig import load_config, parse_config  # noqa: E402
from herdteam.protocol.messages import ALL_DIRECTIONS  # noqa: E402
from herdteam.typedconfig import load_toml  # noqa: E402

SCENARIO2 = ROOT / "configs" / "scenario2.toml"


def run(steps: int, seed: int) -> tuple[float, float]:
    """One World: (steps per wall-clock second, steps per CPU second of this process)."""
    cfg = load_config(SCENARIO2).with_changes(steps=steps, seed=seed)
    world = World(cfg, simulation_rng(cfg))
    n = cfg.n_agents
    picks = np.random.default_rng(seed).integers(0, 9, size=(steps, n)).tolist()
    start, cpu = time.perf_counter(), time.process_time()
    for row in picks:
        world.perceptions(deadline=0)
        world.step([ALL_DIRECTIONS[i] for i in row])
    return steps / (time.perf_counter() - start), steps / (time.process_time() - cpu)


def scenario2(map_seed: int, steps: int, seed: int) -> WorldConfig:
    """Scenario 2 with the random map of ``map_seed`` and the dynamics of ``seed``."""
    doc = load_toml(SCENARIO2)
    doc["seed"] = map_seed
    return parse_config(doc, SCENARIO2.parent).with_changes(steps=steps, seed=seed)


def run_batch(games: int, steps: int, seed: int) -> tuple[float, float]:
    """G games at once: (game-steps per wall-clock second, per CPU second)."""
    configs = [scenario2(g, steps, seed * 1000 + g) for g in range(games)]
    batch = WorldBatch([(c, simulation_rng(c)) for c in configs])
    picks = np.random.default_rng(seed).integers(0, 9, size=(steps, games, batch.n_agents))
    start, cpu = time.perf_counter(), time.process_time()
    for acts in picks:
        batch.observe()
        batch.step(acts)
    done = steps * games
    return done / (time.perf_counter() - start), done / (time.process_time() - cpu)


def _median_rates(results: list[tuple[float, float]]) -> tuple[list[float], float, float]:
    walls = [wall for wall, _ in results]
    return walls, statistics.median(walls), statistics.median(cpu for _, cpu in results)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="steps of the World runs")
    ap.add_argument("--batch-steps", type=int, default=1000, help="steps of the batch runs")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--games", default="1,16", help="batch sizes G, comma-separated")
    ap.add_argument("--profile", action="store_true", help="cProfile one World run instead")
    args = ap.parse_args()
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(run, args.steps, 0)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
        return
    sizes = [int(g) for g in args.games.split(",") if g]
    print(
        f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
        f"cpu_count={os.cpu_count()} | python {platform.python_version()} | "
        f"numpy {np.__version__} | load average {os.getloadavg()[0]:.2f}"
    )
    run(200, 99)  # warm caches and imports
    rates, wall, cpu = _median_rates([run(args.steps, seed) for seed in range(args.repeats)])
    print(
        f"World, scenario2 (100x100, 400 cows, 6 agents, 6 perceptions/step), {args.steps} "
        f"steps x {args.repeats}: " + ", ".join(f"{r:.0f}" for r in rates)
    )
    print(
        f"median: {wall:.0f} steps/s wall-clock (target >= 2000); {cpu:.0f} steps per "
        f"CPU-second (differs from wall-clock when other processes share the cores; load "
        f"average {os.getloadavg()[0]:.2f})"
    )
    for g in sizes:
        run_batch(g, 20, 99)
        results = [run_batch(g, args.batch_steps, seed) for seed in range(args.repeats)]
        rates, wall, cpu = _median_rates(results)
        print(
            f"WorldBatch G={g}, scenario2 maps 0..{g - 1}, observe() + step(), "
            f"{args.batch_steps} steps x {args.repeats}: " + ", ".join(f"{r:.0f}" for r in rates)
        )
        print(
            f"median: {wall:.0f} game-steps/s wall-clock ({wall / g:.0f} batch steps/s); "
            f"{cpu:.0f} game-steps per CPU-second (load average {os.getloadavg()[0]:.2f})"
        )


if __name__ == "__main__":
    main()
