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
from typing import TYPE_CHECKING

from herdteam.cli.executor import add_executor_arguments, executor_spec
from herdteam.errors import ConfigError, HerdteamError
from herdteam.experiments.executor import open_executor
from herdteam.experiments.jobs import Sink
from herdteam.experiments.tournament.matches import MatchRecord, match_record
from herdteam.experiments.tournament.play import (
    GameRecord,
    game_record,
    raise_failure,
    witnesses,
    write_page,
)
from herdteam.experiments.tournament.spec import DEFAULT_STEPS, Driver, Game
from herdteam.files import check_writable, make_out_folder

if TYPE_CHECKING:
    from herdteam.runtime.team import TeamStatus


def play_tcp_game(game: Game, progress: Sink | None = None) -> GameRecord | MatchRecord:
    """One league game (or match) over loopback TCP (a job of the job runner: module
    level)."""
    return asyncio.run(_play_tcp_game(game, progress))


class _Progress:
    """The first team's status as steps done, over all the match's simulations."""

    def __init__(self, progress: Sink | None) -> None:
        self.progress = progress
        self.reported = 0  # steps put into the sink
        self.done = 0  # steps of the simulations finished before the running one
        self.sim: str | None = None
        self.sim_steps = 0

    def __call__(self, s: TeamStatus) -> None:
        if s.simulation is None:
            return
        if s.simulation != self.sim:
            self.done += self.sim_steps if self.sim is not None else 0
            self.sim, self.sim_steps = s.simulation, s.steps
        now = self.done + s.step + 1
        if self.progress is not None and now - self.reported >= 50:
            self.progress.put(now - self.reported)
            self.reported = now

    def finish(self, steps: int) -> None:
        if self.progress is not None:
            self.progress.put(max(0, steps - self.reported))


async def _play_tcp_game(game: Game, progress: Sink | None) -> GameRecord | MatchRecord:
    from herdteam.cli.play import TcpTeam, play_over_tcp

    worlds = game.worlds()
    witnessed = witnesses(game)
    status = _Progress(progress)
    teams = [
        TcpTeam(w, seed, on_status=status if slot == 0 else None)
        for slot, (w, seed) in enumerate(zip(witnessed, game.seeds.teams, strict=True))
    ]
    match = worlds if game.later else None
    with tempfile.TemporaryDirectory(prefix="herdteam-league-") as tmp:
        log = Path(tmp) / "world.jsonl" if game.view is not None else None
        started = time.perf_counter()
        result, stats = await play_over_tcp(worlds[0], teams, world_log=log, worlds=match)
        seconds = time.perf_counter() - started
        if log is not None:
            # the server writes one log per simulation of a match (world.sim<k>.jsonl)
            for k in range(game.simulations):
                write_page(game, log.with_name(f"world.sim{k}.jsonl") if match else log, k)
    status.finish(result.steps)
    raise_failure(witnessed)  # the team core sent fallbacks: the score is not the policy's
    if len(result.simulations) != game.simulations:
        raise HerdteamError(
            f"{game.describe()}: the server played {len(result.simulations)} of "
            f"{game.simulations} simulations"
        )
    fallbacks = [s.fallbacks for s in stats]
    if match:
        outcomes = [(s.scores, s.steps) for s in result.simulations]
        return match_record(game, worlds, witnessed, outcomes, seconds, fallbacks,
                            result.missed_by_team)
    played = result.simulations[0]
    return game_record(game, worlds[0], witnessed, played.scores, played.steps, seconds,
                       fallbacks, result.missed_by_team)


def _cmd_tournament(args: argparse.Namespace) -> int:
    from herdteam.experiments.tournament.league import run_league, write_league
    from herdteam.experiments.tournament.matchleague import markdown, tally
    from herdteam.experiments.tournament.play import play_inprocess_game
    from herdteam.experiments.tournament.spec import league_games, league_maps, league_policies

    if args.seeds < 1:
        raise ConfigError(f"--seeds {args.seeds}: a league needs at least one seed")
    if args.first_seed < 0:
        raise ConfigError(f"--first-seed {args.first_seed}: seeds are >= 0")
    if args.steps < 1:
        raise ConfigError(f"--steps {args.steps}: a game needs at least one step")
    if args.simulations < 1:
        raise ConfigError(f"--simulations {args.simulations}: a match needs at least one")
    where = executor_spec(args)
    policies = league_policies(args.policy)
    maps = league_maps(args.config, args.steps, args.simulations)
    driver = Driver.TCP if args.tcp else Driver.INPROCESS
    out = Path(args.out)
    # absolute: the games write their pages themselves, in a worker's folder
    view = Path(args.view).resolve() if args.view else None
    if view is not None:  # the pages are written after the games: check before
        check_writable(view, "the --view folder", folder=True)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    games = league_games(policies, maps, seeds, args.steps, driver, view, args.simulations)
    play = play_tcp_game if args.tcp else play_inprocess_game
    make_out_folder(out)
    with open_executor(where, len(games)) as executor:
        run = run_league(games, out, play, executor=executor)
    league = tally(policies, maps, games, run.records)
    text = markdown(league)
    json_path, md_path = write_league(out, league, text)
    if args.json:
        print(json.dumps(league))
    else:
        print(text, end="")
        what = "games" if args.simulations == 1 else "matches"
        print(
            f"\n{len(games)} {what} ({run.played} played now, {len(games) - run.played} "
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
        "file; a random-map TOML draws a new map per seed); repeatable; default map2008; "
        "with --simulations: the matches' maps, simulation k on the k-th (default map2008, "
        "contest70, contest100)",
    )
    p.add_argument(
        "--simulations",
        type=int,
        default=1,
        metavar="N",
        help="every game a contest match of N simulations on the chosen maps, each team "
        "one policy object through them (default 1: single games)",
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
