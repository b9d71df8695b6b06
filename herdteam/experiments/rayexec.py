"""The Ray side of the executor (``--executor ray``): one Ray task per job.

Imported only by :func:`herdteam.experiments.executor.open_executor`, and only when Ray
is installed (the optional extra ``cluster``). The tasks run the same module-level job
functions as the local executor, with the same arguments; their results come back to
this process, where ``on_done`` writes them as each finishes, so what a sweep writes does
not depend on which node ran which job. Progress: the jobs put their units into a small
actor (:class:`_Tally`) that this process polls for the status line.

Every node must run the same code: before the first job, a task on every node with CPUs
compares its herdteam and fake_massim files (a digest) and its numpy version with this
process's, and a mismatch stops the sweep with one line instead of giving other numbers.
"""

from __future__ import annotations

import hashlib
import itertools
import logging
import os
import socket
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import ray
import ray.exceptions
from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

from herdteam.errors import ConfigError, HerdteamError
from herdteam.experiments.jobs import JobProgress, Sink

J = TypeVar("J")
R = TypeVar("R")

POLL_SECONDS = 0.5  # how often the status line and the finished jobs are looked at


@ray.remote(num_cpus=0)
class _Tally:
    """Units of work the jobs finished since the last :meth:`take` (the progress sink)."""

    def __init__(self) -> None:
        self.units = 0

    def put(self, units: int) -> None:
        self.units += units

    def take(self) -> int:
        units, self.units = self.units, 0
        return units


class _TallySink:
    """A job's :class:`~herdteam.experiments.jobs.Sink` on a worker: fire and forget."""

    def __init__(self, tally: Any) -> None:
        self.tally = tally

    def put(self, units: int) -> None:
        self.tally.put.remote(units)


def code_identity() -> tuple[str, str]:
    """A digest of the herdteam and fake_massim code and data this process imports, and
    numpy's version: what a job's numbers depend on beyond its inputs."""
    import numpy

    import fake_massim
    import herdteam

    digest = hashlib.sha256()
    for package in (herdteam, fake_massim):
        root = Path(package.__file__ or "").parent
        for path in sorted(root.rglob("*")):
            if path.is_file() and (path.suffix == ".py" or "data" in path.parts):
                digest.update(path.relative_to(root).as_posix().encode() + b"\0")
                digest.update(path.read_bytes())
    return digest.hexdigest()[:16], numpy.__version__


_remote_identity = ray.remote(num_cpus=0)(code_identity)


class RayExecutor:
    """Jobs as Ray tasks, at most ``jobs`` in flight (None: as many as Ray schedules)."""

    def __init__(self, jobs: int | None) -> None:
        self.jobs = jobs
        self._checked = False

    @classmethod
    @contextmanager
    def connect(cls, address: str | None, jobs: int | None) -> Iterator[RayExecutor]:
        """Connect to the cluster at ``address`` or start a local instance (``jobs``
        CPUs, default the cores); a connection made here is closed on the way out."""
        owned = not ray.is_initialized()
        if owned:
            _init(address, jobs)
        try:
            yield cls(jobs)
        finally:
            if owned:
                ray.shutdown()

    def run(
        self,
        jobs: Sequence[J],
        work: Callable[[J, Sink], R],
        on_done: Callable[[J, R], None],
        progress: JobProgress,
    ) -> None:
        try:
            if jobs:
                self._check_nodes()
                tally = _Tally.remote()  # type: ignore[attr-defined]
                try:
                    task = ray.remote(num_cpus=1)(work)
                    self._drive(task, _TallySink(tally), jobs, on_done, progress)
                finally:
                    ray.kill(tally)
        finally:
            progress.close()

    def _drive(
        self, task: Any, sink: _TallySink, jobs: Sequence[J], on_done: Callable[[J, R], None],
        progress: JobProgress,
    ) -> None:
        """Submit the jobs (at most ``self.jobs`` in flight), hand back each result."""
        waiting = iter(jobs)  # submitted in the sweep's order (seed-major for herding)
        pending: dict[Any, J] = {}

        def submit() -> None:
            room = len(jobs) if self.jobs is None else self.jobs - len(pending)
            for job in itertools.islice(waiting, max(0, room)):
                pending[task.remote(job, sink)] = job

        try:
            submit()
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=POLL_SECONDS)
                progress.put(ray.get(sink.tally.take.remote()))
                for ref in ready:
                    job = pending.pop(ref)
                    on_done(job, _result(ref))
                    progress.job_done()
                submit()
            progress.put(ray.get(sink.tally.take.remote()))
        finally:
            for ref in pending:  # Ctrl-C or a failed job: stop the jobs still running
                ray.cancel(ref, force=True)

    def _check_nodes(self) -> None:
        """Every node that takes jobs runs this process's code and numpy (once)."""
        if self._checked:
            return
        mine = code_identity()
        nodes = [n for n in ray.nodes() if n.get("Alive") and n["Resources"].get("CPU", 0) > 0]
        if not nodes:
            raise HerdteamError("the Ray cluster has no node with CPUs to run jobs on")
        checks = {
            _remote_identity.options(
                scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False)
            ).remote(): n
            for n in nodes
        }
        for ref, node in checks.items():
            theirs = tuple(ray.get(ref))
            if theirs != mine:
                raise ConfigError(
                    f"Ray node {node.get('NodeManagerAddress')} runs other code "
                    f"(herdteam files {theirs[0]}, numpy {theirs[1]}; here {mine[0]}, numpy "
                    f"{mine[1]}): install the same herdteam checkout on every node"
                )
        self._checked = True


def _probe(address: str) -> None:
    """Fail at once where nothing listens at HOST:PORT (Ray itself retries for minutes)."""
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or "://" in address:
        return  # 'auto', a ray:// client address: Ray finds out
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=10).close()
    except OSError as exc:
        raise HerdteamError(
            f"cannot reach the Ray cluster at {address} ({exc.strerror or exc}): is "
            "`ray start --head` running there, and is the port its GCS port (6379)?"
        ) from None


def _init(address: str | None, jobs: int | None) -> None:
    if address is not None:
        _probe(address)
    options: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": True}
    if address is None:
        # "local": a new instance of our own, even where `ray start` left one running
        options |= {"num_cpus": jobs or os.cpu_count() or 1, "include_dashboard": False}
    try:
        ray.init(address=address or "local", **options)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise HerdteamError(f"cannot reach {where}: {first}") from None


def _result(ref: Any) -> Any:
    """A finished job's result; a job's own error as it would be raised locally."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        if isinstance(exc.cause, HerdteamError):
            raise exc.cause from None  # bad input: one line, as without Ray
        raise  # a bug: the job's traceback (Ray's error is also of the job's error class)
    except ray.exceptions.RayError as exc:  # a worker or node died, an object was lost
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise HerdteamError(
            f"a job was lost on the Ray cluster ({type(exc).__name__}: {first}); "
            "rerun the command to resume"
        ) from None
