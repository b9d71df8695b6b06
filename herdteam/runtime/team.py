"""The asyncio driver of a team: its links, the policy's worker thread, the core's timers.

Everything the team decides is decided by :class:`~herdteam.teamcore.team.TeamCore`;
this module only moves things: link events into the core, the core's decisions into a
worker thread (always a thread, even for a fast policy: run inline, a policy that is
suddenly slow would block the loop past the deadline and keep the next request unread),
the outcomes back, the core's actions out through the links (and the policy's notes on
them into the agents' recordings, as annotation lines), and a timer for the
core's next deadline. Nothing here waits with ``asyncio.wait_for``, whose cancellation
can be lost on Python 3.11: :meth:`TeamRunner.stop` is a flag and a wake-up, so a stop
(Ctrl-C) always ends :meth:`TeamRunner.run` within the links' closing time.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from herdteam.errors import AuthenticationFailed, ConnectError, HerdteamError
from herdteam.policy import TeamPolicy
from herdteam.runtime.connection import (
    AgentLink,
    LinkClosed,
    LinkDown,
    LinkEvent,
    LinkOptions,
    LinkUp,
    LinkWaiting,
)
from herdteam.teamcore.session import (
    Authenticated,
    AuthFailed,
    ByeReceived,
    Requested,
    SimEnded,
    SimStarted,
)
from herdteam.teamcore.team import (
    Decision,
    NoteHook,
    Outcome,
    SimulationRecord,
    TeamCore,
    TeamStats,
    TimingOptions,
)

__all__ = ["SimulationRecord", "TeamRunner", "TeamStats", "TeamStatus", "TimingOptions"]

log = logging.getLogger("herdteam.runtime")


@dataclass(frozen=True, slots=True)
class TeamStatus:
    """What a progress display shows about a running team."""

    accounts: int
    connected: int  # logged in now
    simulation: str | None  # the running simulation's id
    opponent: str
    step: int  # the last decided step (-1: none yet)
    steps: int  # the simulation's length
    score: int
    fallbacks: int
    waiting: str | None = None  # why no agent is connected yet (e.g. server not up)
    note: str | None = None  # something worth a line of its own


StatusFn = Callable[[TeamStatus], None]


class TeamRunner:
    """One team over TCP: its links, its core and the policy's worker thread."""

    def __init__(
        self,
        accounts: Sequence[tuple[str, str]],
        policy: TeamPolicy,
        link_options: LinkOptions,
        *,
        timing: TimingOptions | None = None,
        seed: int = 0,
        record_dir: Path | None = None,
        on_status: StatusFn | None = None,
        clock: Callable[[], float] = time.monotonic,
        on_note: NoteHook | None = None,
    ) -> None:
        """``on_note``: called with every note the core hands out (agent, step, note),
        after it went into the agent's recording (e.g. to write it into a world log)."""
        self.agents = [name for name, _ in accounts]
        self.clock = clock
        self.core = TeamCore(self.agents, policy, timing=timing, seed=seed, clock=clock)
        self.stats: TeamStats = self.core.stats
        self.links = {
            name: AgentLink(
                name,
                password,
                link_options,
                self._on_link_event,
                record_dir / f"{name}.session.jsonl" if record_dir else None,
                clock,
            )
            for name, password in accounts
        }
        self.on_status = on_status
        self.on_note = on_note
        self.interrupted = False
        self._open = set(self.agents)
        self._connected: set[str] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._done: asyncio.Future[None] | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._worker: _PolicyThread | None = None
        self._failure: BaseException | None = None

    async def run(self) -> TeamStats:
        """Play until every link is done (bye, auth failure, given up) or :meth:`stop`."""
        loop = self._loop = asyncio.get_running_loop()
        self._done = loop.create_future()
        self._worker = _PolicyThread(loop, self._on_outcome)
        tasks = [asyncio.create_task(link.run()) for link in self.links.values()]
        try:
            await self._done
        finally:
            self._shut_down()
            # the links close within a moment once stopped; never hang on one
            await asyncio.wait(tasks, timeout=2.0)
            for task in tasks:
                task.cancel()
            self.stats.reconnects = sum(link.reconnects for link in self.links.values())
        if self._failure is not None:
            raise self._failure
        if self.stats.auth_failed:
            raise AuthenticationFailed(", ".join(self.stats.auth_failed))
        if not self.interrupted and not any(
            link.ever_authenticated for link in self.links.values()
        ):
            opts = next(iter(self.links.values())).options
            raise ConnectError(
                f"no agent could connect and log in to {opts.host}:{opts.port} "
                f"within {opts.give_up_after:.0f} s"
            )
        return self.stats

    def stop(self) -> None:
        """End the run now (call it from the loop's thread, e.g. a loop signal handler)."""
        for link in self.links.values():
            link.stop()
        if self._done is not None and not self._done.done():
            self._done.set_result(None)

    def interrupt(self) -> None:
        """Ctrl-C: stop, and remember that the user asked for it."""
        self.interrupted = True
        self.stop()

    # --- moving things between the links, the core and the worker ------------------------

    def _on_link_event(self, agent: str, event: LinkEvent, arrived: float) -> None:
        try:
            self._feed(agent, event, arrived)
            self._flush()
        except HerdteamError as exc:  # e.g. a Q-table file the policy cannot load
            self._fail(exc)
        except Exception as exc:  # a bug: stop and show it
            log.exception("%s: unexpected error", agent)
            self._fail(exc)

    def _feed(self, agent: str, event: LinkEvent, arrived: float) -> None:
        core = self.core
        if isinstance(event, Requested):
            core.perceived(agent, event.request, arrived)
            return  # the busiest path: no status update per perception
        if isinstance(event, SimStarted):
            running = self.stats.simulations[-1] if core.in_simulation else None
            if core.sim_started(agent, event.sim):
                if running is not None:
                    self._say(
                        f"simulation {running.sim_id} ended unseen: a new one started "
                        "(the server restarted?)"
                    )
                sim = event.sim
                self._say(
                    f"simulation {sim.sim_id} vs {sim.opponent or '(no opponent)'}: "
                    f"{sim.gsizex}x{sim.gsizey}, {sim.steps} steps"
                )
        elif isinstance(event, SimEnded):
            if core.in_simulation:
                core.sim_ended(agent, event.end)
                record = self.stats.simulations[-1]
                self._say(
                    f"simulation {record.sim_id} ended: {record.result}, score {record.score}"
                )
        elif isinstance(event, Authenticated):
            self._connected.add(agent)
            core.agent_connected(agent)
            self._status()
        elif isinstance(event, LinkDown):
            self._connected.discard(agent)
            core.agent_lost(agent)
            self._status()
        elif isinstance(event, LinkWaiting):
            core.agent_lost(agent)
            if not self._connected:
                self._status(waiting=f"{event.reason}; retrying in {event.retry_in:.1f} s")
        elif isinstance(event, ByeReceived):
            self.stop()  # the server ends the match for everyone: no link reconnects
        elif isinstance(event, AuthFailed):
            self.stats.auth_failed.append(agent)
            log.error("the server rejected the credentials of account %r", agent)
            self.stop()
        elif isinstance(event, LinkClosed):
            self._connected.discard(agent)
            core.agent_lost(agent)
            self._open.discard(agent)
            if not self._open:
                self.stop()
        elif isinstance(event, LinkUp):
            pass

    def _flush(self) -> None:
        """Send the core's actions (recording their notes), start its decision, arm its
        next timer."""
        core = self.core
        for send in core.take_sends():
            link = self.links[send.agent]
            link.send_action(send.request_id, send.direction)
            if send.note is not None:
                link.annotate(send.step, send.note)
                if self.on_note is not None:
                    self.on_note(send.agent, send.step, send.note)
        decision = core.take_decision()
        if decision is not None and self._worker is not None:
            self._worker.submit(decision)
        self._arm_timer()

    def _arm_timer(self) -> None:
        when = self.core.next_timer()
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if when is not None and self._loop is not None:
            self._timer = self._loop.call_later(max(0.0, when - self.clock()), self._on_timer)

    def _on_timer(self) -> None:
        self._timer = None
        self.core.tick()
        self._flush()

    def _on_outcome(self, decision: Decision, outcome: Outcome | BaseException) -> None:
        before = self.core.step
        self.core.completed(decision, outcome)
        self._flush()
        if self.core.step != before:
            self._status()

    def _fail(self, exc: BaseException) -> None:
        if self._failure is None:
            self._failure = exc
        self.stop()

    def _shut_down(self) -> None:
        for link in self.links.values():
            link.stop()
        if self._timer is not None:
            self._timer.cancel()
        if self._worker is not None:
            self._worker.close()

    # --- progress ------------------------------------------------------------------------

    def _status(self, *, waiting: str | None = None, note: str | None = None) -> None:
        if self.on_status is None:
            return
        core = self.core
        sim = self.stats.simulations[-1] if core.in_simulation and self.stats.simulations else None
        self.on_status(
            TeamStatus(
                accounts=len(self.agents),
                connected=len(self._connected),
                simulation=sim.sim_id if sim else None,
                opponent=sim.opponent if sim else "",
                step=core.step,
                steps=sim.steps if sim else 0,
                score=core.score,
                fallbacks=self.stats.fallbacks,
                waiting=waiting,
                note=note,
            )
        )

    def _say(self, text: str) -> None:
        self._status(note=text)


