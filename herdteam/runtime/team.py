"""Runs a team of agent links with one policy: gathering, timing, fallbacks, results.

Per step the runner gathers the perceptions of the team's agents (the server sends them
within a few milliseconds of each other), folds them into the shared
:class:`~herdteam.teamview.TeamView`, and calls the policy once for the whole team in a
worker thread under a time budget derived from the request's deadline (measured on our
own clock from the arrival, so server clock skew does not matter). If the policy overruns
its budget, or an agent's perception arrives after the team has decided, that agent gets
its fallback action (skip, or its last move) in time instead. The policy itself never
sees a socket or a clock.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from herdteam.errors import AuthenticationFailed, ConnectError
from herdteam.policy import TeamPolicy
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.runtime.connection import (
    AgentLink,
    AuthFailedEvent,
    ByeEvent,
    LinkClosedEvent,
    LinkEvent,
    LinkOptions,
    RequestEvent,
    SimEndEvent,
    SimStartEvent,
)
from herdteam.teamview import TeamView

log = logging.getLogger("herdteam.runtime")


@dataclass(frozen=True, slots=True)
class TimingOptions:
    gather_ms: float = 60.0  # wait at most this long for the rest of a step's perceptions
    safety: float = 0.35  # keep this share of the step timeout as a reserve
    max_budget_ms: float = 1500.0  # never think longer than this per step
    fallback: str = "skip"  # or "last": repeat the agent's last move


@dataclass(slots=True)
class SimulationRecord:
    sim_id: str
    opponent: str
    steps: int
    result: str | None = None
    score: int | None = None


@dataclass(slots=True)
class TeamStats:
    steps: int = 0
    decisions: int = 0
    fallbacks: int = 0  # actions sent because the policy was late or busy
    late_perceptions: int = 0  # perceptions that came after the team decided
    missed_deadlines: int = 0  # actions we sent after the request's deadline
    # Per decided step. policy: TeamPolicy.act alone. view: TeamView.update (runtime).
    # overhead: from the moment the step could be decided (its last perception read, or
    # the gathering timeout) to the last action written, minus the policy: decoding, queue hops,
    # gathering, the team view, the thread hand-off and sending. gather: first to last
    # perception of the step (mostly the server writing them one after another).
    # overhead_cpu: CPU time of the same work (event-loop thread while deciding, plus the
    # team view in the worker): next to the wall-clock overhead it shows how much of a
    # slow step was waiting for a core on a loaded machine rather than our own work.
    policy_seconds: list[float] = field(default_factory=list)
    overhead_cpu_seconds: list[float] = field(default_factory=list)
    view_seconds: list[float] = field(default_factory=list)
    overhead_seconds: list[float] = field(default_factory=list)
    gather_seconds: list[float] = field(default_factory=list)
    simulations: list[SimulationRecord] = field(default_factory=list)
    auth_failed: list[str] = field(default_factory=list)
    reconnects: int = 0


@dataclass(slots=True)
class _Pending:
    step: int
    first_arrival: float
    timeout_ms: float
    requests: dict[str, RequestEvent] = field(default_factory=dict)
    decided: bool = False
    last_arrival: float = 0.0


ProgressFn = Callable[[str], None]
# actions, team-view seconds, policy seconds, team-view CPU seconds
_Outcome = tuple[dict[str, Direction], float, float, float]


class TeamRunner:
    """One team: its links, its policy and the step loop."""

    def __init__(
        self,
        accounts: Sequence[tuple[str, str]],
        policy: TeamPolicy,
        link_options: LinkOptions,
        *,
        timing: TimingOptions | None = None,
        seed: int = 0,
        record_dir: Path | None = None,
        progress: ProgressFn | None = None,
    ) -> None:
        self.policy = policy
        self.timing = timing or TimingOptions()
        self.agents = [name for name, _ in accounts]
        self.events: asyncio.Queue[LinkEvent] = asyncio.Queue()
        self.links = {
            name: AgentLink(
                name,
                password,
                self.events,
                link_options,
                record_dir / f"{name}.session.jsonl" if record_dir else None,
            )
            for name, password in accounts
        }
        self.seed = seed
        self.stats = TeamStats()
        self.progress = progress
        self._view: TeamView | None = None
        self._sim_running = False
        self._sim_count = 0
        self._pending: _Pending | None = None
        self._last: dict[str, Direction] = {}
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="policy")
        self._busy = False
        self._open_links = set(self.agents)

    async def run(self) -> TeamStats:
        """Play until every link is done (bye, auth failure, or given up)."""
        tasks = [asyncio.create_task(link.run()) for link in self.links.values()]
        try:
            while self._open_links:
                timeout = self._gather_timeout()
                if timeout is None or not self.events.empty():
                    event = await self.events.get()  # no wait_for: it makes a Task each time
                else:
                    try:
                        event = await asyncio.wait_for(self.events.get(), timeout)
                    except TimeoutError:
                        await self._decide(None)
                        continue
                await self._on_event(event)
        finally:
            for link in self.links.values():
                link.stop()
            for task in tasks:
                task.cancel()
            with contextlib.suppress(Exception):
                await asyncio.gather(*tasks, return_exceptions=True)
            self._executor.shutdown(wait=False, cancel_futures=True)
            self.stats.reconnects = sum(link.reconnects for link in self.links.values())
        if self.stats.auth_failed:
            raise AuthenticationFailed(", ".join(self.stats.auth_failed))
        if not any(link.ever_authenticated for link in self.links.values()):
            opts = next(iter(self.links.values())).options
            raise ConnectError(
                f"no agent could connect and log in to {opts.host}:{opts.port} "
                f"within {opts.give_up_after:.0f} s"
            )
        return self.stats

    def stop(self) -> None:
        for link in self.links.values():
            link.stop()
        self._open_links.clear()

    # --- events -------------------------------------------------------------------------

    async def _on_event(self, event: LinkEvent) -> None:
        if isinstance(event, RequestEvent):
            await self._on_request(event)
        elif isinstance(event, SimStartEvent):
            self._on_sim_start(event.sim)
        elif isinstance(event, SimEndEvent):
            self._on_sim_end(event)
        elif isinstance(event, AuthFailedEvent):
            self.stats.auth_failed.append(event.agent)
            log.error("the server rejected the credentials of account %r", event.agent)
            self.stop()
        elif isinstance(event, ByeEvent | LinkClosedEvent):
            self._open_links.discard(event.agent)

    def _on_sim_start(self, sim: SimStart) -> None:
        if self._sim_running:
            return  # another agent's copy, or a reconnect re-sending the running one
        self._sim_running = True
        self._sim_count += 1
        self._view = TeamView(sim)
        self._pending = None
        self._last.clear()
        rng = np.random.default_rng([self.seed, self._sim_count - 1])
        self.policy.start(sim, list(self.agents), rng)
        self.stats.simulations.append(SimulationRecord(sim.sim_id, sim.opponent, sim.steps))
        self._say(
            f"simulation {sim.sim_id} vs {sim.opponent or '(no opponent)'}: "
            f"{sim.gsizex}x{sim.gsizey}, "
            f"{sim.steps} steps"
        )

    def _on_sim_end(self, event: SimEndEvent) -> None:
        if not self._sim_running:
            return
        self._sim_running = False
        self._pending = None
        record = self.stats.simulations[-1]
        record.result, record.score = event.end.result.value, event.end.score
        self.policy.end(event.end.score)
        self._say(f"simulation {record.sim_id} ended: {record.result}, score {record.score}")

    async def _on_request(self, event: RequestEvent) -> None:
        p = event.request.perception
        pending = self._pending
        if pending is not None and p.step < pending.step:
            self.stats.late_perceptions += 1  # a straggler from a step already decided
            self._fallback(event)
            return
        if pending is not None and p.step == pending.step:
            if pending.decided:
                self.stats.late_perceptions += 1
                self._fallback(event)
                return
            if event.agent not in pending.requests:
                pending.requests[event.agent] = event
                pending.last_arrival = event.arrived
        else:
            if pending is not None and not pending.decided:
                await self._decide(None)  # a new step began: decide the old one now
            timeout_ms = float(p.deadline - event.request.timestamp)
            pending = _Pending(
                p.step, event.arrived, timeout_ms, {event.agent: event}, last_arrival=event.arrived
            )
            self._pending = pending
        if len(pending.requests) >= self._expected_agents():
            await self._decide(event.arrived)

    def _expected_agents(self) -> int:
        return sum(1 for name in self.agents if name in self._open_links)

    def _gather_timeout(self) -> float | None:
        pending = self._pending
        if pending is None or pending.decided:
            return None
        waited = time.monotonic() - pending.first_arrival
        return max(0.0, self.timing.gather_ms / 1000.0 - waited)

    # --- deciding -----------------------------------------------------------------------

    def _budget(self, pending: _Pending) -> float:
        timeout = pending.timeout_ms if pending.timeout_ms > 0 else 1000.0
        spent = (time.monotonic() - pending.first_arrival) * 1000.0
        ms = min(self.timing.max_budget_ms, timeout * (1.0 - self.timing.safety) - spent)
        return max(0.0, ms) / 1000.0

    async def _decide(self, ready: float | None) -> None:
        """Decide the pending step; ``ready``: when it became decidable (None: now)."""
        pending = self._pending
        if pending is None or pending.decided:
            return
        pending.decided = True
        view = self._view
        if view is None or not self._sim_running:
            return
        if ready is None:
            ready = time.monotonic()
        cpu = time.thread_time()
        # account order, not arrival order: the policy must see what in-process runs see
        requests = pending.requests
        perceptions = {
            name: requests[name].request.perception for name in self.agents if name in requests
        }
        self.stats.steps += 1
        if self._busy:
            self._fallback_all(pending)  # the last overrun is still thinking
            return
        outcome = await self._think_in_time(view, perceptions, self._budget(pending))
        if outcome is None:
            self._fallback_all(pending)
            return
        actions, view_seconds, policy_seconds, view_cpu = outcome
        self.stats.decisions += 1
        for name, ev in requests.items():
            self._send(ev, actions.get(name, Direction.SKIP))
        stats = self.stats
        stats.policy_seconds.append(policy_seconds)
        stats.view_seconds.append(view_seconds)
        stats.overhead_seconds.append(max(0.0, time.monotonic() - ready - policy_seconds))
        stats.gather_seconds.append(pending.last_arrival - pending.first_arrival)
        stats.overhead_cpu_seconds.append(time.thread_time() - cpu + view_cpu)
        if self.progress and pending.step % 50 == 0:
            score = max((p.score for p in perceptions.values()), default=0)
            self._say(f"  step {pending.step}: score {score}")

    async def _think_in_time(
        self, view: TeamView, perceptions: dict[str, Perception], budget: float
    ) -> _Outcome | None:
        """The policy's result from the worker thread within ``budget`` s, or None (late or
        failed: the caller sends fallbacks).

        Always a thread, even for a fast policy: run inline, a policy that is suddenly slow
        would block the loop past this step's deadline and keep the next step's request
        unread past that one's, which no timer can undo. The late result is dropped; the
        busy flag makes the next step fall back too while it still thinks.
        """
        self._busy = True
        loop = asyncio.get_running_loop()
        future = loop.run_in_executor(self._executor, self._think, view, perceptions)
        future.add_done_callback(self._not_busy)
        try:
            return await asyncio.wait_for(asyncio.shield(future), budget)
        except TimeoutError:
            log.warning("step %s: the policy overran its budget; fallback sent", self._step_no())
        except Exception:
            log.exception("step %s: the policy failed; fallback sent", self._step_no())
        return None

    def _step_no(self) -> str:
        return str(self._pending.step) if self._pending is not None else "?"

    def _think(self, view: TeamView, perceptions: dict[str, Perception]) -> _Outcome:
        """Runs in the worker thread: the team view update and the policy, timed apart."""
        t0, c0 = time.perf_counter(), time.thread_time()
        view.update(perceptions)
        t1, c1 = time.perf_counter(), time.thread_time()
        actions = self.policy.act(view, perceptions)
        return actions, t1 - t0, time.perf_counter() - t1, c1 - c0

    def _not_busy(self, _: object) -> None:
        self._busy = False

    def _send(self, event: RequestEvent, direction: Direction) -> None:
        p = event.request.perception
        link = self.links[event.agent]
        if link.send_action(p.request_id, direction):
            self._last[event.agent] = direction
            elapsed_ms = (time.monotonic() - event.arrived) * 1000.0
            if p.deadline > event.request.timestamp and elapsed_ms > (
                p.deadline - event.request.timestamp
            ):
                self.stats.missed_deadlines += 1

    def _fallback(self, event: RequestEvent) -> None:
        self.stats.fallbacks += 1
        if self.timing.fallback == "last":
            direction = self._last.get(event.agent, Direction.SKIP)
        else:
            direction = Direction.SKIP
        self._send(event, direction)

    def _fallback_all(self, pending: _Pending) -> None:
        for ev in pending.requests.values():
            self._fallback(ev)

    def _say(self, text: str) -> None:
        if self.progress is not None:
            self.progress(text)
