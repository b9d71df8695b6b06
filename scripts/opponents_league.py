"""The opponents' league: each rule-based opponent against random movers and the baseline.

Every pairing is played on the 2008 contest map (configs/map2008.toml: massim2011 rules,
fog as configured) or ``--config`` (a world TOML; a generated map is drawn anew from each
seed), ``--steps`` steps, seeds 1..``--seeds``, from both corrals (team 0's, the
south-west one on these maps, and team 1's, the north-east one), in process
(``play_inprocess``). The world's seed and both teams' policy seeds are the game's seed.
Prints the table, writes ``--out``/league.json and, unless ``--no-doc``, the ``league`` and
``league-run`` blocks of docs/opponents.md (``league-NAME`` and ``league-NAME-run`` for a
``--config`` other than the 2008 map, NAME its file's stem).

    .venv/bin/python scripts/opponents_league.py [--seeds 6] [--steps 700] [--jobs 2]
        [--config configs/contest70.toml] [--policy formation ...]
        [--against random --against baseline] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

from _docs import replace_block  # noqa: E402
from _machine import machine  # noqa: E402

from herdteam.experiments.jobs import JobProgress, Sink, run_jobs  # noqa: E402
from herdteam.stats import mean_ci  # noqa: E402

MAP = ROOT / "configs" / "map2008.toml"
DOC = ROOT / "docs" / "opponents.md"
POLICIES = ("formation", "brainbug", "strombom", "raider", "baseline", "random")
AGAINST = ("random", "baseline")
SIDES = ("SW", "NE")  # team 0's corral is the south-west one on the 2008 map


@dataclass(frozen=True, slots=True)
class Game:
    policy: str
    against: str
    side: str
    seed: int
    steps: int
    config: str = str(MAP)


@dataclass(frozen=True, slots=True)
class Outcome:
    ours: int
    theirs: int


def play(game: Game, sink: Sink) -> Outcome:
    """One game; the policy plays from ``game.side``'s corral."""
    from fake_massim.tomlconfig import parse_config
    from herdteam.drivers.inprocess import play_inprocess
    from herdteam.policies import make_policy
    from herdteam.typedconfig import load_toml

    path = Path(game.config)
    data = load_toml(path)
    data.update(seed=game.seed, steps=game.steps, simulations=1)
    cfg = parse_config(data, path.parent, include_optional=True)
    ours, theirs = make_policy(game.policy), make_policy(game.against)
    teams = [ours, theirs] if game.side == "SW" else [theirs, ours]
    result = play_inprocess(cfg, teams, seeds=[game.seed, game.seed], keep_actions=True)
    sink.put(game.steps)
    a, b = result.scores[-1]
    return Outcome(a, b) if game.side == "SW" else Outcome(b, a)


def _cell(values: Sequence[float]) -> str:
    ci = mean_ci(values)
    return f"{ci.mean:.1f} ({ci.low:.1f}-{ci.high:.1f})"


def table(results: dict[Game, Outcome], policies: Sequence[str], against: Sequence[str]) -> str:
    """Markdown: one row per policy, side and opponent."""
    lines = [
        "| team | against | corral | games | W-D-L | cows (95 % CI) | min-max | conceded |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for pol in policies:
        for opp in against:
            for side in (*SIDES, "both"):
                got = [
                    o
                    for g, o in sorted(results.items(), key=lambda kv: kv[0].seed)
                    if g.policy == pol and g.against == opp and side in (g.side, "both")
                ]
                if not got:
                    continue
                ours = [o.ours for o in got]
                theirs = [o.theirs for o in got]
                w = sum(o.ours > o.theirs for o in got)
                d = sum(o.ours == o.theirs for o in got)
                corral = {"SW": "south-west", "NE": "north-east", "both": "**both**"}[side]
                lines.append(
                    f"| {pol} | {opp} | {corral} | {len(got)} | {w}-{d}-{len(got) - w - d} | "
                    f"{_cell(ours)} | {min(ours)}-{max(ours)} | {_cell(theirs)} |"
                )
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--steps", type=int, default=700)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--policy", action="append")
    ap.add_argument("--against", action="append")
    ap.add_argument("--config", type=Path, default=MAP)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--no-doc", action="store_true")
    args = ap.parse_args()
    policies = args.policy or list(POLICIES)
    against = args.against or list(AGAINST)
    config = args.config.resolve()
    stem = "" if config == MAP.resolve() else f"-{config.stem}"
    out = args.out or ROOT / "runs" / f"opponents-league{stem}"
    games = [
        Game(p, a, side, seed, args.steps, str(config))
        for p in policies
        for a in against
        for side in SIDES
        for seed in range(1, args.seeds + 1)
    ]
    results: dict[Game, Outcome] = {}
    load_before = os.getloadavg()[0]
    started = time.monotonic()
    progress = JobProgress(len(games) * args.steps, 0, len(games), label="league ")
    run_jobs(games, play, results.__setitem__, progress, workers=args.jobs)
    wall = time.monotonic() - started
    body = table(results, policies, against)
    print(body)
    where = "the 2008 map" if not stem else f"{config.stem} maps (a new map per seed)"
    run = (
        f"{len(games)} games of {args.steps} steps on {where} (fake_massim, "
        f"{config.relative_to(ROOT) if config.is_relative_to(ROOT) else config}), "
        f"seeds 1-{args.seeds} per pairing and corral, in "
        f"process, {args.jobs} worker(s): {wall:.0f} s wall; load average "
        f"{load_before:.2f} before, {os.getloadavg()[0]:.2f} after; {machine()}.\n"
    )
    print(run)
    out.mkdir(parents=True, exist_ok=True)
    rows = [{**asdict(g), **asdict(o)} for g, o in results.items()]
    (out / "league.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    if not args.no_doc:
        text = DOC.read_text(encoding="utf-8")
        text = replace_block(text, f"league{stem}", body, str(DOC))
        text = replace_block(text, f"league{stem}-run", run, str(DOC))
        DOC.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