class _PolicyThread:
    """The policy's worker: a daemon thread, so a stuck policy never holds up an exit."""

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        on_done: Callable[[Decision, Outcome | BaseException], None],
    ) -> None:
        self._loop = loop
        self._on_done = on_done
        self._jobs: queue.SimpleQueue[Decision | None] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None

    def submit(self, decision: Decision) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._serve, name="policy", daemon=True)
            self._thread.start()
        self._jobs.put(decision)

    def close(self) -> None:
        self._jobs.put(None)

    def _serve(self) -> None:
        last_step = -1
        while (decision := self._jobs.get()) is not None:
            outcome: Outcome | BaseException
            try:
                outcome = decision.run()
            except Exception as exc:
                outcome = exc
            with contextlib.suppress(RuntimeError):  # the loop is closed: nobody waits
                self._loop.call_soon_threadsafe(self._on_done, decision, outcome)
            if decision.step.number <= last_step or last_step < 0:
                freeze_heap()  # a simulation's first decision: its state now exists
            last_step = decision.step.number


def freeze_heap() -> None:
    """Collect once, then move every object alive into the collector's permanent
    generation (``gc.freeze``). A full collection walks the whole heap: on contest100 one
    that fell inside a decision took 36-49 ms (the rest take a few). Frozen, the world, the
    tables and the modules are no longer walked; only what the game adds is. Run between
    decisions, after the one that built a simulation's state."""
    gc.collect()
    gc.freeze()
