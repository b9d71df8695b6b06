"""The team's step logic (sans-I/O): one decision per step for the whole team.

A :class:`TeamCore` takes the team's sim-starts, perceptions and sim-ends (from any
driver), gathers each step's perceptions, hands the driver a :class:`Decision` to run
(the team view update and the policy's ``act``), and turns its outcome, or the lack of
one in time, into the actions to send. It owns no socket, thread or clock: ``clock`` is
injected (``time.monotonic`` live, a frozen clock in process, the recorded times on
replay), so every timing rule is tested without sleeping.

Timing, per step, on our own clock from the step's first perception (the request's
timeout is deadline minus timestamp, both on the server's clock, so skew does not matter):

- ``send_by = first + timeout * (1 - safety)``: every action is out by then;
- the gathering waits for the missing perceptions until ``send_by - think_ms``, and
  decides earlier only when every agent in the simulation has its perception;
- the policy's budget is ``min(max_budget_ms, send_by - now)``; past it the step's
  fallback (skip, or the agent's last move) is sent, the late result is dropped, and the
  next steps fall back while the policy is still busy;
- a perception for a step already decided gets its fallback at once.

Simulations: an agent's sim-start begins a new one unless it is the running one's, re-sent
after a reconnect (the same message, timestamp included). A restarted server repeats the
ids and starts its steps again at 0; taken for the old simulation, its steps would all
look like stragglers of steps already decided.

Seeds: the policy's generator for the team's k-th simulation (from 0) is
``default_rng([seed, k])`` (:func:`policy_rng`), whatever the driver.

Notes: after each ``act`` the decision collects the policy's notes on it
(:func:`herdteam.policy.notes_of`: each agent's behaviour, role, target and herd), and
each of the step's actions carries its agent's note when it differs from the last one
handed out for that agent in this simulation (``Send.note``; None: unchanged, a fallback,
or a policy that writes none). A policy with notes that leaves an agent out clears that
agent's note (an empty :class:`~herdteam.policy.AgentNote`). The drivers write the notes
where they record (session annotation lines, world log annotation records).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from herdteam.policy import AgentNote, TeamPolicy, notes_of
from herdteam.protocol.messages import Direction, Perception, RequestAction, SimEnd, SimStart
from herdteam.teamview import TeamView
from herdteam.typedconfig import check_ranges, in_range

log = logging.getLogger("herdteam.team")

Clock = Callable[[], float]
#: A note handed out: the agent, the step it was decided on, the note (see ``Send.note``).
NoteHook = Callable[[str, int, AgentNote], None]
NO_NOTE = AgentNote()  # nothing known: what an agent's note is before its first one
DEFAULT_TIMEOUT_MS = 1000.0  # when a request carries no usable deadline


def policy_rng(seed: int, simulation: int) -> np.random.Generator:
    """The one seed rule: the policy's generator for the team's ``simulation``-th game."""
    return np.random.default_rng([seed, simulation])


class Fallback(Enum):
    SKIP = "skip"
    LAST = "last"  # repeat the agent's last move


@dataclass(frozen=True, slots=True)
class TimingOptions:
    """The team file's ``[timing]`` table."""

    # keep this share of the step timeout as a reserve
    safety: float = field(default=0.35, metadata=in_range(0.0, 1.0, hi_open=True))
    # kept for the policy when the gathering waits for stragglers
    think_ms: float = field(default=200.0, metadata=in_range(0.0, lo_open=True))
    # never think longer than this per step
    max_budget_ms: float = field(default=1500.0, metadata=in_range(0.0, lo_open=True))
    fallback: Fallback = Fallback.SKIP

    def __post_init__(self) -> None:
        check_ranges(self, "timing")


@dataclass(frozen=True, slots=True)
class Send:
    """An action the driver must send now."""

    agent: str
    request_id: str
    direction: Direction
    fallback: bool = False
    step: int = -1  # the step it answers
    # the agent's note on this decision if it changed since its last one (module docstring)
    note: AgentNote | None = None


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
    fallbacks: int = 0  # actions sent because the policy was late, busy or failed
    late_perceptions: int = 0  # perceptions that came after the team decided
    missed_deadlines: int = 0  # actions handed out after the request's deadline
    # Per decided step. policy: TeamPolicy.act alone. view: TeamView.update. overhead:
    # from the moment the step could be decided (its last perception, or the end of the
    # gathering) to the actions handed to the driver, minus the policy: decoding, queue
    # hops, the team view and the thread hand-off. gather: first to last perception of
    # the step. overhead_cpu: CPU time of the same work (the driver's thread while
    # deciding plus the team view in the worker): beside the wall-clock overhead it shows
    # how much of a slow step was waiting for a core on a loaded machine.
    policy_seconds: list[float] = field(default_factory=list)
    overhead_cpu_seconds: list[float] = field(default_factory=list)
    view_seconds: list[float] = field(default_factory=list)
    overhead_seconds: list[float] = field(default_factory=list)
    gather_seconds: list[float] = field(default_factory=list)
    simulations: list[SimulationRecord] = field(default_factory=list)
    auth_failed: list[str] = field(default_factory=list)
    reconnects: int = 0


