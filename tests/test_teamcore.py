"""The sans-I/O team core on an injected clock: gathering, budgets, fallbacks, sessions."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pytest

from herdteam.errors import FrameTooLarge, LocalProtocolError
from herdteam.protocol.codec import encode
from herdteam.protocol.framing import frame
from herdteam.protocol.messages import (
    AuthResponse,
    AuthResult,
    Bye,
    Content,
    Direction,
    Perception,
    RequestAction,
    SimEnd,
    SimResult,
    SimStart,
)
from herdteam.teamcore.session import (
    Authenticated,
    BadFrame,
    ByeReceived,
    ClientSession,
    Ignored,
    Requested,
    SimEnded,
    SimStarted,
    State,
)
from herdteam.teamcore.team import Fallback, TeamCore, TimingOptions, policy_rng
from herdteam.teamview import TeamView

AGENTS = [f"a{i}" for i in range(1, 7)]
SIM = SimStart("0", "bot", 700, 70, 70, 0, 14, 55, 69, 17)


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Scripted:
    """Moves every agent east and counts its calls; remembers the seeds it got."""

    name = "scripted"

    def __init__(self) -> None:
        self.calls: list[list[str]] = []
        self.rngs: list[float] = []
        self.ends: list[int | None] = []

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self.rngs.append(float(rng.random()))

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        self.calls.append(list(perceptions))
        return {name: Direction.EAST for name in perceptions}

    def end(self, score: int | None) -> None:
        self.ends.append(score)


def request(step: int, timeout_ms: int = 4000, rid: str | None = None) -> RequestAction:
    p = Perception.build(
        step=step,
        request_id=rid or str(step + 1),
        deadline=1_000_000 + timeout_ms,
        posx=5,
        posy=5,
        score=step,
        xs=[5, 6],
        ys=[5, 5],
        contents=[int(Content.ALLY), int(Content.EMPTY)],
    )
    return RequestAction(p, 1_000_000)


def started(**timing: object) -> tuple[TeamCore, Scripted, Clock]:
    clock, policy = Clock(), Scripted()
    core = TeamCore(AGENTS, policy, timing=TimingOptions(**timing), clock=clock)  # type: ignore[arg-type]
    for agent in AGENTS:
        core.sim_started(agent, SIM)
    return core, policy, clock


def run_decision(core: TeamCore) -> None:
    decision = core.take_decision()
    assert decision is not None
    core.completed(decision, decision.run())


def test_the_gathering_waits_for_a_straggler_as_long_as_the_deadline_allows() -> None:
    core, policy, clock = started()
    for agent in AGENTS[:5]:
        core.perceived(agent, request(0), clock.now)
    assert core.take_decision() is None
    # timeout 4 s, 35 % reserve, 200 ms kept for thinking: wait until 2.4 s after the first
    assert core.next_timer() == pytest.approx(clock.now + 2.4)
    clock.now += 1.1  # the real server's worst spread: far beyond the old 60 ms window
    core.tick()
    assert core.take_decision() is None
    core.perceived("a6", request(0), clock.now)
    run_decision(core)
    assert policy.calls == [AGENTS]
    sends = core.take_sends()
    assert [s.agent for s in sends] == AGENTS and not any(s.fallback for s in sends)
    assert core.stats.fallbacks == 0 and core.stats.gather_seconds == [pytest.approx(1.1)]


def test_it_decides_at_once_when_every_perception_is_in() -> None:
    core, policy, clock = started()
    for agent in reversed(AGENTS):  # arrival order does not matter: account order does
        core.perceived(agent, request(0), clock.now)
    assert core.next_timer() is not None  # the budget's end
    run_decision(core)
    assert policy.calls == [AGENTS]
    assert core.next_timer() is None


def test_a_missing_perception_ends_the_gathering_and_gets_a_fallback_when_late() -> None:
    core, policy, clock = started()
    for agent in AGENTS[:5]:
        core.perceived(agent, request(0), clock.now)
    clock.now += 2.4
    core.tick()
    run_decision(core)
    assert policy.calls == [AGENTS[:5]]
    assert len(core.take_sends()) == 5
    clock.now += 0.05
    core.perceived("a6", request(0), clock.now)
    (late,) = core.take_sends()
    assert (late.agent, late.direction, late.fallback) == ("a6", Direction.SKIP, True)
    assert core.stats.late_perceptions == 1


def test_the_budget_is_enforced_and_the_next_step_falls_back_while_busy() -> None:
    core, policy, clock = started(max_budget_ms=500.0)
    for agent in AGENTS:
        core.perceived(agent, request(0), clock.now)
    slow = core.take_decision()
    assert slow is not None and slow.budget == pytest.approx(0.5)
    clock.now += 0.5
    core.tick()  # the policy overran: fallbacks for everyone, in time
    sends = core.take_sends()
    assert len(sends) == 6 and all(s.fallback for s in sends)
    for agent in AGENTS:  # the next step while the policy still thinks about step 0
        core.perceived(agent, request(1), clock.now)
    assert core.take_decision() is None
    assert all(s.fallback for s in core.take_sends())
    core.completed(slow, slow.run())  # the late result is dropped
    assert core.take_sends() == [] and not core.busy
    assert core.stats.fallbacks == 12 and core.stats.decisions == 0


def test_a_new_step_decides_the_old_one_and_fallback_last_repeats_the_last_move() -> None:
    core, policy, clock = started(fallback=Fallback.LAST, max_budget_ms=100.0)
    for agent in AGENTS:
        core.perceived(agent, request(0), clock.now)
    run_decision(core)
    assert {s.direction for s in core.take_sends()} == {Direction.EAST}
    core.perceived("a1", request(1), clock.now)
    core.perceived("a1", request(2), clock.now)  # step 2 begins: step 1 is decided now
    decision = core.take_decision()
    assert decision is not None and list(decision.perceptions) == ["a1"]
    clock.now += 0.1
    core.tick()  # overran: a1 repeats its last move
    (send,) = core.take_sends()
    assert (send.direction, send.fallback) == (Direction.EAST, True)


def test_a_lost_agent_is_not_waited_for_and_a_reconnected_one_joins_next_step() -> None:
    core, policy, clock = started()
    core.agent_lost("a6")
    for agent in AGENTS[:5]:
        core.perceived(agent, request(0), clock.now)
    run_decision(core)  # no wait for a6
    core.perceived("a1", request(1), clock.now)
    core.agent_connected("a6")  # mid-step: its step-1 request went to the old connection
    for agent in AGENTS[1:5]:
        core.perceived(agent, request(1), clock.now)
    run_decision(core)
    for agent in AGENTS[:5]:
        core.perceived(agent, request(2), clock.now)
    assert core.take_decision() is None  # from step 2 on, a6 is waited for again


def test_no_time_left_means_fallbacks_at_once() -> None:
    core, policy, clock = started()
    core.perceived("a1", request(0, timeout_ms=100), clock.now)
    clock.now += 0.07  # past send_by = 65 ms
    core.tick()
    assert core.take_decision() is None
    assert [s.fallback for s in core.take_sends()] == [True]


def test_one_seed_rule_and_a_sim_end_of_the_previous_simulation_is_ignored() -> None:
    clock, policy = Clock(), Scripted()
    core = TeamCore(["a1", "a2"], policy, seed=9, clock=clock)
    core.sim_started("a1", SIM)
    core.sim_started("a2", SIM)
    for agent in ("a1", "a2"):
        core.perceived(agent, request(0), clock.now)
    run_decision(core)
    core.take_sends()
    core.sim_ended("a1", SimEnd(4, SimResult.WIN))
    core.sim_started("a1", SIM)  # a1 is in the next simulation before a2's sim-end comes
    core.sim_ended("a2", SimEnd(4, SimResult.WIN))
    assert core.in_simulation  # a2's sim-end belongs to the simulation already over
    core.perceived("a2", request(5), clock.now)  # and so does a late request of a2's
    assert core.take_sends() == [] and core.take_decision() is None
    core.sim_started("a2", SIM)
    for agent in ("a1", "a2"):
        core.perceived(agent, request(0), clock.now)
    run_decision(core)
    core.sim_ended("a2", SimEnd(7, SimResult.LOSE))
    assert policy.rngs == [float(policy_rng(9, k).random()) for k in (0, 1)]
    assert policy.ends == [4, 7] and len(policy.calls) == 2
    assert [r.score for r in core.stats.simulations] == [4, 7]


def test_timing_options_are_checked() -> None:
    from herdteam.errors import ConfigError

    with pytest.raises(ConfigError, match="safety"):
        TimingOptions(safety=1.5)
    with pytest.raises(ConfigError, match="think_ms"):
        TimingOptions(think_ms=0)


# --- the client session ----------------------------------------------------------------


def wire(msg: object) -> bytes:
    return frame(encode(msg))  # type: ignore[arg-type]


def test_session_states_from_login_to_bye() -> None:
    s = ClientSession("a1", "pw")
    assert s.state is State.CONNECTING and b"a1" in s.hello()
    with pytest.raises(LocalProtocolError):
        s.hello()
    with pytest.raises(LocalProtocolError, match="not authenticated"):
        s.send_action("1", Direction.EAST)
    (ev,) = s.receive_data(wire(AuthResponse(AuthResult.OK, 1)))
    assert isinstance(ev, Authenticated) and s.state is State.AUTHENTICATED
    events = s.receive_data(wire(SIM) + wire(request(0)))
    assert [type(e) for e in events] == [SimStarted, Requested]
    assert s.state is State.IN_SIMULATION
    with pytest.raises(LocalProtocolError, match="no open request '7'"):
        s.send_action("7", Direction.EAST)
    assert s.send_action("1", Direction.EAST).endswith(b"\x00")
    with pytest.raises(LocalProtocolError):  # one answer per request
        s.send_action("1", Direction.WEST)
    (end,) = s.receive_data(wire(SimEnd(3, SimResult.WIN, 5)))
    assert isinstance(end, SimEnded) and s.state is State.BETWEEN_SIMULATIONS
    (bye,) = s.receive_data(wire(Bye(6)))
    assert isinstance(bye, ByeReceived) and s.state is State.CLOSED
    with pytest.raises(LocalProtocolError, match="closed"):
        s.send_action("1", Direction.EAST)


def test_session_reports_bad_and_oversize_frames_and_keeps_going() -> None:
    s = ClientSession("a1", "pw", max_frame=4096)
    s.hello()
    events = s.receive_data(
        wire(AuthResponse(AuthResult.OK, 1)) + b"<junk\x00" + b"x" * 5000 + b"\x00" + wire(SIM)
    )
    kinds = [type(e) for e in events]
    assert kinds == [Authenticated, BadFrame, BadFrame, SimStarted]
    assert isinstance(events[2], BadFrame) and isinstance(events[2].error, FrameTooLarge)
    (odd,) = s.receive_data(wire(AuthResponse(AuthResult.OK, 2)))
    assert isinstance(odd, Ignored)
    assert s.receive_data(b"") == [] and s.state is State.CLOSED


def test_session_notices_a_server_that_ignores_our_moves() -> None:
    s = ClientSession("a1", "pw", ignored_moves_limit=3)
    s.hello()
    s.receive_data(wire(AuthResponse(AuthResult.OK, 1)) + wire(SIM))
    flags = []
    for step in range(5):
        (ev,) = s.receive_data(wire(request(step)))
        assert isinstance(ev, Requested)
        flags.append(ev.server_ignores_us)
        s.send_action(str(step + 1), Direction.EAST)  # into the empty cell (6, 5)
    assert flags == [False, False, False, True, True]


def test_a_decision_still_running_at_the_sim_end_is_dropped() -> None:
    core, policy, clock = started()
    for agent in AGENTS:
        core.perceived(agent, request(0), clock.now)
    late = core.take_decision()
    assert late is not None
    core.sim_ended("a1", SimEnd(0, SimResult.DRAW))
    core.completed(late, late.run())
    assert core.take_sends() == [] and core.stats.decisions == 0 and not core.busy


# --- a server that restarts (issue 22, item 6) -------------------------------------------


def play_steps(core: TeamCore, clock: Clock, steps: range, agents: list[str]) -> list[bool]:
    """Every agent's perception of each step, decided at once; the fallback flags sent."""
    flags = []
    for step in steps:
        for agent in agents:
            core.perceived(agent, request(step), clock.now)
        decision = core.take_decision()
        if decision is not None:
            core.completed(decision, decision.run())
        flags += [s.fallback for s in core.take_sends()]
        clock.now += 0.1
    return flags


