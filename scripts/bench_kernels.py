"""Benchmark: the compiled kernels of the ``fast`` extra against their numpy paths, in turn
in one process (on a shared machine whose speed drifts from minute to minute, a ratio
taken in alternation is the figure that holds; separate runs are not comparable).

Each workload runs ``--rounds`` times with the kernels on and as often with the numpy path
(``herdteam.kernels``' attributes set to None, as ``HERDTEAM_NUMBA=0`` leaves them), one
after the other, and reports the median CPU time of each and their ratio:

- ``paper``: ``learning-paper``'s ``act`` (the paper's team, scenario 2, in process),
  median per team step;
- ``contest``: the contest team ``learning`` against the baseline on ``contest100`` and
  on the 2008 map, median per team step;
- ``batch``: a batch of 16 games of scenario 2 (the experiments' ``--batch``), CPU per
  game-step;
- ``table3``: Table 3 + Fig. 14's ten conditions at ``--steps`` steps in batches of 10,
  estimated for 10 seeds of 50,000 steps on 2 cores, as ``bench_game.py --table3``.

The games are the same with and without the kernels (tests/test_kernels.py), so only the
time differs. ``--kernels`` picks the kernels switched off for the numpy side (default:
all of them).

    .venv/bin/python scripts/bench_kernels.py [--workload paper,contest,batch,table3]
        [--rounds 2] [--steps 2000] [--kernels contest_moves,map_moves,...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from _machine import machine  # noqa: E402

from fake_massim.configs import resolve  # noqa: E402
from fake_massim.tomlconfig import load_config, parse_config  # noqa: E402
from herdteam import kernels  # noqa: E402
from herdteam.drivers.inprocess import play_inprocess  # noqa: E402
from herdteam.experiments.herding import (  # noqa: E402
    FIG14,
    TABLE3,
    VARIANTS,
    GameBatch,
    Job,
    run_batch,
)
from herdteam.learning.config import LearningConfig  # noqa: E402
from herdteam.learning.team import LearningTeamPolicy  # noqa: E402
from herdteam.policies import make_policy  # noqa: E402
from herdteam.typedconfig import load_toml  # noqa: E402

#: every kernel (the first ones those of 2026-12-25; the last two older)
KERNELS = ("contest_moves", "map_moves", "cluster_labels", "atan2", "team_herds", "classify",
           "select", "fold_maps", "push_gains", "layered_bfs")  # fmt: skip


@contextmanager
def numpy_path(names: tuple[str, ...]) -> Iterator[None]:
    saved = {n: getattr(kernels, n) for n in names}
    try:
        for n in names:
            setattr(kernels, n, None)
        yield
    finally:
        for n, fn in saved.items():
            setattr(kernels, n, fn)


def _timed_act(policy: LearningTeamPolicy, out: list[float]) -> None:
    act = policy.act

    def timed(view, perceptions):  # type: ignore[no-untyped-def]
        t = time.thread_time()
        moves = act(view, perceptions)
        out.append(time.thread_time() - t)
        return moves

    policy.act = timed  # type: ignore[method-assign]


def paper(steps: int) -> float:
    """Median ms of the paper team's act (scenario 2)."""
    cfg = replace(load_config(ROOT / "configs" / "scenario2.toml"), steps=steps)
    options = {**VARIANTS["paper"], "total_cows": len(cfg.cows)}
    pol = LearningTeamPolicy(LearningConfig.from_mapping(options), cfg.weights)
    times: list[float] = []
    _timed_act(pol, times)
    play_inprocess(cfg, [pol], seeds=[1])
    return statistics.median(times[1:]) * 1e3


def contest(name: str, steps: int) -> float:
    """Median ms of the contest team's act against the baseline, both sides, seed 1."""
    path = resolve(name)
    times: list[float] = []
    for side in (0, 1):
        data = load_toml(path)
        data.update(seed=1, steps=steps, simulations=1)
        cfg = parse_config(data, path.parent, include_optional=True)
        ours = make_policy("learning")
        assert isinstance(ours, LearningTeamPolicy)
        _timed_act(ours, times)
        teams = [ours, make_policy("baseline")]
        play_inprocess(cfg, teams[::-1] if side else teams, seeds=[1, 1])
    return statistics.median(times) * 1e3


def batch(steps: int) -> float:
    """CPU ms per game-step of 16 scenario-2 games as one batch."""
    cond = TABLE3[2]  # scenario 2, state space 2, transfer
    jobs = [Job(cond, seed, steps, variant="paper") for seed in range(16)]
    c = time.process_time()
    run_batch(GameBatch(tuple(jobs)))
    return (time.process_time() - c) / (16 * steps) * 1e3


def table3(steps: int) -> float:
    """Estimated minutes of Table 3 + Fig. 14 at 10 seeds (50,000 steps) on 2 cores."""
    total = 0.0
    for cond in (*TABLE3, *FIG14):
        jobs = [Job(cond, seed, steps, variant="paper") for seed in range(10)]
        c = time.process_time()
        run_batch(GameBatch(tuple(jobs)))
        total += (time.process_time() - c) / steps * 50_000  # 10 games of 50,000 steps
    return total / 2 / 60


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workload", default="paper,contest,batch,table3")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=2000, help="steps of the paper workloads")
    ap.add_argument("--kernels", default=",".join(KERNELS))
    args = ap.parse_args()
    names = tuple(k for k in args.kernels.split(",") if k)
    unknown = [k for k in names if k not in KERNELS]
    if unknown or kernels.layered_bfs is None:
        raise SystemExit(f"bench_kernels: unknown kernels {unknown}" if unknown else
                         "bench_kernels: the kernels are off (no numba, or HERDTEAM_NUMBA=0)")
    workloads: dict[str, tuple[str, Callable[[], float]]] = {
        "paper": ("ms a team step", lambda: paper(args.steps)),
        "contest": ("ms a team step (contest100)", lambda: contest("contest100", 700)),
        "contest2008": ("ms a team step (2008 map)", lambda: contest("map2008", 700)),
        "batch": ("ms CPU a game-step, 16 games", lambda: batch(args.steps // 2)),
        "table3": ("min estimated on 2 cores", lambda: table3(args.steps)),
    }
    chosen = [w for w in args.workload.split(",") if w]
    if "contest" in chosen:
        chosen.insert(chosen.index("contest") + 1, "contest2008")
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}; numpy side "
          f"without: {', '.join(names)}")
    print("| workload | unit | kernels | numpy path | ratio |\n|---|---|---|---|---|")
    for w in chosen:
        if w not in workloads:
            raise SystemExit(f"bench_kernels: unknown workload {w!r} (of {', '.join(workloads)})")
        unit, run = workloads[w]
        fast: list[float] = []
        slow: list[float] = []
        for _ in range(args.rounds):
            fast.append(run())
            with numpy_path(names):
                slow.append(run())
        f, s = statistics.median(fast), statistics.median(slow)
        print(f"| {w} | {unit} | {f:.3f} | {s:.3f} | {s / f:.2f}x |", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
