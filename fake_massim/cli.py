"""``fake-massim``: serve one match of the 2008 scenario on loopback.

    fake-massim --config map2008 [--port 12300] [--host 127.0.0.1] [--json]
    fake-massim fidelity TRACE... [--json] [--rules massim2011|protocol2008]

The config is one of ours (TOML) or a real MASSIM server config (XML, e.g.
``../shared/reference/massim2008-conf/serverconfig.xml``). The match starts when every
account has connected (or after ``--start-wait`` seconds); the real config's
``launch-sync-type="key"`` (wait for ENTER) is deliberately not honoured, so unattended
runs never hang on a terminal. At the end a summary goes to stdout (one JSON object with
``--json``).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fake_massim.config import WorldConfig
from fake_massim.configs import load_any_config
from fake_massim.pacing import load_pacing
from fake_massim.rules import RulesProfile
from fake_massim.server import MatchResult, MatchServer, ServerOptions
from herdteam.errors import ConfigError, HerdteamError
from herdteam.files import check_writable


def only_team(config: WorldConfig, name: str) -> WorldConfig:
    """The config with one team left; it keeps its own corral (first in the pair)."""
    names = [t.name for t in config.teams]
    if name not in names:
        raise ConfigError(f"--only-team: no team {name!r} in the config (teams: {names})")
    i = names.index(name)
    corrals = (config.corrals[i], config.corrals[1 - i])
    return config.with_changes(teams=(config.teams[i],), corrals=corrals)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="fake-massim", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--config",
        required=True,
        help="TOML or MASSIM XML config file, or a bundled config's name (map2008, scenario1..3)",
    )
    ap.add_argument("--host", default="127.0.0.1", help="address to listen on (loopback)")
    ap.add_argument("--port", type=int, default=12300)
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object")
    ap.add_argument("--steps", type=int, help="override the number of steps")
    ap.add_argument("--simulations", type=int, help="override the simulations per match")
    ap.add_argument("--seed", type=int, help="override the seed")
    ap.add_argument(
        "--only-team",
        metavar="NAME",
        help="serve only this team of the config (a single-team match)",
    )
    ap.add_argument(
        "--start-wait",
        type=float,
        default=None,
        help="start after this many seconds even if not every account connected",
    )
    ap.add_argument("--timeout-ms", type=int, help="override the step timeout")
    ap.add_argument(
        "--loose", action="store_true", help='write a loss as result="loose" (as the real server)'
    )
    ap.add_argument(
        "--no-ping", action="store_true", help="do not answer pings (as the real server)"
    )
    ap.add_argument("--world-log", type=Path, help="write the world state per step (JSON lines)")
    ap.add_argument(
        "--pacing",
        metavar="real|FILE",
        help="spread each team's perceptions of a step as a real server does: 'real' for the "
        "recorded spread of a real MASSIM server, or a JSON file with 'offsets_ms' rows",
    )
    ap.add_argument(
        "--rules",
        choices=[p.value for p in RulesProfile],
        help="override the config's rules profile (massim2011: the real server's)",
    )
    ap.add_argument("-v", "--verbose", action="store_true", help="log connections and steps")
    return ap


def _fidelity_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="fake-massim fidelity",
        description="replay real-server world traces through fake_massim's rules and report "
        "how well they agree",
    )
    ap.add_argument("traces", nargs="+", type=Path, help="world traces (*.jsonl or *.jsonl.gz)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument(
        "--rules",
        choices=[p.value for p in RulesProfile],
        default=RulesProfile.MASSIM2011.value,
        help="the rules profile to check (default massim2011)",
    )
    return ap


def fidelity_main(argv: Sequence[str]) -> int:
    from fake_massim.fidelity import check_traces, format_report

    args = _fidelity_parser().parse_args(argv)
    try:
        report = check_traces(args.traces, RulesProfile(args.rules))
    except HerdteamError as exc:
        print(f"fake-massim fidelity: error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(report) if args.json else format_report(report))
    return 0


def format_result(result: MatchResult) -> str:
    lines = []
    for s in result.simulations:
        scores = ", ".join(f"{t} {v}" for t, v in zip(result.teams, s.scores, strict=True))
        lines.append(
            f"simulation {s.index}: {scores} after {s.steps} steps; "
            f"winner {s.winner or 'none (draw)'}"
        )
    totals = ", ".join(f"{t} {v}" for t, v in zip(result.teams, result.totals, strict=True))
    rate = result.steps / result.seconds if result.seconds else 0.0
    lines.append(
        f"match: {totals}; winner {result.winner or 'none (draw)'}; "
        f"{result.steps} steps at {rate:.0f} steps/s; "
        f"{result.missed_actions} missed actions"
    )
    return "\n".join(lines)


async def _serve(config: WorldConfig, options: ServerOptions) -> MatchResult:
    server = MatchServer(config, options)
    port = await server.start()
    print(
        f"fake-massim: serving {config.name} on {options.host}:{port}; waiting for "
        f"{sum(t.size for t in config.teams)} agents",
        file=sys.stderr,
        flush=True,
    )
    try:
        return await server.run()
    finally:
        await server.close()


def check_options(args: argparse.Namespace) -> None:
    """The options argparse cannot check, before the server starts (and, for the world
    log, before a game is played into a file that cannot be written)."""
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port {args.port}: a port is 0-65535 (0: any free one)")
    wait = args.start_wait
    if wait is not None and not (math.isfinite(wait) and wait >= 0):
        raise ConfigError(f"--start-wait {wait}: must be a number of seconds >= 0")
    if args.timeout_ms is not None and args.timeout_ms < 1:
        raise ConfigError(f"--timeout-ms {args.timeout_ms}: must be at least 1")
    if args.world_log is not None:
        check_writable(args.world_log, "the world log")


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["fidelity"]:
        return fidelity_main(argv[1:])
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
    )
    overrides: dict[str, Any] = {
        k: v
        for k, v in (("steps", args.steps), ("simulations", args.simulations), ("seed", args.seed))
        if v is not None
    }
    if args.rules is not None:
        overrides["rules"] = RulesProfile(args.rules)
    try:
        check_options(args)
        config = load_any_config(args.config, **overrides)
        if args.only_team:
            config = only_team(config, args.only_team)
        options = ServerOptions(
            host=args.host,
            port=args.port,
            loose=args.loose,
            ping=not args.no_ping,
            start_wait=args.start_wait,
            step_timeout_ms=args.timeout_ms,
            world_log=args.world_log,
            pacing=None if args.pacing is None else load_pacing(args.pacing),
            pacing_seed=config.seed,
        )
        result = asyncio.run(_serve(config, options))
    except HerdteamError as exc:
        print(f"fake-massim: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(
            f"fake-massim: error: cannot listen on {args.host}:{args.port}: {exc.strerror}",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt:
        print("fake-massim: interrupted", file=sys.stderr)
        return 130
    print(json.dumps(result.to_json()) if args.json else format_result(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
