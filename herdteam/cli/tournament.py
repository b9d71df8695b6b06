"""Wiring for ``herdteam tournament``: the league's parser, its TCP games, its output.

In process (the default) each game goes through the team cores' in-process driver
(:func:`herdteam.experiments.tournament.play.play_inprocess_game`); with ``--tcp`` each
game is a local match over loopback TCP against the bundled server, the machinery of
``herdteam match`` (:func:`herdteam.cli.play.play_over_tcp`). Either way a game is one job
of the one job runner and leaves the same record.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import time
from pathlib import Path

from herdteam.cli.executor import add_executor_arguments, executor_spec
from herdteam.errors import ConfigError, HerdteamError
from herdteam.experiments.executor import open_executor
from herdteam.experiments.jobs import Sink
from herdteam.experiments.tournament.play import GameRecord, Witness, game_record, write_page
from herdteam.experiments.tournament.spec import DEFAULT_STEPS, Driver, Game


def play_tcp_game(game: Game, progress: Sink | None = None) -> GameRecord:
    """One league game over loopback TCP (a job of the job runner: module level)."""
    return asyncio.run(_play_tcp_game(game, progress))


async def _play_tcp_game(game: Game, progress: Sink | None) -> GameRecord:
    from herdteam.cli.play import TcpTeam, play_over_tcp
    from herdteam.runtime.team import TeamStatus

    config = game.world()
    witnesses = [Witness(spec.build()) for spec in game.order]
    reported = [0]

    def status(s: TeamStatus) -> None:
        if progress is not None and s.step + 1 - reported[0] >= 50:
            progress.put(s.step + 1 - reported[0])
            reported[0] = s.step + 1

    teams = [
        TcpTeam(w, seed, on_status=status if slot == 0 else None)
        for slot, (w, seed) in enumerate(zip(witnesses, game.seeds.teams, strict=True))
    ]
    with tempfile.TemporaryDirectory(prefix="herdteam-league-") as tmp:
        log = Path(tmp) / "world.jsonl" if game.view is not None else None
        started = time.perf_counter()
        result, stats = await play_over_tcp(config, teams, world_log=log)
        seconds = time.perf_counter() - started
        if log is not None:
            write_page(game, log)
    if progress is not None:
        progress.put(max(0, result.steps - reported[0]))
    if len(result.simulations) != 1:
        raise HerdteamError(f"{game.describe()}: the server played no simulation")
    played = result.simulations[0]
    fallbacks = [s.fallbacks for s in stats]
    return game_record(game, config, witnesses, played.scores, played.steps, seconds,
                       fallbacks, result.missed_by_team)


def _cmd_tournament(args: argparse.Namespace) -> int:
    from herdteam.experiments.tournament.league import run_league, tally_league, write_league
    from herdteam.experiments.tournament.play import play_inprocess_game
    from herdteam.experiments.tournament.report import league_markdown
    from herdteam.experiments.tournament.spec import league_games, league_maps, league_policies

    if args.seeds < 1:
        raise ConfigError(f"--seeds {args.seeds}: a league needs at least one seed")
    if args.first_seed < 0:
        raise ConfigError(f"--first-seed {args.first_seed}: seeds are >= 0")
    if args.steps < 1:
        raise ConfigError(f"--steps {args.steps}: a game needs at least one step")
    where = executor_spec(args)
    policies = league_policies(args.policy)
    maps = league_maps(args.config, args.steps)
    driver = Driver.TCP if args.tcp else Driver.INPROCESS
    out = Path(args.out)
    # absolute: the games write their pages themselves, in a worker's folder
    view = Path(args.view).resolve() if args.view else None
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    games = league_games(policies, maps, seeds, args.steps, driver, view)
    play = play_tcp_game if args.tcp else play_inprocess_game
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HerdteamError(f"--out {out}: cannot create ({exc.strerror})") from None
    with open_executor(where, len(games)) as executor:
        run = run_league(games, out, play, executor=executor)
    league = tally_league(policies, maps, games, run.records)
    markdown = league_markdown(league)
    json_path, md_path = write_league(out, league, markdown)
    if args.json:
        print(json.dumps(league))
    else:
        print(markdown, end="")
        print(
            f"\n{len(games)} games ({run.played} played now, {len(games) - run.played} "
            f"from earlier runs); written to {md_path} and {json_path}"
        )
    return 0


def add_tournament_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "tournament",
        help="a round-robin league between policies, every pairing from both sides",
        description="Every pair of policies plays --seeds seeded games per map, each from "
        "both sides (A as the first team, with the first corral, then as the second). "
        "Games are cached in --out: a rerun plays only the games not finished yet.",
    )
    p.add_argument(
        "--policy",
        action="append",
        required=True,
        metavar="POLICY",
        help="a policy: a registered name (random, baseline, learning, ..., or one an "
        "installed package registers), an import path module:Name, or a policy file "
        "(TOML: policy = NAME, optional name = ..., an [options] table); at least two",
    )
    p.add_argument("--seeds", type=int, required=True, help="games per pairing, map and side")
    p.add_argument("--first-seed", type=int, default=0, help="the first league seed (default 0)")
    p.add_argument(
        "--steps", type=int, default=DEFAULT_STEPS, help=f"steps per game (default {DEFAULT_STEPS})"
    )
    p.add_argument(
        "--config",
        action="append",
        metavar="FILE",
        help="a map (world config: a bundled name such as map2008, a TOML or a MASSIM XML "
        "file; a random-map TOML draws a new map per seed); repeatable; default map2008",
    )
    add_executor_arguments(p, jobs_help="processes (default: the cores)")
    p.add_argument(
        "--tcp", action="store_true", help="play every game over loopback TCP (bundled server)"
    )
    p.add_argument(
        "--out", default="runs/tournament", help="results folder (resumable; default %(default)s)"
    )
    p.add_argument("--json", action="store_true", help="print the league as one JSON object")
    p.add_argument("--view", metavar="DIR", help="write each game's page (herdteam view) into DIR")
    p.set_defaults(func=_cmd_tournament)
