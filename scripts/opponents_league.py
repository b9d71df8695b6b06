"""The opponents' league: every pair of teams, or each team against a few fixed ones.

By default a round robin: every pair among ``--policy`` (default: baseline, the rule-based
opponents and random movers) plays seeds 1..``--seeds`` from both corrals (team 0's, the
south-west one on these maps, and team 1's, the north-east one). With ``--against`` each
``--policy`` plays only those (the earlier form of this league). Every game is played on
the 2008 contest map (configs/map2008.toml: massim2011 rules, fog as configured) or
``--config`` (a world TOML; a generated map is drawn anew from each seed), ``--steps``
steps, in process (``play_inprocess``). The world's seed and both teams' policy seeds are
the game's seed. Prints the tables, writes ``--out``/league.json and, unless ``--no-doc``,
the blocks of docs/opponents.md: ``round-robin`` and ``round-robin-run`` (``--against``:
``league`` and ``league-run``), with ``-NAME`` after ``round-robin``/``league`` for a
``--config`` other than the 2008 map, NAME its file's stem.

    .venv/bin/python scripts/opponents_league.py [--seeds 8] [--steps 700] [--jobs 1]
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
POLICIES = (
    "baseline",
    "formation",
    "strombom",
    "brainbug",
    "raider",
    "jason",
    "contester",
    "random",
)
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


def _wdl(got: Sequence[Outcome]) -> str:
    w = sum(o.ours > o.theirs for o in got)
    d = sum(o.ours == o.theirs for o in got)
    return f"{w}-{d}-{len(got) - w - d}"


def _pair_games(results: dict[Game, Outcome], a: str, b: str) -> list[tuple[Game, Outcome]]:
    """The games of ``a`` against ``b`` from ``a``'s side, in seed and side order."""
    out = []
    for g, o in results.items():
        if (g.policy, g.against) == (a, b):
            out.append((g, o))
        elif (g.policy, g.against) == (b, a):
            flipped = Game(a, b, "NE" if g.side == "SW" else "SW", g.seed, g.steps, g.config)
            out.append((flipped, Outcome(o.theirs, o.ours)))
    return sorted(out, key=lambda go: (go[0].seed, go[0].side))


def standings(results: dict[Game, Outcome], policies: Sequence[str]) -> str:
    """Markdown: each team over all its games, best points a game first (3 a win, 1 a draw)."""
    rows = []
    for pol in policies:
        got = [o for b in policies if b != pol for _, o in _pair_games(results, pol, b)]
        if not got:
            continue
        w = sum(o.ours > o.theirs for o in got)
        d = sum(o.ours == o.theirs for o in got)
        rows.append(((3 * w + d) / len(got), pol, got))
    rows.sort(key=lambda r: (-r[0], r[1]))
    lines = [
        "| team | games | W-D-L | points a game | cows (95 % CI) | conceded (95 % CI) |"
        " margin (95 % CI) |",
        "|---|---|---|---|---|---|---|",
    ]
    for pts, pol, got in rows:
        ours = [o.ours for o in got]
        theirs = [o.theirs for o in got]
        margin = [o.ours - o.theirs for o in got]
        lines.append(
            f"| {pol} | {len(got)} | {_wdl(got)} | {pts:.2f} | {_cell(ours)} | "
            f"{_cell(theirs)} | {_cell(margin)} |"
        )
    return "\n".join(lines) + "\n"


