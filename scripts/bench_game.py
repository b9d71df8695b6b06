"""Benchmark: the in-process experiment runner, one game at a time, on one core.

Plays ``herdteam experiment herding`` jobs (``herding.run_job``: the same learning team,
world and success curve as the experiments) and reports wall and CPU time per game and per
step. Two uses:

- one game (default: scenario 2, state space 2, transfer, 50,000 steps, the paper
  variant): the "a 50,000-step game in <= 30 s" target;
- ``--batch G``: G seeds of that game at once in one process (``herding.run_batch``, the
  runner of ``--batch`` in the experiments), CPU seconds per game (the "<= 5 s of CPU per
  game in a batch of 16" target);
- ``--table3 STEPS``: a STEPS-step game of each of Table 3's eight conditions and Fig. 14's
  two, timed one after the other, and the estimate of the whole table at ``--seeds``
  seeds on ``--cores`` cores (per-step CPU cost of each condition x 50,000 steps x seeds,
  spread over the cores). Early steps explore more than late ones, so the estimate is
  from the measured steps only; run the one-game mode to see a whole game.

Usage: .venv/bin/python scripts/bench_game.py [--steps 50000] [--scenario 2] [--variant paper]
       .venv/bin/python scripts/bench_game.py --batch 16 [--steps 50000]
       .venv/bin/python scripts/bench_game.py --table3 5000 [--seeds 10] [--cores 2] [--batch G]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from _machine import machine  # noqa: E402

from herdteam.experiments.herding import (  # noqa: E402
    FIG14,
    TABLE3,
    VARIANTS,
    Condition,
    GameBatch,
    Job,
    run_batch,
    run_job,
)

TABLE_STEPS = 50_000


def _game(job: Job) -> tuple[float, float, float]:
    """(wall s, CPU s, share herded) of one job."""
    t, c = time.perf_counter(), time.process_time()
    summary = run_job(job)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return wall, cpu, float(summary["metrics"]["final"])


def _batch(jobs: list[Job]) -> tuple[float, float, list[float]]:
    """(wall s, CPU s, shares herded) of ``jobs`` played as one batch."""
    t, c = time.perf_counter(), time.process_time()
    summaries = run_batch(GameBatch(tuple(jobs)))
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return wall, cpu, [float(s["metrics"]["final"]) for s in summaries]


def _play(cond: Condition, steps: int, args: argparse.Namespace) -> tuple[float, float]:
    """(wall s, CPU s) per game of ``cond``: one game, or ``--batch`` seeds at once."""
    if args.batch == 1:
        wall, cpu, _ = _game(Job(cond, args.seed, steps, variant=args.variant))
        return wall, cpu
    jobs = [Job(cond, args.seed + k, steps, variant=args.variant) for k in range(args.batch)]
    wall, cpu, _ = _batch(jobs)
    return wall / args.batch, cpu / args.batch


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=TABLE_STEPS)
    ap.add_argument("--scenario", type=int, default=2, choices=(1, 2, 3))
    ap.add_argument("--state-space", type=int, default=2, choices=(1, 2))
    ap.add_argument("--no-transfer", action="store_true")
    ap.add_argument("--variant", choices=sorted(VARIANTS), default="paper")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--table3", type=int, metavar="STEPS", help="estimate Table 3 (see above)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--batch", type=int, default=1, metavar="G", help="games at once (seeds)")
    args = ap.parse_args()
    if args.batch < 1:
        ap.error(f"--batch {args.batch}: at least 1")
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    if args.table3 is None and args.batch > 1:
        cond = Condition(args.scenario, args.state_space, not args.no_transfer)
        seeds = range(args.seed, args.seed + args.batch)
        jobs = [Job(cond, seed, args.steps, variant=args.variant) for seed in seeds]
        wall, cpu, finals = _batch(jobs)
        g = args.batch
        print(
            f"{cond.key}, variant {args.variant}, a batch of {g}: {args.steps} steps in "
            f"{wall:.1f} s wall, {cpu:.1f} s CPU: {cpu / g:.2f} s CPU a game "
            f"({cpu / g / args.steps * 1e3:.3f} ms a game-step); mean final success "
            f"{sum(finals) / g:.1f} %; load average {os.getloadavg()[0]:.2f}"
        )
        return
    if args.table3 is None:
        cond = Condition(args.scenario, args.state_space, not args.no_transfer)
        job = Job(cond, args.seed, args.steps, variant=args.variant)
        wall, cpu, final = _game(job)
        print(
            f"{cond.key}, variant {args.variant}: {args.steps} steps in {wall:.1f} s wall, "
            f"{cpu:.1f} s CPU ({cpu / args.steps * 1e3:.3f} ms CPU a step, "
            f"{args.steps / wall:.0f} steps/s); final success {final:.1f} %; "
            f"load average {os.getloadavg()[0]:.2f}"
        )
        return
    total_cpu = 0.0
    for cond in (*TABLE3, *FIG14):
        wall, cpu = _play(cond, args.table3, args)
        per_game = cpu / args.table3 * TABLE_STEPS
        total_cpu += per_game * args.seeds
        print(
            f"{cond.key:28s} {args.table3} steps: {wall:6.1f} s wall, {cpu:6.1f} s CPU a game, "
            f"{cpu / args.table3 * 1e3:.3f} ms CPU a step -> {per_game:5.0f} s a "
            f"{TABLE_STEPS}-step game"
        )
    print(
        f"Table 3 + Fig. 14 at {args.seeds} seeds ({10 * args.seeds} games of {TABLE_STEPS} "
        f"steps, batches of {args.batch}): {total_cpu:.0f} core-seconds, about "
        f"{total_cpu / args.cores / 60:.0f} min on {args.cores} cores; "
        f"load average {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
