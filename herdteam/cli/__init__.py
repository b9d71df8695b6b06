"""The ``herdteam`` command line: the one place that wires the layers together.

Subcommands: ``replay`` (recorded sessions), ``run`` (play against a server), ``match``
(a local match against the bundled fake server), ``experiment`` (the paper's
experiments), ``plot`` and ``view`` (a game as an HTML page). Every expected failure is a
:class:`~herdteam.errors.HerdteamError`, printed as one line; exit codes: 0 ok,
1 the command failed, 2 bad usage, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from herdteam import __version__
from herdteam.errors import ConfigError, HerdteamError, RecordingError

Handler = Callable[[argparse.Namespace], int]


def _cmd_replay(args: argparse.Namespace) -> int:
    from herdteam.recording import load_any, load_folder
    from herdteam.replay import format_text, summarise

    path = Path(args.path)
    if args.seed < 0:  # numpy's seeds are >= 0; `match --seed -1` is refused the same way
        raise ConfigError(f"--seed {args.seed}: seeds are >= 0")
    if args.policy:
        from herdteam.drivers.replay import diff_policy, format_diff, team_order
        from herdteam.policies import choose_policy

        policy = choose_policy(args.policy)  # before reading: a typo fails fast
        if path.is_dir():
            sessions = load_folder(path)
        else:
            sessions = [load_any(path, all_connections=args.all_connections)]
        diff = diff_policy(team_order(sessions), policy, seed=args.seed)
        if args.json:
            print(json.dumps(diff.to_json(), indent=None))
        else:
            print(format_diff(diff))
        return 0
    session = load_any(path, all_connections=args.all_connections)
    summary = summarise(session)
    if summary.messages == 0 and summary.sent == 0:
        raise RecordingError(f"{args.path}: no MASSIM frames found")
    if args.json:
        print(json.dumps(summary.to_json(with_steps=args.steps), indent=None))
    else:
        print(format_text(summary))
    if summary.truncated:
        print(f"herdteam: warning: {args.path}: truncated: {summary.truncated}", file=sys.stderr)
        return 1
    if summary.messages and summary.errors == summary.messages:
        print(f"herdteam: error: {args.path}: no frame could be decoded", file=sys.stderr)
        return 1
    return 0


def _add_replay(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "replay",
        help="summarise a recorded session (a .session.jsonl recording or a raw .recv stream)",
    )
    p.add_argument(
        "path",
        help="recording file, a raw <account>.conn<n>.recv stream, or (with --policy) a "
        "run folder of one team's recordings",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--steps", action="store_true", help="with --json: include every step")
    p.add_argument(
        "--all-connections",
        action="store_true",
        help="for a raw .recv stream: include the account's other connections (reconnects)",
    )
    p.add_argument(
        "--policy",
        default=None,
        metavar="POLICY",
        help="re-run this policy (a name, an import path module:Name or a policy file) on "
        "the recorded perceptions and show where its actions differ from the recorded ones",
    )
    p.add_argument("--seed", type=int, default=0, help="seed for --policy (the live --seed)")
    p.set_defaults(func=_cmd_replay)


def _optional_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Subcommands of the later layers; each module adds its own parser."""
    from herdteam.cli import commands
    from herdteam.view.cli import add_view_parser

    commands.add_parsers(sub)
    add_view_parser(sub)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="herdteam",
        description="MAPC 2008 cows-and-herders team: Q-learning herders with knowledge transfer",
    )
    parser.add_argument("--version", action="version", version=f"herdteam {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    _add_replay(sub)
    _optional_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Handler = args.func
    try:
        return handler(args)
    except HerdteamError as exc:
        print(f"herdteam: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("herdteam: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
