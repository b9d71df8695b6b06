"""Benchmark: the contest team's whole decision (six agents, the team layer, the coordinator).

Plays ``learning`` (the contest mode, its default options: shipped tables where the
registry loads them) against ``--against`` in process for ``--steps`` steps per game on
``--config`` (default the 2008 map), seeds 1..``--seeds``, from both corrals, and reports
median, p99 and max of one ``act()`` call (the team's decision for all its agents) as the
thread's CPU time and as wall-clock time, with the load average before and after.

    .venv/bin/python scripts/bench_contest.py [--seeds 2] [--steps 700]
        [--config configs/map2008.toml] [--against baseline] [--qtables FILE]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

from _machine import machine  # noqa: E402

from fake_massim.configs import resolve  # noqa: E402
from fake_massim.tomlconfig import parse_config  # noqa: E402
from herdteam import kernels  # noqa: E402
from herdteam.drivers.inprocess import play_inprocess  # noqa: E402
from herdteam.errors import ConfigError  # noqa: E402
from herdteam.policies import make_policy  # noqa: E402
from herdteam.policy import TeamPolicy  # noqa: E402
from herdteam.protocol.messages import Direction, Perception  # noqa: E402
from herdteam.teamview import TeamView  # noqa: E402
from herdteam.typedconfig import load_toml  # noqa: E402


class Timed:
    """Wraps a policy's ``act`` with a CPU and a wall clock."""

    def __init__(self, policy: TeamPolicy) -> None:
        self.policy = policy
        self.cpu: list[float] = []
        self.wall: list[float] = []
        self._act = policy.act
        policy.act = self.act  # type: ignore[method-assign]

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        c, w = time.thread_time(), time.perf_counter()
        out: dict[str, Direction] = self._act(view, perceptions)
        self.cpu.append(time.thread_time() - c)
        self.wall.append(time.perf_counter() - w)
        return out


def _row(name: str, seconds: list[float]) -> str:
    ms = np.array(seconds) * 1e3
    return (
        f"| {name} | {len(ms)} | {np.median(ms):.2f} ms | {np.percentile(ms, 99):.2f} ms | "
        f"{ms.max():.1f} ms |"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=700)
    ap.add_argument(
        "--config", default="map2008", help="a bundled name (map2008, contest100, ...) or a TOML"
    )
    ap.add_argument("--against", default="baseline")
    ap.add_argument("--qtables", type=Path, default=None, help="tables to play (not saved)")
    args = ap.parse_args()
    try:
        args.config = resolve(args.config)
    except ConfigError as exc:
        raise SystemExit(f"bench_contest: {exc}") from None
    load_before = os.getloadavg()
    cpu: list[float] = []
    wall: list[float] = []
    for seed in range(1, args.seeds + 1):
        for side in (0, 1):
            data = load_toml(args.config)
            data.update(seed=seed, steps=args.steps, simulations=1)
            cfg = parse_config(data, args.config.parent, include_optional=True)
            opts = {} if args.qtables is None else {"qtables": args.qtables, "save_qtables": False}
            ours = Timed(make_policy("learning", opts))
            teams = [ours.policy, make_policy(args.against)]
            if side:
                teams.reverse()
            play_inprocess(cfg, teams, seeds=[seed, seed])
            cpu += ours.cpu[1:]  # the first call builds the simulation's fields
            wall += ours.wall[1:]
    print("| clock | decisions | median | p99 | max |\n|---|---|---|---|---|")
    print(_row("CPU (thread)", cpu))
    print(_row("wall", wall))
    print(
        f"\n{args.seeds} seed(s) x 2 sides x {args.steps} steps on {args.config.name} against "
        f"{args.against}; load average {load_before[0]:.2f} before, "
        f"{os.getloadavg()[0]:.2f} after; {machine()}; compiled kernels "
        f"{'on' if kernels.layered_bfs is not None else 'off'} (herdteam/kernels.py)."
    )


if __name__ == "__main__":
    main()