def test_a_restarted_server_with_the_same_sim_id_is_a_new_simulation() -> None:
    clock, policy = Clock(), Scripted()
    core = TeamCore(AGENTS, policy, seed=3, clock=clock)
    first = SimStart("0", "bot", 700, 70, 70, 0, 14, 55, 69, 17, timestamp=1_000)
    for agent in AGENTS:
        core.agent_connected(agent)
        core.sim_started(agent, first)
    assert play_steps(core, clock, range(34), AGENTS) == [False] * 34 * 6
    for agent in AGENTS:  # the server is stopped: every connection drops
        core.agent_lost(agent)
    # the new server's simulation: the same id, its own timestamp, steps from 0 again;
    # a1's login, sim-start and first perception are read before the others' logins
    again = SimStart("0", "bot", 700, 70, 70, 0, 14, 55, 69, 17, timestamp=9_000)
    core.agent_connected("a1")
    assert core.sim_started("a1", again)
    core.perceived("a1", request(0), clock.now)
    assert core.take_decision() is None  # the first step waits for the others
    for agent in AGENTS[1:]:
        core.agent_connected(agent)
        assert not core.sim_started(agent, again)  # they join the new simulation
    flags = play_steps(core, clock, range(1), AGENTS[1:])
    flags += play_steps(core, clock, range(1, 100), AGENTS)
    assert flags == [False] * 100 * 6  # real decisions from step 0, a1's included
    assert core.stats.fallbacks == 0 and core.stats.late_perceptions == 0
    # the old simulation ended unseen, the new one started on the next seed
    assert policy.ends == [None]
    assert policy.rngs == [float(policy_rng(3, k).random()) for k in (0, 1)]
    assert len(policy.calls) == 34 + 100 and core.step == 99
    old, new = core.stats.simulations
    assert (old.sim_id, old.result, old.score) == ("0", None, None)
    assert (new.sim_id, new.result) == ("0", None)


