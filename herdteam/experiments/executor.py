"""The one experiment executor behind every sweep: local processes or a Ray cluster.

A sweep (herding seeds, goal-search trials, league games) is a list of jobs, each a
deterministic function of its inputs (every job carries its seeds). An :class:`Executor`
runs ``work(job, sink)`` for each job wherever it likes and calls ``on_done(job, result)``
in this process as each job finishes, so the runner writes that job's files at once and
an interrupted sweep resumes from them. Where a job ran never enters its result: the
same sweep gives the same files with ``--jobs 1``, ``--jobs 8`` or on a cluster.

* :class:`LocalExecutor`: this process (``jobs=1``) or ``jobs`` spawned processes
  (:func:`herdteam.experiments.jobs.run_jobs`).
* Ray (``--executor ray [--address HOST:PORT]``, :mod:`herdteam.experiments.rayexec`): one
  Ray task per job on a running cluster, or on a local instance bound to loopback when no
  address is given. Ray is the optional extra ``cluster``; it is imported only here.

:func:`open_executor` is the one way the CLI gets an executor: a context manager, so a
Ray connection is opened once per command (a goal search runs one sweep per method) and
closed however the command ends (Ctrl-C included).
"""

from __future__ import annotations

import enum
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Protocol, TypeVar

from herdteam.errors import ConfigError
from herdteam.experiments.jobs import JobProgress, Sink, WorkerPool, run_jobs

J = TypeVar("J")
R = TypeVar("R")

INSTALL_RAY = "--executor ray needs Ray: pip install 'herdteam[cluster]' (or pip install ray)"


class Executor(Protocol):
    def run(
        self,
        jobs: Sequence[J],
        work: Callable[[J, Sink], R],
        on_done: Callable[[J, R], None],
        progress: JobProgress,
    ) -> None:
        """Run ``work(job, sink)`` for every job (``work`` a module-level function);
        ``on_done(job, result)`` in this process as each finishes; closes ``progress``."""
        ...


class LocalExecutor:
    """This process (``workers`` 1) or ``workers`` spawned processes; with a ``pool``
    (:func:`open_executor` opens one) the same processes serve every sweep of a command."""

    def __init__(self, workers: int = 1, pool: WorkerPool | None = None) -> None:
        self.workers = pool.workers if pool is not None else workers
        self.pool = pool

    def run(
        self,
        jobs: Sequence[J],
        work: Callable[[J, Sink], R],
        on_done: Callable[[J, R], None],
        progress: JobProgress,
    ) -> None:
        run_jobs(jobs, work, on_done, progress, workers=self.workers, pool=self.pool)


#: One job at a time in this process: the runners' default when called as a library.
SERIAL = LocalExecutor(1)


class ExecutorKind(enum.Enum):
    LOCAL = "local"
    RAY = "ray"


@dataclass(frozen=True, slots=True)
class ExecutorSpec:
    """What the command line asked for: ``--executor``, ``--jobs``, ``--address``.

    ``jobs`` None means the default: this machine's cores for local processes, as many
    jobs at once as the cluster has CPUs for Ray. With Ray, ``jobs`` caps the jobs in
    flight (and sizes the local instance started when there is no ``address``).
    """

    kind: ExecutorKind = ExecutorKind.LOCAL
    jobs: int | None = None
    address: str | None = None

    def __post_init__(self) -> None:
        if self.jobs is not None and self.jobs < 1:
            raise ConfigError(f"--jobs {self.jobs}: at least one")
        if self.address is not None and self.kind is not ExecutorKind.RAY:
            raise ConfigError(f"--address {self.address}: only with --executor ray")
        if self.address is not None and not self.address.strip():
            raise ConfigError("--address: empty (HOST:PORT of the Ray head, or 'auto')")

    def local_workers(self, n_jobs: int) -> int:
        return max(1, min(self.jobs or os.cpu_count() or 1, n_jobs))


def is_loopback(address: str) -> bool:
    """``address`` (HOST:PORT) names this machine's loopback interface."""
    host = address.rpartition(":")[0].strip("[]") if ":" in address else address
    return host in ("localhost", "::1") or host.startswith("127.")


@contextmanager
def open_executor(spec: ExecutorSpec, n_jobs: int) -> Iterator[Executor]:
    """The executor ``spec`` asks for, for a command of at most ``n_jobs`` jobs."""
    if spec.kind is ExecutorKind.LOCAL:
        with WorkerPool(spec.local_workers(n_jobs)) as pool:
            yield LocalExecutor(pool=pool)
        return
    if spec.address is None or is_loopback(spec.address):
        # A local instance, or a cluster on this machine's loopback, stays on loopback:
        # before Ray is imported (it reads these once), keep it from replacing 127.0.0.1
        # by the machine's network address (which Ray does so that other machines can
        # reach it), and from reporting usage statistics.
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        from herdteam.experiments.rayexec import RayExecutor
    except ImportError as exc:
        if exc.name is not None and exc.name.split(".")[0] != "ray":
            raise
        raise ConfigError(INSTALL_RAY) from None
    with RayExecutor.connect(spec.address, spec.jobs) as executor:
        yield executor