def cross_table(results: dict[Game, Outcome], policies: Sequence[str]) -> str:
    """Markdown: the row team's W-D-L against the column team."""
    lines = [
        "| W-D-L | " + " | ".join(policies) + " |",
        "|---|" + "---|" * len(policies),
    ]
    for a in policies:
        cells = [
            "" if a == b else _wdl([o for _, o in _pair_games(results, a, b)]) for b in policies
        ]
        lines.append(f"| **{a}** | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def pair_table(results: dict[Game, Outcome], policies: Sequence[str]) -> str:
    """Markdown: one row per pair, from the first team's side: W-D-L overall and per corral,
    both teams' cows and the first's margin a game, with Student-t 95 % intervals."""
    lines = [
        "| team | against | games | W-D-L | from SW | from NE | cows (95 % CI) |"
        " theirs (95 % CI) | margin (95 % CI) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i, a in enumerate(policies):
        for b in policies[i + 1 :]:
            games = _pair_games(results, a, b)
            if not games:
                continue
            got = [o for _, o in games]
            sw = [o for g, o in games if g.side == "SW"]
            ne = [o for g, o in games if g.side == "NE"]
            lines.append(
                f"| {a} | {b} | {len(got)} | {_wdl(got)} | {_wdl(sw)} | {_wdl(ne)} | "
                f"{_cell([o.ours for o in got])} | {_cell([o.theirs for o in got])} | "
                f"{_cell([o.ours - o.theirs for o in got])} |"
            )
    return "\n".join(lines) + "\n"


def round_robin(results: dict[Game, Outcome], policies: Sequence[str]) -> str:
    return (
        "Standings (every game of a team; margin: its cows minus the other's, a game):\n\n"
        + standings(results, policies)
        + "\nEach pair (the row team's W-D-L against the column's):\n\n"
        + cross_table(results, policies)
        + "\nEach pair in detail (from the first team's side):\n\n"
        + pair_table(results, policies)
    )


def _games(args: argparse.Namespace, policies: Sequence[str], config: Path) -> list[Game]:
    seeds = range(1, args.seeds + 1)
    if args.against:
        pairs = [(p, a) for p in policies for a in args.against]
    else:
        pairs = [(a, b) for i, a in enumerate(policies) for b in policies[i + 1 :]]
    return [
        Game(p, a, side, seed, args.steps, str(config))
        for p, a in pairs
        for side in SIDES
        for seed in seeds
    ]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--steps", type=int, default=700)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--policy", action="append")
    ap.add_argument("--against", action="append")
    ap.add_argument("--config", type=Path, default=MAP)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--no-doc", action="store_true")
    args = ap.parse_args()
    policies = args.policy or list(POLICIES)
    config = args.config.resolve()
    stem = "" if config == MAP.resolve() else f"-{config.stem}"
    kind = "league" if args.against else "round-robin"
    out = args.out or ROOT / "runs" / f"opponents-{kind}{stem}"
    games = _games(args, policies, config)
    results: dict[Game, Outcome] = {}
    load_before = os.getloadavg()[0]
    started = time.monotonic()
    progress = JobProgress(len(games) * args.steps, 0, len(games), label="league ")
    run_jobs(games, play, results.__setitem__, progress, workers=args.jobs)
    wall = time.monotonic() - started
    if args.against:
        body = table(results, policies, args.against)
    else:
        body = round_robin(results, policies)
    print(body)
    where = "the 2008 map" if not stem else f"{config.stem} maps (a new map per seed)"
    pairing = "pairing" if args.against else "pair"
    run = (
        f"{len(games)} games of {args.steps} steps on {where} (fake_massim, "
        f"{config.relative_to(ROOT) if config.is_relative_to(ROOT) else config}), "
        f"seeds 1-{args.seeds} per {pairing} and corral, in "
        f"process, {args.jobs} worker(s), {time.strftime('%Y-%m-%d')}: {wall:.0f} s wall; "
        f"load average {load_before:.2f} before, {os.getloadavg()[0]:.2f} after; "
        f"{machine()}.\n"
    )
    print(run)
    out.mkdir(parents=True, exist_ok=True)
    rows = [{**asdict(g), **asdict(o)} for g, o in results.items()]
    (out / "league.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    if not args.no_doc:
        text = DOC.read_text(encoding="utf-8")
        text = replace_block(text, f"{kind}{stem}", body, str(DOC))
        text = replace_block(text, f"{kind}{stem}-run", run, str(DOC))
        DOC.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
