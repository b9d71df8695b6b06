"""The contest league of issue 12: the shipped learning team against every other policy,
written into docs/tournament.md (the ``contest-league`` block).

    python scripts/contest_league.py [--seeds 20] [--steps 700] [--policy learning]
        [--jobs 1] [--out runs/contest-league] [--no-doc]

Each pairing is one ``herdteam tournament --policy POLICY --policy OPPONENT`` league (in
``OUT/<map>-<opponent>``, resumable: a rerun plays only what is missing): on the 2008 map
against the baseline, random movers and the rule-based opponents of docs/opponents.md (the
two held out of training, ``jason`` and ``contester``, included), and on ``contest100``
(generated 100x100 maps with the contest's densities, a new map per league seed, none of
them seen in training) against the same opponents.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import replace_block
from _machine import machine
from tournament_league import _commit, _load

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "tournament.md"
CONTEST_DOC = ROOT / "docs" / "contest.md"
OPPONENTS = (
    "baseline", "random", "formation", "strombom", "brainbug", "raider", "jason", "contester"
)
MAPS = (("map2008", "2008 map"), ("contest100", "contest100 (100x100, 200 cows)"))
PAIRINGS = [(config, label, opponent) for config, label in MAPS for opponent in OPPONENTS]


def _ci(mean: float, ci: list[float], sign: bool = False) -> str:
    fmt = "+.1f" if sign else ".1f"
    return f"{mean:{fmt}} [{ci[0]:.1f}, {ci[1]:.1f}]"


def _side(tally: dict[str, Any]) -> str:
    return f"{tally['a_wins']}/{tally['simulations']}, " \
           f"{tally['a_cows_mean']:.1f}-{tally['b_cows_mean']:.1f}"


def _row(label: str, opponent: str, p: dict[str, Any]) -> str:
    return (
        f"| {label} | {opponent} | {p['simulations']} | "
        f"{p['a_wins']}-{p['draws']}-{p['b_wins']} | {_ci(p['a_cows_mean'], p['a_cows_ci'])} | "
        f"{_ci(p['b_cows_mean'], p['b_cows_ci'])} | "
        f"{_ci(p['margin_mean'], p['margin_ci'], sign=True)} | "
        f"{_side(p['a_first'])} | {_side(p['b_first'])} |"
    )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", default="learning", help="the team under test")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--steps", type=int, default=700)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out", type=Path, default=Path("runs/contest-league"))
    p.add_argument("--doc", type=Path, default=DOC)
    p.add_argument("--no-doc", action="store_true", help="print the block, change no file")
    args = p.parse_args()
    exe = Path(sys.executable).parent / "herdteam"
    load_before = _load()
    started = time.monotonic()
    rows, games = [], 0
    for config, label, opponent in PAIRINGS:
        out = args.out / f"{config}-{opponent}"
        cmd = ["herdteam", "tournament", "--policy", args.policy, "--policy", opponent,
               "--seeds", str(args.seeds), "--steps", str(args.steps), "--config", config,
               "--jobs", str(args.jobs), "--out", str(out)]
        print(f"contest league: {shlex.join(cmd)}", flush=True)
        done = subprocess.run([str(exe), *cmd[1:]], cwd=ROOT, stdout=subprocess.DEVNULL)
        if done.returncode != 0:
            return done.returncode
        league = json.loads((ROOT / out / "league.json").read_text(encoding="utf-8"))
        pairing = league["pairings"][0]
        games += pairing["simulations"]
        rows.append(_row(label, opponent, pairing))
    seconds = time.monotonic() - started
    header = (
        f"| map | against | games | W-D-L | {args.policy} cows (95 % CI) | against's cows "
        "(95 % CI) | margin (95 % CI) | SW: W, cows-conceded | NE: W, cows-conceded |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    body = (
        header + "\n".join(rows) + "\n\n"
        f"{games} games ({len(PAIRINGS)} pairings x {args.seeds} seeds x 2 sides), "
        f"{args.steps} steps, in process, produced by `python scripts/contest_league.py "
        f"--policy {args.policy} --seeds {args.seeds} --steps {args.steps} --jobs {args.jobs}` "
        f"at commit {_commit()}, on {machine()}: {seconds:.0f} s wall time for the games this "
        f"run played (a rerun resumes); load average (1, 5, 15 min) {load_before} before, "
        f"{_load()} after. CIs: Student-t 95 % over games; the margin is the paired per-game "
        "difference.\n"
    )
    if args.no_doc:
        print(body)
        return 0
    # docs/contest.md shows the same block beside the contest team's description
    for path in [args.doc, *([CONTEST_DOC] if args.doc == DOC else [])]:
        doc = path.read_text(encoding="utf-8")
        path.write_text(replace_block(doc, "contest-league", body, str(path)), encoding="utf-8")
        print(f"wrote the 'contest-league' block of {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
