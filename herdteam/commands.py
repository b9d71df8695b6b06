"""Registration of the subcommands beyond ``replay``: run, match, experiment, plot.

Kept apart from :mod:`herdteam.cli` so each layer's command code lives with its layer;
handlers import their layer lazily, which keeps ``herdteam --help`` fast and lets the
optional extras (matplotlib) be missing until used.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from herdteam.policies import POLICIES


def _record_dir(args: argparse.Namespace) -> Path | None:
    return None if args.no_record else Path(args.record_dir)


def _cmd_run(args: argparse.Namespace) -> int:
    from herdteam.runtime.play import RunRequest, run_sync, run_team, stats_json

    req = RunRequest(
        team_file=Path(args.team),
        host=args.host,
        port=args.port,
        policy=args.policy,
        qtables=Path(args.qtables) if args.qtables else None,
        seed=args.seed,
        record=_record_dir(args),
        quiet=args.json,
    )
    stats = run_sync(run_team(req))
    if args.json:
        print(json.dumps(stats_json(stats)))
    else:
        for s in stats.simulations:
            print(
                f"simulation {s.sim_id} vs {s.opponent}: {s.result or 'unfinished'}, "
                f"score {s.score}"
            )
        print(
            f"final: {stats.steps} steps, {len(stats.simulations)} simulation(s), "
            f"{stats.fallbacks} fallbacks, {stats.reconnects} reconnects"
        )
    return 0


def _cmd_match(args: argparse.Namespace) -> int:
    from herdteam.runtime.play import MatchRequest, play_match, run_sync

    req = MatchRequest(
        config=Path(args.config) if args.config else None,
        steps=args.steps,
        seed=args.seed,
        policy=args.policy or "learning",
        opponent=args.opponent,
        qtables=Path(args.qtables) if args.qtables else None,
        record=_record_dir(args),
        quiet=args.json,
    )
    out = run_sync(play_match(req))
    if args.json:
        print(json.dumps(out))
    else:
        s = out["score"]
        print(
            f"match on {out['config']}: ours ({out['teams']['ours']}, {out['policy']}) "
            f"{s['ours']} - {s['theirs']} theirs ({out['teams']['theirs']}, "
            f"{out['opponent']}); winner: {out['winner']}"
        )
        print(
            f"{out['steps']} steps at {out['steps_per_second']} steps/s, "
            f"{out['missed_deadlines']} missed deadlines, {out['reconnects']} reconnects"
        )
    return 0


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", choices=sorted(POLICIES), help="our team's policy")
    p.add_argument("--qtables", help="load Q-tables from this file and save them back after")
    p.add_argument("--seed", type=int, default=0, help="seed of the team's random streams")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.add_argument("--record-dir", default="runs", help="where session recordings go")
    p.add_argument("--no-record", action="store_true", help="do not record the sessions")


def _not_built(name: str) -> Any:
    def handler(args: argparse.Namespace) -> int:
        print(f"herdteam: '{name}' is not built yet", file=sys.stderr)
        return 1

    return handler


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    run = sub.add_parser("run", help="play against a MASSIM 2008 server")
    run.add_argument("--team", required=True, help="team file (TOML), e.g. configs/team-2008.toml")
    run.add_argument("--host", help="server host (default: the team file's, else 127.0.0.1)")
    run.add_argument("--port", type=int, help="server port (default: the team file's)")
    _add_common(run)
    run.set_defaults(func=_cmd_run)

    match = sub.add_parser(
        "match", help="a local match against the bundled fake server and an opponent team"
    )
    match.add_argument("--config", help="world config (TOML or MASSIM XML); default: the 2008 map")
    match.add_argument("--steps", type=int, help="override the number of steps")
    match.add_argument(
        "--opponent",
        choices=sorted(POLICIES),
        default="baseline",
        help="the opponent team's policy (default: baseline)",
    )
    _add_common(match)
    match.set_defaults(func=_cmd_match, policy=None)

    for name, text in (
        ("experiment", "run the paper's experiments"),
        ("plot", "plot experiment results"),
    ):
        sub.add_parser(name, help=text).set_defaults(func=_not_built(name))
