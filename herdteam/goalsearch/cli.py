"""Command line of the goal-search experiment.

For ``herdteam.cli``: :func:`add_goal_search_parser` adds ``goal-search`` under
``herdteam experiment`` (its ``func`` default takes the parsed namespace and returns an
exit code), and :func:`plot_goal_search` is what ``herdteam plot DIR`` calls when
:func:`is_goal_search_dir` says DIR holds goal-search results. Standalone::

    python -m herdteam.goalsearch.cli experiment goal-search --method proposed --out DIR
    python -m herdteam.goalsearch.cli plot DIR
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from herdteam.errors import HerdteamError
from herdteam.goalsearch.configfile import load_config
from herdteam.goalsearch.methods import Method
from herdteam.goalsearch.runner import (
    RunSpec,
    is_goal_search_dir,
    load_summaries,
    run_experiment,
)

__all__ = ["add_goal_search_parser", "is_goal_search_dir", "main", "plot_goal_search"]


def add_goal_search_parser(experiment_subparsers: Any) -> argparse.ArgumentParser:
    """Add ``goal-search`` to the ``herdteam experiment`` subparsers."""
    p: argparse.ArgumentParser = experiment_subparsers.add_parser(
        "goal-search",
        help="cooperative goal search (paper Fig. 15-18, Tables 4-6)",
        description="Average steps to goal per agent per episode over trials, as CSV/JSON.",
    )
    p.add_argument(
        "--method",
        action="append",
        choices=[m.value for m in Method] + ["all"],
        help="method to run (repeatable; 'all' = every method); default: proposed",
    )
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--seed", type=int, default=2024, help="base seed (trial k uses [seed, k])")
    p.add_argument(
        "--config",
        type=Path,
        action="append",
        default=[],
        help="TOML file(s) overriding the built-in defaults, applied in order "
        "(the defaults equal configs/goalsearch-fig15.toml + configs/goalsearch-ref2.toml)",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=_run_goal_search)
    return p


def _methods(names: list[str] | None) -> list[Method]:
    if not names:
        return [Method.PROPOSED]
    if "all" in names:
        return list(Method)
    return list(dict.fromkeys(Method(n) for n in names))


def _run_goal_search(args: argparse.Namespace) -> int:
    if args.episodes < 1 or args.trials < 1 or args.jobs < 1:
        print("error: --episodes, --trials and --jobs must be >= 1", file=sys.stderr)
        return 2
    cfg = load_config(*args.config)
    for m in _methods(args.method):
        spec = RunSpec(m, args.episodes, args.trials, args.seed, cfg)
        path = run_experiment(spec, args.out, jobs=args.jobs, progress=not args.no_progress)
        print(path)
    return 0


def plot_goal_search(dir: Path) -> list[Path]:
    """Figs. 16-18 and the layout into DIR, plus DIR/goalsearch-tables.md; returns paths."""
    from herdteam.goalsearch.plots import config_of, plot_agents, plot_layout, tables_markdown

    summaries = load_summaries(dir)
    if not summaries:
        raise HerdteamError(f"{dir}: no goal-search results (*-steps.json) to plot")
    tables = dir / "goalsearch-tables.md"
    tables.write_text(tables_markdown(summaries))
    paths = plot_agents(summaries, dir)
    env = config_of(next(iter(summaries.values()))).env
    paths.append(plot_layout(env, dir / "goalsearch-layout.png"))
    return [*paths, tables]


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m herdteam.goalsearch.cli")
    sub = parser.add_subparsers(dest="command", required=True)
    exp = sub.add_parser("experiment", help="run an experiment")
    add_goal_search_parser(exp.add_subparsers(dest="experiment", required=True))
    plot = sub.add_parser("plot", help="figures and tables of a results directory")
    plot.add_argument("dir", type=Path)
    plot.set_defaults(func=lambda a: _plot(a.dir))
    return parser


def _plot(dir: Path) -> int:
    for p in plot_goal_search(dir):
        print(p)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except HerdteamError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
