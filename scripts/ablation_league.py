"""The ablation league of issue 12: the learning team's variants, each against the baseline,
written into docs/tournament.md (the ``ablation`` block).

    python scripts/ablation_league.py [--seeds 20] [--steps 700] [--config map2008]
        [--jobs 1] [--variant POLICY ...] [--out runs/ablation] [--block ablation] [--no-doc]

Every variant (default: ``learning``, the shipped tables; ``learning-fresh``, empty tables;
``learning-frozen``, the shipped tables without updates; ``learning-notransfer``, the
shipped tables without the Eq. 5 merge; ``learning-blank``, empty tables frozen) plays
``herdteam tournament --policy VARIANT --policy baseline`` on the same seeds, both sides
(a league per variant, in ``OUT/<variant>``, resumable: a rerun plays only what is
missing). The games' seeds depend only on the map, the league seed and the side, so every
variant meets the same worlds and the same baseline: the script also gives each variant's
cows a game minus the first variant's, paired game by game, with a 95 % CI (a difference
whose interval excludes 0 is one the league resolves), overall and per corral.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import replace_block
from _machine import machine
from tournament_league import _commit, _load

from herdteam.stats import MeanCI, mean_ci

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "tournament.md"
POLICIES = ROOT / "configs" / "policies"
VARIANTS = {
    "learning": "shipped tables, learning on",
    "learning-fresh": "empty tables, learning on",
    "learning-frozen": "shipped tables, frozen",
    "learning-notransfer": "shipped tables, no Eq. 5 transfer",
    "learning-blank": "empty tables, frozen (the layer around the tables alone)",
}
AGAINST = "baseline"


def _policy_arg(name: str) -> str:
    """A variant's --policy argument: a registered name, or its file in configs/policies."""
    path = POLICIES / f"{name}.toml"
    return str(path.relative_to(ROOT)) if path.exists() else name


def _scores(out: Path, name: str) -> dict[tuple[str, int, int], tuple[int, int]]:
    """(map, seed, side) -> (the variant's cows, the baseline's), from the game files."""
    scores = {}
    for path in sorted((out / "games").rglob("*.json")):
        game = json.loads(path.read_text(encoding="utf-8"))
        s = game["settings"]
        # the variant is the team that is not the baseline (a policy file's team is
        # named after the file's `name`, not the variant's argument)
        ours = next(t["score"] for t in game["teams"] if t["policy"] != AGAINST)
        theirs = next(t["score"] for t in game["teams"] if t["policy"] == AGAINST)
        scores[(s["map"]["label"], int(s["seed"]), int(s["side"]))] = (ours, theirs)
    return scores


def _ci(ci: MeanCI) -> str:
    return f"{ci.mean:.1f} [{ci.low:.1f}, {ci.high:.1f}]"


def _table(names: list[str], scores: dict[str, dict[tuple[str, int, int], tuple[int, int]]]
           ) -> str:
    ref = names[0]
    rows = [
        f"| team | what | games | W-D-L | cows / game | {AGAINST} cows / game | margin / game "
        f"| cows minus {ref}'s, paired |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        games = scores[name]
        ours = [float(o) for o, _ in games.values()]
        margins = [float(o - t) for o, t in games.values()]
        theirs = [float(t) for _, t in games.values()]
        wins = sum(o > t for o, t in games.values())
        draws = sum(o == t for o, t in games.values())
        common = sorted(set(games) & set(scores[ref]))
        paired = (
            "-" if name == ref else
            _ci(mean_ci([float(games[k][0] - scores[ref][k][0]) for k in common]))
        )
        rows.append(
            f"| `{name}` | {VARIANTS.get(name, '')} | {len(games)} | "
            f"{wins}-{draws}-{len(games) - wins - draws} | {_ci(mean_ci(ours))} | "
            f"{_ci(mean_ci(theirs))} | {_ci(mean_ci(margins))} "
            f"| {paired} |"
        )
    return "\n".join(rows) + "\n"


def _sides(names: list[str], scores: dict[str, dict[tuple[str, int, int], tuple[int, int]]]
           ) -> str:
    """W-D-L and cows per corral, and each variant's cows minus the first's, paired game by
    game on the same corral (does a variant differ from one corral and not the other?)."""
    ref = names[0]
    rows = ["| team | first (south-west) corral: W-D-L, cows | minus "
            f"{ref}'s, paired | second (north-east): W-D-L, cows | minus {ref}'s, paired |",
            "|---|---|---|---|---|"]
    for name in names:
        cells = []
        for side in (0, 1):
            keys = [k for k in scores[name] if k[2] == side]
            games = [scores[name][k] for k in keys]
            wins = sum(o > t for o, t in games)
            draws = sum(o == t for o, t in games)
            cows = mean_ci([float(o) for o, _ in games])
            cells.append(f"{wins}-{draws}-{len(games) - wins - draws}, {_ci(cows)}")
            common = [k for k in keys if k in scores[ref]]
            cells.append(
                "-" if name == ref else
                _ci(mean_ci([float(scores[name][k][0] - scores[ref][k][0]) for k in common]))
            )
        rows.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--variant", action="append", help="default: all of VARIANTS")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--steps", type=int, default=700)
    p.add_argument("--config", default="map2008")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out", type=Path, default=Path("runs/ablation"))
    p.add_argument("--doc", type=Path, default=DOC)
    p.add_argument("--no-doc", action="store_true", help="print the block, change no file")
    p.add_argument("--block", default="ablation",
                   help="the doc's block to replace (one per map: ablation, ablation-contest100)")
    args = p.parse_args()
    names = args.variant or list(VARIANTS)
    exe = Path(sys.executable).parent / "herdteam"
    load_before = _load()
    started = time.monotonic()
    scores, commands = {}, []
    for name in names:
        # a policy file's league goes into a folder named after the file
        out = args.out / (Path(name).stem if name.endswith(".toml") else name)
        cmd = ["herdteam", "tournament", "--policy", _policy_arg(name), "--policy", AGAINST,
               "--seeds", str(args.seeds), "--steps", str(args.steps), "--config", args.config,
               "--jobs", str(args.jobs), "--out", str(out)]
        commands.append(shlex.join(cmd))
        done = subprocess.run([str(exe), *cmd[1:]], cwd=ROOT, stdout=subprocess.DEVNULL)
        if done.returncode != 0:
            return done.returncode
        scores[name] = _scores(ROOT / out, name)
        print(f"ablation: {name}: {len(scores[name])} games", flush=True)
    seconds = time.monotonic() - started
    body = (
        f"Produced by `python scripts/ablation_league.py --seeds {args.seeds} --steps {args.steps} "
        f"--config {args.config} --jobs {args.jobs}` at commit {_commit()}, on {machine()}: "
        f"{seconds:.0f} s wall time; load average (1, 5, 15 min) {load_before} before, "
        f"{_load()} after. Each row is one league, "
        + "; ".join(f"`{c}`" for c in commands)
        + f". {args.steps} steps a game, seeds 0-{args.seeds - 1}, both sides; cows a game "
        "with 95 % CIs (Student t over games); a paired difference is over the same world, "
        f"seed and side.\n\n{_table(names, scores)}\nBy corral:\n\n{_sides(names, scores)}"
    )
    if args.no_doc:
        print(body)
        return 0
    doc = args.doc.read_text(encoding="utf-8")
    args.doc.write_text(replace_block(doc, args.block, body, str(args.doc)), encoding="utf-8")
    print(f"wrote the '{args.block}' block of {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