@dataclass(frozen=True, slots=True)
class Outcome:
    actions: Mapping[str, Direction]
    view_seconds: float
    policy_seconds: float
    view_cpu_seconds: float
    notes: Mapping[str, AgentNote] = field(default_factory=dict)  # notes_of(policy) after act


class Decision:
    """One step's thinking, for the driver to run inline or in a worker thread."""

    __slots__ = (
        "abandoned",
        "budget_end",
        "cpu_start",
        "perceptions",
        "policy",
        "ready",
        "step",
        "view",
    )

    def __init__(
        self,
        step: _Step,
        view: TeamView,
        perceptions: dict[str, Perception],
        policy: TeamPolicy,
        ready: float,
        budget_end: float,
    ) -> None:
        self.step = step
        self.view = view
        self.perceptions = perceptions
        self.policy = policy
        self.ready = ready  # when the step became decidable (clock time)
        self.budget_end = budget_end
        self.abandoned = False  # its fallbacks went out; the result will be dropped
        self.cpu_start = time.thread_time()

    @property
    def budget(self) -> float:
        return max(0.0, self.budget_end - self.ready)

    def run(self) -> Outcome:
        """The team view update and the policy, timed apart (any thread)."""
        t0, c0 = time.perf_counter(), time.thread_time()
        self.view.update(self.perceptions)
        t1, c1 = time.perf_counter(), time.thread_time()
        actions = self.policy.act(self.view, self.perceptions)
        t2 = time.perf_counter()
        try:
            notes = notes_of(self.policy)
        except Exception:  # an aid for viewers: never worth the step's actions
            log.exception("step %d: the policy's notes() failed", self.step.number)
            notes = {}
        return Outcome(actions, t1 - t0, t2 - t1, c1 - c0, notes)


@dataclass(slots=True)
class _Step:
    number: int
    first_arrival: float
    timeout_ms: float
    send_by: float
    gather_until: float
    requests: dict[str, tuple[RequestAction, float]] = field(default_factory=dict)
    last_arrival: float = 0.0
    decided: bool = False


