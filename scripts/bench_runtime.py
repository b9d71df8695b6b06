"""Benchmark: the team runtime's own time per step, and `herdteam match` steps per second.

(a) Decision overhead on scenario 2 (configs/scenario2.toml: 100x100, 400 cows, one team
of six). fake_massim serves it from its own process; this process runs one TeamRunner
(six agent links, the coordinator-level policy call) per policy. Per step the runtime's
overhead is the time from the step's last perception arriving (bytes read) to the last
action written, minus the policy's own ``act``: decoding that perception, queue hops,
gathering, TeamView.update, the thread hand-off and sending. Target: p99 <= 5 ms.
The policy's share is reported next to it.

(b) ``herdteam match`` (play_match: the fake server and both teams in one process, over
loopback TCP) on the 2008 map, steps per second, for random/random and learning/baseline.

    .venv/bin/python scripts/bench_runtime.py [--steps 400] [--match-steps 300] [--repeats 3]
        [--policies random,baseline,learning] [--matches random/random,learning/baseline]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402

from fake_massim.launch import server_result, spawn_server  # noqa: E402
from fake_massim.tomlconfig import load_config  # noqa: E402
from herdteam.cli.play import MatchRequest, play_match  # noqa: E402
from herdteam.errors import ConfigError  # noqa: E402
from herdteam.policies import make_policy  # noqa: E402
from herdteam.runtime.connection import LinkOptions  # noqa: E402
from herdteam.runtime.team import TeamRunner, TeamStats  # noqa: E402

SCENARIO2 = ROOT / "configs" / "scenario2.toml"
HOST = "127.0.0.1"  # loopback only


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


@dataclass(slots=True)
class RuntimeFigures:
    policy: str
    steps: int
    overhead: list[float]
    overhead_cpu: list[float]
    view: list[float]
    policy_s: list[float]
    gather: list[float]
    fallbacks: int
    missed: int

    def line(self) -> str:
        ms = 1000.0
        o, v, p = self.overhead, self.view, self.policy_s
        share = sum(p) / (sum(p) + sum(o)) if p and o else 0.0
        return (
            f"  {self.policy:<9} overhead median {statistics.median(o) * ms:.2f} ms, "
            f"p99 {pct(o, 0.99) * ms:.2f} ms (of which TeamView.update median "
            f"{statistics.median(v) * ms:.2f} ms; CPU time: median "
            f"{statistics.median(self.overhead_cpu) * ms:.2f} ms, p99 "
            f"{pct(self.overhead_cpu, 0.99) * ms:.2f} ms); "
            f"policy median {statistics.median(p) * ms:.2f} ms, p99 {pct(p, 0.99) * ms:.2f} ms"
            f" = {100 * share:.0f}% of the decision time; "
            f"gather span median {statistics.median(self.gather) * ms:.2f} ms; "
            f"{self.steps} steps, {self.fallbacks} fallbacks, {self.missed} missed"
        )


def _start_server(config: Path, steps: int) -> tuple[subprocess.Popen[str], int]:
    return spawn_server(config, "--steps", str(steps), "--json", "--start-wait", "60", cwd=ROOT)


def runtime_once(policy_name: str, steps: int) -> RuntimeFigures:
    config = load_config(SCENARIO2)
    accounts = [(a.username, a.password) for a in config.teams[0].accounts]
    policy = make_policy(policy_name)
    proc, port = _start_server(SCENARIO2, steps)
    try:
        runner = TeamRunner(accounts, policy, LinkOptions(host=HOST, port=port))
        # bounded: a stuck match cannot hang the benchmark
        stats: TeamStats = asyncio.run(asyncio.wait_for(runner.run(), 60.0 + steps * 0.5))
        summary = server_result(proc)
    finally:
        proc.kill()
    return RuntimeFigures(
        policy_name,
        stats.steps,
        stats.overhead_seconds,
        stats.overhead_cpu_seconds,
        stats.view_seconds,
        stats.policy_seconds,
        stats.gather_seconds,
        stats.fallbacks,
        summary["missed_actions"],
    )


def match_once(policy: str, opponent: str, steps: int) -> dict[str, object]:
    req = MatchRequest(steps=steps, policy=policy, opponent=opponent, record=None, quiet=True)
    result: dict[str, object] = asyncio.run(asyncio.wait_for(play_match(req), 60.0 + steps))
    return result


def available(name: str) -> bool:
    try:
        make_policy(name)
    except ConfigError as exc:
        print(f"  {name}: unavailable ({exc})")
        return False
    return True


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400, help="steps per scenario-2 run")
    ap.add_argument("--match-steps", type=int, default=300, help="steps per herdteam match")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--policies", default="random,baseline,learning")
    ap.add_argument("--matches", default="random/random,learning/baseline")
    args = ap.parse_args()
    if args.steps < 2 or args.match_steps < 2 or args.repeats < 1:
        ap.error("need --steps >= 2, --match-steps >= 2 and --repeats >= 1")
    print(f"machine: {machine()}")
    print(
        f"(a) runtime overhead per step, scenario2 (100x100, 400 cows, 6 agents), "
        f"{args.steps} steps x {args.repeats}, all steps pooled (target p99 <= 5 ms):"
    )
    for name in [n for n in args.policies.split(",") if n]:
        if not available(name):
            continue
        runs = [runtime_once(name, args.steps) for _ in range(args.repeats)]
        pooled = RuntimeFigures(
            name,
            sum(r.steps for r in runs),
            [x for r in runs for x in r.overhead],
            [x for r in runs for x in r.overhead_cpu],
            [x for r in runs for x in r.view],
            [x for r in runs for x in r.policy_s],
            [x for r in runs for x in r.gather],
            sum(r.fallbacks for r in runs),
            sum(r.missed for r in runs),
        )
        print(pooled.line())
    print(
        f"(b) herdteam match, map2008 (70x70, 100 cows, 2x6 agents), {args.match_steps} "
        f"steps x {args.repeats}:"
    )
    for pair in [m for m in args.matches.split(",") if m]:
        ours, theirs = pair.split("/")
        if not (available(ours) and available(theirs)):
            continue
        results = [match_once(ours, theirs, args.match_steps) for _ in range(args.repeats)]
        rates = [float(r["steps_per_second"]) for r in results]  # type: ignore[arg-type]
        missed = sum(int(r["missed_deadlines"]) for r in results)  # type: ignore[call-overload]
        print(
            f"  {pair:<18} median {statistics.median(rates):.0f} steps/s "
            f"({', '.join(f'{x:.0f}' for x in rates)}); missed deadlines (ours) {missed}"
        )
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
