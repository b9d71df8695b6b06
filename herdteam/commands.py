"""Registration of the subcommands beyond ``replay`` (run, match, experiment, plot).

Kept apart from :mod:`herdteam.cli` so each layer's command code lives with its layer;
the handlers import their layer lazily, which keeps ``herdteam --help`` fast and lets
optional extras (matplotlib) be missing until used.
"""

from __future__ import annotations

import argparse
from typing import Any


def _not_built(name: str) -> Any:
    def handler(args: argparse.Namespace) -> int:
        from herdteam.errors import HerdteamError

        raise HerdteamError(f"'herdteam {name}' is not built yet")

    return handler


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    for name, text in (
        ("run", "play a match against a MASSIM 2008 server"),
        ("match", "a local match against the bundled fake server"),
        ("experiment", "run the paper's experiments"),
        ("plot", "plot experiment results"),
    ):
        p = sub.add_parser(name, help=text)
        p.set_defaults(func=_not_built(name))
