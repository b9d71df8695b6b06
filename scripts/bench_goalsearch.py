"""CPU seconds of goal-search trials: [2] at sweep points, and the other methods.

Runs full trials (default 500 episodes, the runner's base seed 2024) of each case and
prints the median CPU time (the process's own: little affected by the load) over the
trial indices, with the load average. ``--code DIR`` imports ``herdteam`` from another
checkout (e.g. ``git worktree add /tmp/main main``) so the same command times the code
before a change; the step sums printed with each case must then agree (the same trials).

    .venv/bin/python scripts/bench_goalsearch.py [--cases ref2:0.3:10,ref2:0.3:50]
        [--trials 0,1] [--episodes 500] [--code DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--cases",
        default="ref2:0.3:10,ref2:0.3:50,ref2:0.1:10,ref2:0.3:0,proposed",
        help="comma-separated METHOD or ref2:D_TH:K",
    )
    ap.add_argument("--trials", default="0,1", help="comma-separated trial indices")
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--code", type=Path, default=ROOT, help="the checkout to import herdteam from")
    args = ap.parse_args()
    sys.path.insert(0, str(args.code.resolve()))
    import herdteam
    from herdteam.experiments.goalsearch.config import GoalSearchConfig
    from herdteam.experiments.goalsearch.methods import Method, run_method_trial

    print(
        f"code: {Path(herdteam.__file__).parent} | {platform.processor() or platform.machine()} | "
        f"cpu_count={os.cpu_count()} | python {platform.python_version()}"
    )
    trials = [int(t) for t in args.trials.split(",")]
    for case in args.cases.split(","):
        name, *point = case.split(":")
        cfg = GoalSearchConfig()
        if point:
            dth, k = float(point[0]), int(point[1])
            ref2 = dataclasses.replace(cfg.ref2, dist_threshold=dth, replay_steps=k)
            cfg = dataclasses.replace(cfg, ref2=ref2)
        cpu, total, loads = [], 0, []
        for t in trials:
            loads.append(os.getloadavg()[0])
            start = time.process_time()
            steps = run_method_trial(Method(name), cfg, args.episodes, 2024, t)
            cpu.append(time.process_time() - start)
            total += sum(map(sum, steps))
        print(
            f"{case:16s} CPU s per trial: median {statistics.median(cpu):6.2f} "
            f"(min {min(cpu):.2f}, max {max(cpu):.2f}, {len(cpu)} trials) | "
            f"steps {total} | load {min(loads):.1f}-{max(loads):.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
