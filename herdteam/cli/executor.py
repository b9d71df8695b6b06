"""The executor options every sweep command shares: ``--jobs``, ``--executor``, ``--address``.

Each command keeps its own ``--jobs`` default (the cores for herding and the league, one
process for the goal search); :func:`executor_spec` turns the three options into an
:class:`~herdteam.experiments.executor.ExecutorSpec` for
:func:`~herdteam.experiments.executor.open_executor`.
"""

from __future__ import annotations

import argparse

from herdteam.experiments.executor import ExecutorKind, ExecutorSpec


def add_executor_arguments(p: argparse.ArgumentParser, *, jobs_help: str) -> None:
    p.add_argument("--jobs", type=int, default=None, help=jobs_help)
    p.add_argument(
        "--executor",
        choices=[k.value for k in ExecutorKind],
        default=ExecutorKind.LOCAL.value,
        help="where the jobs run: local processes (default) or a Ray cluster (needs the "
        "'cluster' extra; --jobs then caps the jobs at once, default the cluster's CPUs)",
    )
    p.add_argument(
        "--address",
        metavar="HOST:PORT",
        help="with --executor ray: the cluster's head node (HOST:6379, or 'auto' for a "
        "cluster started on this machine); default: start a local Ray instance on loopback",
    )


def add_batch_argument(p: argparse.ArgumentParser) -> None:
    """``--batch G``: G games per worker at once (the learning team and the world as
    arrays with the game first); a game's result does not depend on G."""
    p.add_argument(
        "--batch",
        type=_positive,
        default=16,
        metavar="G",
        help="games each worker plays at once (default 16; 1: one at a time); the results "
        "do not depend on it",
    )


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def executor_spec(args: argparse.Namespace, *, local_jobs: int | None = None) -> ExecutorSpec:
    """The executor the options ask for (a bad combination: a one-line ConfigError).

    ``local_jobs``: the command's default ``--jobs`` for local processes (None: the
    cores); on Ray the default is always the cluster's CPUs."""
    kind = ExecutorKind(args.executor)
    jobs = args.jobs
    if jobs is None and kind is ExecutorKind.LOCAL:
        jobs = local_jobs
    return ExecutorSpec(kind, jobs, args.address)
