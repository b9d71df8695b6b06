"""Run a league and write it into docs/tournament.md (between the block's markers).

    python scripts/tournament_league.py [--block league] [--policy P ...] [--seeds N]
        [--steps S] [--config MAP ...] [--jobs J] [--tcp] [--out DIR]

Defaults: the demonstration league (random, baseline and learning on the 2008 map, 700
steps, 5 seeds, both sides, in process). The league is ``herdteam tournament`` itself,
run as a subprocess (so it resumes from ``--out`` after an interruption); the block gets
the command, the commit, the machine, the wall time and the load, then the league's
Markdown. ``--block`` names the marked block to replace (``<!-- BEGIN name -->``), so a
second league (say an ablation) can live in its own block of the same document.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import replace_block
from _machine import machine

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "tournament.md"


def _commit() -> str:
    out = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        cwd=ROOT, capture_output=True, text=True,
    ).stdout.strip()
    return (out.stdout.strip() or "unknown") + (" (with uncommitted changes)" if dirty else "")


def _load() -> str:
    return ", ".join(f"{v:.2f}" for v in os.getloadavg())


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--block", default="league", help="the marked block of docs/tournament.md")
    p.add_argument("--policy", action="append", help="default: random, baseline, learning")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--steps", type=int, default=700)
    p.add_argument("--config", action="append", help="default: map2008")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--tcp", action="store_true")
    p.add_argument("--out", default="runs/league", help="the league's folder (resumable)")
    p.add_argument("--doc", type=Path, default=DOC)
    args = p.parse_args()
    cmd = ["herdteam", "tournament"]
    for name in args.policy or ["random", "baseline", "learning"]:
        cmd += ["--policy", name]
    cmd += ["--seeds", str(args.seeds), "--steps", str(args.steps)]
    for m in args.config or ["map2008"]:
        cmd += ["--config", m]
    cmd += ["--jobs", str(args.jobs), "--out", args.out] + (["--tcp"] if args.tcp else [])
    exe = Path(sys.executable).parent / "herdteam"
    load_before = _load()
    started = time.monotonic()
    done = subprocess.run([str(exe), *cmd[1:]], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    seconds = time.monotonic() - started
    if done.returncode != 0:
        return done.returncode
    # the command's last line: "N games (P played now, R from earlier runs); written to ..."
    played = done.stdout.strip().splitlines()[-1].split(";")[0]
    league = (ROOT / args.out / "league.md").read_text(encoding="utf-8")
    body = (
        f"Produced by `python scripts/tournament_league.py` running `{shlex.join(cmd)}` "
        f"at commit {_commit()}, on {machine()}: {played}, {seconds:.0f} s wall time with "
        f"`--jobs {args.jobs}`; load average (1, 5, 15 min) {load_before} before, "
        f"{_load()} after.\n\n{league}"
    )
    doc = args.doc.read_text(encoding="utf-8")
    args.doc.write_text(replace_block(doc, args.block, body, str(args.doc)), encoding="utf-8")
    print(f"wrote the {args.block!r} block of {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