def test_a_re_sent_sim_start_after_a_reconnect_keeps_the_simulation() -> None:
    core, policy, clock = started()
    play_steps(core, clock, range(5), AGENTS)
    core.agent_lost("a2")
    core.agent_connected("a2")
    assert not core.sim_started("a2", SIM)  # the same message again: the same game
    assert play_steps(core, clock, range(5, 8), AGENTS) == [False] * 18
    assert policy.ends == [] and len(policy.rngs) == 1 and core.step == 7
    assert len(core.stats.simulations) == 1


def test_a_new_sim_start_on_the_same_connection_ends_the_running_simulation() -> None:
    core, policy, clock = started()  # sim "0", e.g. of a server whose ids run 0, 202, ...
    play_steps(core, clock, range(10), AGENTS)
    later = SimStart("202", "bot", 700, 70, 70, 0, 14, 55, 69, 17)  # its sim-end lost
    for agent in AGENTS:
        core.sim_started(agent, later)
    assert play_steps(core, clock, range(3), AGENTS) == [False] * 18
    assert policy.ends == [None] and [s.sim_id for s in core.stats.simulations] == ["0", "202"]


def test_an_agent_still_down_at_a_new_simulation_is_waited_for_one_gathering_only() -> None:
    core, policy, clock = started()
    core.agent_lost("a6")
    core.sim_ended("a1", SimEnd(0, SimResult.DRAW))
    later = SimStart("10", "bot", 700, 70, 70, 0, 14, 55, 69, 17)
    for agent in AGENTS[:5]:
        core.sim_started(agent, later)
        core.perceived(agent, request(0), clock.now)
    assert core.take_decision() is None  # a6 may be reconnecting: step 0 waits for it
    clock.now += 2.4
    core.tick()
    run_decision(core)
    for agent in AGENTS[:5]:  # then a6 is not waited for until it logs in again
        core.perceived(agent, request(1), clock.now)
    run_decision(core)
    assert core.stats.fallbacks == 0 and len(policy.calls) == 2