class TeamCore:
    """The step logic of one team (see the module docstring)."""

    def __init__(
        self,
        agents: Sequence[str],
        policy: TeamPolicy,
        *,
        timing: TimingOptions | None = None,
        seed: int = 0,
        clock: Clock = time.monotonic,
        first_simulation: int = 0,
    ) -> None:
        self.agents = list(agents)
        self.policy = policy
        self.timing = timing or TimingOptions()
        self.seed = seed
        self.clock = clock
        self.stats = TeamStats()
        self.view: TeamView | None = None
        self.in_simulation = False
        self.step = -1  # the last decided step
        self.score = 0  # the score the last decided step perceived
        self._next_simulation = first_simulation
        # each step waits for these: every agent not known to be disconnected (and all
        # of them at a simulation's first step)
        self._active: set[str] = set(self.agents)
        self._joining: set[str] = set()  # connected during a step: wait from the next
        self._lost: set[str] = set()  # connection down (maybe reconnecting)
        self._pending: _Step | None = None
        self._thinking: Decision | None = None
        self._handed_out: Decision | None = None
        self._sends: list[Send] = []
        self._agent_sim: dict[str, int] = {}
        # the sim-start that began each agent's simulation, until its sim-end
        self._agent_start: dict[str, SimStart] = {}
        self._last: dict[str, Direction] = {}
        self._notes: dict[str, AgentNote] = {}  # the last note handed out per agent

    # --- inputs --------------------------------------------------------------------------

    def sim_started(self, agent: str, sim: SimStart) -> bool:
        """An agent's sim-start; True if it began a new team simulation.

        The first sim-start starts the team's simulation and the others join it. A
        reconnect gets the running simulation's sim-start again, byte for byte: that
        changes nothing. Any other sim-start for an agent already in the running
        simulation means that simulation is gone (a restarted server, whose ids and
        steps start again at 0; a sim-end lost with the connection): it ends, score
        unknown, and this one starts afresh. Ids alone cannot tell: a restart repeats
        them, and a real server's are per-account message counters."""
        if self._agent_start.get(agent) == sim and self._agent_sim.get(agent) == (
            self._next_simulation
        ):
            return False  # re-sent after a reconnect: carry on with the same simulation
        if self.in_simulation and self._agent_sim.get(agent) == self._next_simulation:
            log.warning(
                "%s: a new sim-start (id %s) in the running simulation: it ended unseen",
                agent,
                sim.sim_id,
            )
            self._end_simulation(None, None)
        new = not self.in_simulation
        if new:
            self._begin_simulation(sim)
        # per agent, which simulation its messages belong to: its sim-end, or a late
        # request, may come after another agent already started the next simulation
        self._agent_sim[agent] = self._next_simulation
        self._agent_start[agent] = sim
        return new

    def sim_ended(self, agent: str, end: SimEnd) -> None:
        """An agent's sim-end (the first ends the team's simulation)."""
        mine = self._agent_sim.get(agent)
        self._agent_start.pop(agent, None)  # a sim-start like the last one is a new game
        if self.in_simulation and mine == self._next_simulation:
            self._end_simulation(end.result.value, end.score)

    def agent_connected(self, agent: str) -> None:
        """The agent is logged in: wait for its perceptions, from the next step on if a
        step is being gathered (that step's request went to its old connection)."""
        pending = self._pending
        if pending is not None and not pending.decided:
            self._joining.add(agent)
        else:
            self._active.add(agent)
        self._lost.discard(agent)

    def agent_lost(self, agent: str) -> None:
        """The agent's connection is gone: do not wait for its perceptions."""
        self._active.discard(agent)
        self._joining.discard(agent)
        self._lost.add(agent)
        pending = self._pending
        if pending is not None and not pending.decided and self._all_in(pending):
            self._decide(pending)

    def perceived(self, agent: str, request: RequestAction, arrived: float | None = None) -> None:
        """An agent's request-action; ``arrived``: when its bytes came (default: now)."""
        if not self.in_simulation or self._agent_sim.get(agent) != self._next_simulation:
            return  # no simulation to act in (or it is over): nothing to answer with
        if arrived is None:
            arrived = self.clock()
        step = request.perception.step
        pending = self._pending
        if pending is not None and (
            step < pending.number or (step == pending.number and pending.decided)
        ):
            self.stats.late_perceptions += 1  # a straggler of a step already decided
            self._fallback(agent, request, arrived)
            return
        if pending is None or step > pending.number:
            if pending is not None and not pending.decided:
                self._decide(pending)  # a new step began: decide the old one now
            pending = self._new_step(step, request, arrived)
        if agent not in pending.requests:
            pending.requests[agent] = (request, arrived)
            pending.last_arrival = arrived
        if self._all_in(pending):
            self._decide(pending)

    def tick(self) -> None:
        """Let time pass: ends the gathering, enforces the budget (call at next_timer())."""
        now = self.clock()
        pending = self._pending
        if pending is not None and not pending.decided and now >= pending.gather_until:
            self._decide(pending)
        thinking = self._thinking
        if thinking is not None and not thinking.abandoned and now >= thinking.budget_end:
            thinking.abandoned = True
            log.warning(
                "step %d: the policy overran its budget; fallback sent", thinking.step.number
            )
            self._fallback_all(thinking.step)

    def completed(self, decision: Decision, outcome: Outcome | BaseException) -> None:
        """The driver ran ``decision``: its outcome, or the exception the policy raised."""
        if decision is self._thinking:
            self._thinking = None
        if decision.abandoned:
            return  # its fallbacks are out; the late result is dropped
        step = decision.step
        if isinstance(outcome, BaseException):
            log.error("step %d: the policy failed (%r); fallback sent", step.number, outcome)
            self._fallback_all(step)
            return
        stats = self.stats
        stats.decisions += 1
        notes = outcome.notes
        for agent, (request, arrived) in step.requests.items():
            direction = outcome.actions.get(agent, Direction.SKIP)
            note = self._changed_note(agent, notes) if notes else None
            self._send(agent, request, arrived, direction, fallback=False, note=note)
        now = self.clock()
        stats.policy_seconds.append(outcome.policy_seconds)
        stats.view_seconds.append(outcome.view_seconds)
        stats.overhead_seconds.append(max(0.0, now - decision.ready - outcome.policy_seconds))
        stats.gather_seconds.append(step.last_arrival - step.first_arrival)
        cpu = time.thread_time() - decision.cpu_start + outcome.view_cpu_seconds
        stats.overhead_cpu_seconds.append(cpu)
        self.step = step.number
        self.score = max((p.score for p in decision.perceptions.values()), default=self.score)

    # --- outputs -------------------------------------------------------------------------

    def take_sends(self) -> list[Send]:
        """The actions to send now, in order."""
        sends, self._sends = self._sends, []
        return sends

    def take_decision(self) -> Decision | None:
        """A decision to run now (then call :meth:`completed`), or None."""
        decision, self._handed_out = self._handed_out, None
        return decision

    def next_timer(self) -> float | None:
        """The clock time at which :meth:`tick` has something to do (None: nothing)."""
        times = []
        pending = self._pending
        if pending is not None and not pending.decided:
            times.append(pending.gather_until)
        thinking = self._thinking
        if thinking is not None and not thinking.abandoned:
            times.append(thinking.budget_end)
        return min(times) if times else None

    @property
    def busy(self) -> bool:
        """The policy is still thinking (maybe about a step already given up)."""
        return self._thinking is not None

    # --- the step logic ------------------------------------------------------------------

    def _begin_simulation(self, sim: SimStart) -> None:
        """A fresh start: the team view, step counters, pending steps and fallbacks.

        The simulation counts as running only once the policy has started: a policy that
        cannot (a Q-table file that does not fit, a sim-start it cannot play) leaves no
        running simulation without its record for the other agents' sim-starts to find."""
        self.view = TeamView(sim)
        self._pending = None
        # The first step waits for every agent, also those whose connection is down: after
        # a server restart all are reconnecting, and the first one's sim-start and
        # perception may be read before the others' logins. Those still down when that
        # step is decided are not waited for again until they log in.
        self._active = set(self.agents)
        self._joining.clear()
        self._last.clear()
        self._notes.clear()  # the viewers' notes start afresh in each simulation
        self.step, self.score = -1, 0
        self.policy.start(sim, list(self.agents), policy_rng(self.seed, self._next_simulation))
        self._next_simulation += 1
        self.stats.simulations.append(SimulationRecord(sim.sim_id, sim.opponent, sim.steps))
        self.in_simulation = True

    def _end_simulation(self, result: str | None, score: int | None) -> None:
        """The team's simulation is over (``score`` None: it ended unseen)."""
        self.in_simulation = False
        self._pending = None
        if self._thinking is not None:
            self._thinking.abandoned = True  # its simulation is over: drop its result
        record = self.stats.simulations[-1]
        record.result, record.score = result, score
        self.policy.end(score)

    def _new_step(self, number: int, request: RequestAction, arrived: float) -> _Step:
        deadline = request.perception.deadline
        timeout_ms = float(deadline - request.timestamp)
        if timeout_ms <= 0:
            timeout_ms = DEFAULT_TIMEOUT_MS
        t = self.timing
        send_by = arrived + timeout_ms * (1.0 - t.safety) / 1000.0
        gather_until = max(arrived, send_by - t.think_ms / 1000.0)
        step = _Step(number, arrived, timeout_ms, send_by, gather_until, last_arrival=arrived)
        self._pending = step
        self._active |= self._joining
        self._joining.clear()
        return step

    def _all_in(self, step: _Step) -> bool:
        return all(agent in step.requests for agent in self._active)

    def _decide(self, step: _Step) -> None:
        step.decided = True
        self._active -= self._lost
        view = self.view
        if view is None:
            return
        self.stats.steps += 1
        if self._thinking is not None:
            self._fallback_all(step)  # the last overrun is still thinking
            return
        now = self.clock()
        budget_end = min(now + self.timing.max_budget_ms / 1000.0, step.send_by)
        if budget_end <= now:
            log.warning("step %d: no time left to think; fallback sent", step.number)
            self._fallback_all(step)
            return
        # account order, not arrival order: the policy sees what every driver sees
        perceptions = {
            name: step.requests[name][0].perception for name in self.agents if name in step.requests
        }
        decision = Decision(step, view, perceptions, self.policy, now, budget_end)
        self._thinking = self._handed_out = decision

    def _send(
        self,
        agent: str,
        request: RequestAction,
        arrived: float,
        direction: Direction,
        *,
        fallback: bool,
        note: AgentNote | None = None,
    ) -> None:
        p = request.perception
        self._sends.append(Send(agent, p.request_id, direction, fallback, p.step, note))
        self._last[agent] = direction
        timeout_ms = p.deadline - request.timestamp
        if timeout_ms > 0 and (self.clock() - arrived) * 1000.0 > timeout_ms:
            self.stats.missed_deadlines += 1

    def _changed_note(self, agent: str, notes: Mapping[str, AgentNote]) -> AgentNote | None:
        """The agent's note if it differs from the last one handed out (and remember it)."""
        note = notes.get(agent, NO_NOTE)
        if note == self._notes.get(agent, NO_NOTE):
            return None
        self._notes[agent] = note
        return note

    def _fallback(self, agent: str, request: RequestAction, arrived: float) -> None:
        self.stats.fallbacks += 1
        if self.timing.fallback is Fallback.LAST:
            direction = self._last.get(agent, Direction.SKIP)
        else:
            direction = Direction.SKIP
        self._send(agent, request, arrived, direction, fallback=True)

    def _fallback_all(self, step: _Step) -> None:
        for agent, (request, arrived) in step.requests.items():
            self._fallback(agent, request, arrived)
