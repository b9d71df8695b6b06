"""Local job running and the one progress bar of every sweep (herding, goal search, league).

:func:`run_jobs` runs jobs in this process or in ``workers`` spawned processes (spawn: no
fork of a threaded parent) and hands each result to ``on_done`` in the parent, in the
order they finish, so the caller writes each job's files as soon as it is done and an
interrupted run resumes from what was written. A job reports progress in units (steps,
trials) through the sink it gets; :class:`JobProgress` shows units done of units planned,
jobs done, the rate and the ETA on one status line (:mod:`herdteam.progress`). The
runners do not call :func:`run_jobs` themselves: they get an executor
(:mod:`herdteam.experiments.executor`), local processes or a Ray cluster.
"""

from __future__ import annotations

import os
import queue as queue_mod
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol, TypeVar

from herdteam.progress import StatusLine

J = TypeVar("J")
R = TypeVar("R")


class Sink(Protocol):
    """Where a job puts the units of work it finished (a queue across processes)."""

    def put(self, units: int) -> None: ...


class JobProgress:
    """Units done of units planned, jobs done, rate and ETA, on one status line."""

    def __init__(
        self,
        total_units: int,
        done_jobs: int,
        total_jobs: int,
        *,
        unit: str = "steps",
        label: str = "",
        enabled: bool = True,
        line: StatusLine | None = None,
    ) -> None:
        self.total = max(1, total_units)
        self.done = 0
        self.jobs_done, self.jobs = done_jobs, total_jobs
        self.unit, self.label, self.enabled = unit, label, enabled
        self.started = time.monotonic()
        self.line = line or StatusLine()

    def put(self, units: int) -> None:
        """A job finished ``units`` more units (a :class:`Sink` in this process)."""
        self.done += units
        self._show()

    def job_done(self) -> None:
        self.jobs_done += 1
        self._show(force=True)

    def text(self) -> str:
        share = min(1.0, self.done / self.total)
        elapsed = time.monotonic() - self.started
        eta = f"{elapsed / share - elapsed:6.0f} s" if share > 0 else "     ? s"
        bar = "#" * int(share * 30)
        rate = self.done / max(elapsed, 1e-9)
        return (
            f"{self.label}[{bar:<30}] {share * 100:5.1f}%  jobs {self.jobs_done}/{self.jobs}  "
            f"{rate:7.0f} {self.unit}/s  eta {eta}"
        )

    def _show(self, force: bool = False) -> None:
        if self.enabled:
            self.line.update(self.text(), force=force)

    def close(self) -> None:
        if self.enabled:
            self.line.close()


def watch_parent(parent: int, every: float = 1.0) -> None:
    """In a worker: exit as soon as the process that started it is gone. A parent killed
    outright (SIGTERM, SIGKILL) cannot stop its pool, and orphaned workers would go on
    burning the cores on jobs nobody collects."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


class WorkerPool:
    """Worker processes and their progress queue, kept across several :func:`run_jobs`
    calls (a goal search's methods, a trainer's rounds: starting processes costs about a
    second each time). ``workers`` 1: no processes, the jobs run in this process."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.executor: ProcessPoolExecutor | None = None
        self.sink: Any = None
        self._manager: Any = None

    def __enter__(self) -> WorkerPool:
        if self.workers > 1:
            import multiprocessing
            from multiprocessing.managers import SyncManager

            ctx = multiprocessing.get_context("spawn")  # no fork of a threaded parent
            self._manager = SyncManager(ctx=ctx)
            self._manager.start(initializer=watch_parent, initargs=(os.getpid(),))
            self.sink = self._manager.Queue()
            self.executor = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=ctx,
                initializer=watch_parent, initargs=(os.getpid(),),
            )
        return self

    def __exit__(self, *exc: object) -> None:
        if self.executor is not None:
            if exc[0] is None:
                self.executor.shutdown(cancel_futures=True)
            else:  # Ctrl-C or a failed job: the jobs still running are abandoned
                _stop_pool(self.executor)
        if self._manager is not None:
            self._manager.shutdown()


def run_jobs(
    jobs: Sequence[J],
    work: Callable[[J, Sink], R],
    on_done: Callable[[J, R], None],
    progress: JobProgress,
    *,
    workers: int = 1,
    pool: WorkerPool | None = None,
) -> None:
    """Run ``work(job, sink)`` for every job; ``on_done(job, result)`` in this process.

    ``work`` must be a module-level function (it is pickled for the worker processes).
    ``pool``: processes to use (its size counts, not ``workers``); else new ones.
    """
    try:
        if pool is not None and pool.executor is not None and len(jobs) > 1:
            _run_in(pool.executor, pool.sink, jobs, work, on_done, progress)
            return
        if pool is not None or workers <= 1 or len(jobs) <= 1:
            for job in jobs:
                result = work(job, progress)
                on_done(job, result)
                progress.job_done()
            return
        with WorkerPool(min(workers, len(jobs))) as fresh:
            assert fresh.executor is not None
            _run_in(fresh.executor, fresh.sink, jobs, work, on_done, progress)
    finally:
        progress.close()


def _run_in(
    pool: ProcessPoolExecutor,
    sink: Any,
    jobs: Sequence[J],
    work: Callable[[J, Sink], R],
    on_done: Callable[[J, R], None],
    progress: JobProgress,
) -> None:
    pending: dict[Future[R], J] = {pool.submit(work, job, sink): job for job in jobs}
    try:
        while pending:
            finished, _ = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            _drain(sink, progress)
            for fut in finished:
                job = pending.pop(fut)
                on_done(job, fut.result())
                progress.job_done()
        _drain(sink, progress)
    except BaseException:
        _stop_pool(pool)  # now, not when the pool is closed: a shared pool stays open
        raise


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now: a SIGINT sent to this process alone (not to its process
    group, as a terminal's Ctrl-C is) would otherwise wait for every running job."""
    # ProcessPoolExecutor has no public way to end its workers before Python 3.14
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=5)


def _drain(sink: Any, progress: JobProgress) -> None:
    while True:
        try:
            units = sink.get_nowait()
        except queue_mod.Empty:
            return
        progress.put(int(units))
