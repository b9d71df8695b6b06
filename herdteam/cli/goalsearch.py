"""``herdteam experiment goal-search``: the parser and the handler (wiring only).

``herdteam plot DIR`` draws goal-search results through
:func:`herdteam.experiments.goalsearch.plots.plot_goal_search`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from herdteam.cli.executor import add_executor_arguments, executor_spec
from herdteam.errors import ConfigError
from herdteam.experiments.executor import open_executor
from herdteam.experiments.folders import GOAL_SEARCH, GOAL_SEARCH_SWEEP, claim_folder
from herdteam.experiments.goalsearch.config import GoalSearchConfig
from herdteam.experiments.goalsearch.configfile import load_config
from herdteam.experiments.goalsearch.methods import Method
from herdteam.experiments.goalsearch.runner import RunSpec, run_experiment
from herdteam.experiments.goalsearch.sweep import load_sweep, write_sweep_marker
from herdteam.files import make_out_folder

__all__ = ["add_goal_search_parser"]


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
    add_executor_arguments(p, jobs_help="worker processes (default 1)")
    p.add_argument("--seed", type=int, default=2024, help="base seed (trial k uses [seed, k])")
    p.add_argument(
        "--config",
        type=Path,
        action="append",
        default=[],
        help="TOML file(s) overriding the built-in defaults, applied in order "
        "(the defaults equal configs/goalsearch-fig15.toml + configs/goalsearch-ref2.toml)",
    )
    p.add_argument(
        "--sweep",
        type=Path,
        metavar="FILE",
        help="run every point of the sweep grid in FILE (e.g. configs/goalsearch-ref2-sweep.toml)"
        " over the config, each into OUT/<point name>/",
    )
    p.add_argument(
        "--point",
        action="append",
        default=[],
        metavar="NAME",
        help="with --sweep: run only this point (repeatable), "
        "e.g. dist_threshold=0.1,replay_steps=5",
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
    if args.episodes < 1 or args.trials < 1 or (args.jobs is not None and args.jobs < 1):
        raise ConfigError("--episodes, --trials and --jobs must be >= 1")
    if args.seed < 0:  # numpy's seeds are >= 0: fail before any trial runs
        raise ConfigError(f"--seed {args.seed}: seeds are >= 0")
    where = executor_spec(args, local_jobs=1)
    cfg = load_config(*args.config)
    folders = _folders(args, cfg)
    with open_executor(where, args.trials) as executor:
        for out, point_cfg in folders:
            for m in _methods(args.method):
                spec = RunSpec(m, args.episodes, args.trials, args.seed, point_cfg)
                path = run_experiment(spec, out, executor, progress=not args.no_progress)
                print(path)
    return 0


def _folders(
    args: argparse.Namespace, cfg: GoalSearchConfig
) -> list[tuple[Path, GoalSearchConfig]]:
    """(output folder, config) to run: OUT itself, or one folder per sweep point."""
    if args.sweep is None:
        if args.point:
            raise ConfigError("--point needs --sweep")
        _check_out(args.out, GOAL_SEARCH)
        return [(args.out, cfg)]
    _check_out(args.out, GOAL_SEARCH_SWEEP)
    sweep = load_sweep(args.sweep)
    points = sweep.points(cfg)
    names = [p.name for p in points]
    unknown = [n for n in args.point if n not in names]
    if unknown:
        raise ConfigError(f"--point {unknown[0]}: not a point of {args.sweep} ({', '.join(names)})")
    write_sweep_marker(args.out, sweep, points)
    chosen = [p for p in points if not args.point or p.name in args.point]
    return [(args.out / p.name, p.config) for p in chosen]


def _check_out(out: Path, kind: str) -> None:
    """Before any worker starts: ``out`` is writable and holds no other kind of run."""
    claim_folder(out, kind)
    make_out_folder(out)
