"""Benchmark: whole-team decision time (``act``, six agents) of each rule-based opponent.

Plays each opponent on the 2008 contest map (configs/map2008.toml, massim2011 rules,
fog as configured) for ``--steps`` steps against ``--against`` from both corrals, times
every ``act`` call (wall clock and the thread's CPU time, the policy alone: the team view
update is not in it) and prints median / p99 / max per opponent, with the machine and its
load (on a loaded machine the wall-clock tail includes waiting for a core).
Target: p99 <= 5 ms.

    .venv/bin/python scripts/bench_opponents.py [--steps 700] [--seed 1] [--against baseline]
        [--policy formation --policy raider ...] [--doc]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

from _docs import replace_block  # noqa: E402
from _machine import machine  # noqa: E402

from fake_massim.tomlconfig import load_config  # noqa: E402
from herdteam.drivers.inprocess import play_inprocess  # noqa: E402
from herdteam.opponents.registry import OPPONENTS  # noqa: E402
from herdteam.policies import make_policy  # noqa: E402
from herdteam.policy import TeamPolicy  # noqa: E402
from herdteam.protocol.messages import Direction, Perception, SimStart  # noqa: E402
from herdteam.teamview import TeamView  # noqa: E402


class Timed:
    """A policy wrapper that records how long each ``act`` takes."""

    def __init__(self, inner: TeamPolicy) -> None:
        self.inner = inner
        self.name = inner.name
        self.seconds: list[float] = []
        self.cpu_seconds: list[float] = []

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self.inner.start(sim, agents, rng)

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        t, c = time.perf_counter(), time.thread_time()
        out = self.inner.act(view, perceptions)
        self.seconds.append(time.perf_counter() - t)
        self.cpu_seconds.append(time.thread_time() - c)
        return out

    def end(self, score: int | None) -> None:
        self.inner.end(score)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=700)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--against", default="baseline")
    ap.add_argument("--policy", action="append", help="opponent name (default: all)")
    ap.add_argument("--doc", action="store_true", help="write the figures to docs/opponents.md")
    args = ap.parse_args()
    cfg = load_config(ROOT / "configs" / "map2008.toml").with_changes(
        steps=args.steps, seed=args.seed
    )
    lines = [
        f"{cfg.name}, {args.steps} steps, against {args.against}, both corrals, "
        f"seed {args.seed}; {machine()}; load average before: {os.getloadavg()[0]:.2f}",
        "",
        "| team | act() calls | median | p99 | max | CPU median | CPU p99 |",
        "|---|---|---|---|---|---|---|",
    ]
    print(lines[0])
    for name in args.policy or list(OPPONENTS):
        timed = Timed(make_policy(name))
        play_inprocess(cfg, [timed, make_policy(args.against)], seeds=[args.seed, 1000])
        play_inprocess(cfg, [make_policy(args.against), timed], seeds=[1000, args.seed])
        ms = np.array(timed.seconds) * 1e3
        cpu = np.array(timed.cpu_seconds) * 1e3
        print(
            f"{name:10s} act() n={len(ms):5d}  median {np.median(ms):6.3f} ms  "
            f"p99 {np.percentile(ms, 99):6.3f} ms  max {ms.max():6.2f} ms  "
            f"(CPU time: median {np.median(cpu):6.3f} ms, p99 {np.percentile(cpu, 99):6.3f} ms)"
        )
        lines.append(
            f"| {name} | {len(ms)} | {np.median(ms):.2f} ms | {np.percentile(ms, 99):.2f} ms | "
            f"{ms.max():.2f} ms | {np.median(cpu):.2f} ms | {np.percentile(cpu, 99):.2f} ms |"
        )
    after = f"load average after: {os.getloadavg()[0]:.2f}"
    print(after)
    lines += ["", after + ". Wall clock unless marked CPU (the thread's CPU time).", ""]
    if args.doc:
        doc = ROOT / "docs" / "opponents.md"
        text = replace_block(doc.read_text(encoding="utf-8"), "bench", "\n".join(lines), str(doc))
        doc.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
