"""Diagnosis: does the corral's corner decide how much the learning team herds?

In the faithful world (fake_massim's ``massim2011`` rules, docs/fidelity.md) a blocked cow
"escaping" west, south-west or north-west stays where it is: the real server's misspelt
direction names. Our scenarios put team 0's corral in the south-west corner (the 2008 map
scaled up), so every herd is pushed west and south. This script plays the same maps (one
per seed) three ways:

- ``sw``: the scenario as the experiments play it (corral south-west, massim2011 rules);
- ``ne``: the same map, obstacles, cows and starts, the team's corral the north-east one
  (the two corner corrals swap owners; nothing else changes);
- ``sw-documents``: the south-west corral under the documents' cow rules (``protocol2008``
  rules profile: a blocked cow may escape west).

Same team (the paper variant, state space 2, heuristics, no transfer), same seeds; prints
the final success and the AUC per game and the mean per way, with the paired difference
from ``sw`` (docs/results.md, "Reading the numbers").

Usage: .venv/bin/python scripts/corral_corner.py [--scenario 1 2] [--seeds 3] [--steps 10000]
       [--scoring protocol2008|massim2011] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from _machine import machine  # noqa: E402

from herdteam.experiments.herding import (  # noqa: E402
    Condition,
    play_learning_game,
    scenario_config,
)
from herdteam.stats import paired_t  # noqa: E402

WAYS = ("sw", "ne", "sw-documents")


def world(way: str, scenario: int, seed: int, steps: int, scoring: str) -> Any:
    rules = "protocol2008" if way == "sw-documents" else None
    corral = "ne" if way == "ne" else "sw"
    return scenario_config(scenario, seed, steps, scoring, rules=rules, corral=corral)


def play(way: str, scenario: int, seed: int, steps: int, scoring: str) -> dict[str, float]:
    table = Condition(scenario, 2, False).policy_table("paper")
    summary = play_learning_game(world(way, scenario, seed, steps, scoring), table, seed)
    m = summary["metrics"]
    return {"final": float(m["final"]), "auc": float(m["auc"])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=int, nargs="+", default=[1, 2], choices=(1, 2, 3))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--scoring", choices=("protocol2008", "massim2011"), default="protocol2008")
    ap.add_argument("--json", type=Path, help="also write the per-game figures here")
    args = ap.parse_args()
    if args.seeds < 2 or args.steps < 10:
        ap.error("--seeds must be at least 2 and --steps at least 10")
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    out: dict[str, Any] = {"steps": args.steps, "scoring": args.scoring, "games": []}
    for scenario in args.scenario:
        per_way: dict[str, list[dict[str, float]]] = {w: [] for w in WAYS}
        for seed in range(args.seeds):
            for way in WAYS:
                r = play(way, scenario, seed, args.steps, args.scoring)
                per_way[way].append(r)
                out["games"].append({"scenario": scenario, "seed": seed, "way": way, **r})
                print(
                    f"scenario {scenario} seed {seed} {way:13s} final {r['final']:6.2f} %"
                    f"  AUC {r['auc']:6.2f} %",
                    flush=True,
                )
        for way in WAYS:
            auc = np.array([r["auc"] for r in per_way[way]])
            final = np.array([r["final"] for r in per_way[way]])
            line = (
                f"scenario {scenario} {way:13s} mean final {final.mean():6.2f} %"
                f"  AUC {auc.mean():6.2f} %"
            )
            if way != "sw":
                base = np.array([r["auc"] for r in per_way["sw"]])
                p = paired_t(auc.tolist(), base.tolist())
                line += f"  AUC - sw {float((auc - base).mean()):+.2f}, paired p {p:.3f}"
            print(line)
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
