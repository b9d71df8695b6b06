"""The replay driver: a team core fed a recorded team's perceptions at their recorded times.

Give it the recordings of one team (one ``.session.jsonl`` per account, as ``herdteam
run`` writes them into ``runs/<time>-<team>/``, or a single recording or raw stream): the
received frames of every account are merged in time order and fed to a
:class:`~herdteam.teamcore.team.TeamCore` whose clock reads the recorded time, so it
gathers, decides and falls back where the live team did (the policy thinks in no time
here, so only a live overrun cannot be replayed). The core's actions are compared with
the recorded answers. With the live policy and seed, every simulation of a match
reproduces the live actions (``tests/test_replay_driver.py``).
"""

from __future__ import annotations

import heapq
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from herdteam.errors import ProtocolError, RecordingError
from herdteam.policy import TeamPolicy
from herdteam.protocol.codec import decode_agent_message, decode_server_message
from herdteam.protocol.messages import (
    Action,
    AuthResponse,
    AuthResult,
    RequestAction,
    ServerMessage,
    SimEnd,
    SimStart,
)
from herdteam.recording import Event, Frame, Session, Way
from herdteam.teamcore.team import TeamCore, TimingOptions


@dataclass(slots=True)
class StepDiff:
    step: int
    agent: str
    recorded: str | None
    policy: str


@dataclass(slots=True)
class PolicyDiff:
    policy: str
    agents: list[str] = field(default_factory=list)
    simulations: int = 0
    steps: int = 0  # actions the core handed out (one per answered perception)
    compared: int = 0  # ... of which the recording has an answer to compare with
    same: int = 0
    fallbacks: int = 0
    differences: list[StepDiff] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "policy": self.policy,
            "agents": self.agents,
            "simulations": self.simulations,
            "steps": self.steps,
            "compared": self.compared,
            "same": self.same,
            "different": len(self.differences),
            "fallbacks": self.fallbacks,
            "differences": [
                {"step": d.step, "agent": d.agent, "recorded": d.recorded, "policy": d.policy}
                for d in self.differences
            ],
        }


class _ReplayClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def diff_policy(
    sessions: Sequence[Session],
    policy: TeamPolicy,
    *,
    seed: int = 0,
    timing: TimingOptions | None = None,
) -> PolicyDiff:
    """Replay the team's perceptions through ``policy``; where its actions differ."""
    agents = [s.account or f"agent{i + 1}" for i, s in enumerate(sessions)]
    if len(set(agents)) != len(agents):
        raise RecordingError(f"the recordings hold one account twice: {', '.join(agents)}")
    answers = {agent: _answers(s) for agent, s in zip(agents, sessions, strict=True)}
    clock = _ReplayClock()
    core = TeamCore(agents, policy, timing=timing, seed=seed, clock=clock)
    diff = PolicyDiff(policy=getattr(policy, "name", type(policy).__name__), agents=agents)

    def settle(until: float) -> None:
        """Let the core's timers run up to ``until`` (the next recorded moment)."""
        while (when := core.next_timer()) is not None and when <= until:
            clock.now = max(clock.now, when)
            core.tick()
            run()

    def run() -> None:
        decision = core.take_decision()
        if decision is not None:
            core.completed(decision, decision.run())
        for send in core.take_sends():
            diff.steps += 1
            diff.fallbacks += send.fallback
            recorded = answers[send.agent].get(send.request_id)
            if recorded is not None:
                diff.compared += 1
                if recorded == send.direction.value:
                    diff.same += 1
                    continue
            diff.differences.append(StepDiff(send.step, send.agent, recorded, send.direction.value))

    for when, agent, item in _timeline(agents, sessions):
        settle(when)
        clock.now = max(clock.now, when)
        if isinstance(item, Event):
            if item.kind == "disconnect":
                core.agent_lost(agent)
        elif isinstance(item, SimStart):
            diff.simulations += core.sim_started(agent, item)
        elif isinstance(item, RequestAction):
            core.perceived(agent, item, when)
        elif isinstance(item, SimEnd):
            core.sim_ended(agent, item)
        elif isinstance(item, AuthResponse) and item.result is AuthResult.OK:
            core.agent_connected(agent)
        run()
    settle(float("inf"))
    if diff.steps == 0:
        raise RecordingError("the recording holds no perceptions after a sim-start")
    return diff


def _answers(session: Session) -> dict[str, str]:
    """Request id -> the first recorded answer's direction."""
    out: dict[str, str] = {}
    for frame in session.frames(Way.SENT):
        try:
            sent = decode_agent_message(frame.data)
        except ProtocolError:
            continue
        if isinstance(sent, Action):
            out.setdefault(sent.request_id, sent.direction.value)
    return out


_Item = ServerMessage | Event


def _timeline(
    agents: Sequence[str], sessions: Sequence[Session]
) -> Iterator[tuple[float, str, _Item]]:
    """Every account's received messages and connection events, merged by time (s)."""
    streams = [_entries(agent, s) for agent, s in zip(agents, sessions, strict=True)]
    yield from heapq.merge(*streams, key=lambda e: e[0])


def _entries(agent: str, session: Session) -> Iterator[tuple[float, str, _Item]]:
    last = 0.0
    for entry in session.entries:
        if entry.time_ms is not None:
            last = max(last, entry.time_ms / 1000.0)  # a raw stream may have no times
        if isinstance(entry, Event):
            yield last, agent, entry
        elif isinstance(entry, Frame) and entry.way is Way.RECV:
            try:
                yield last, agent, decode_server_message(entry.data)
            except ProtocolError:
                continue


def team_order(sessions: Sequence[Session]) -> list[Session]:
    """Recordings in account order (participant2 before participant10)."""

    def key(s: Session) -> tuple[str, int]:
        m = re.match(r"^(.*?)(\d*)$", s.account)
        assert m is not None
        return (m.group(1), int(m.group(2) or 0))

    return sorted(sessions, key=key)


def format_diff(diff: PolicyDiff) -> str:
    team = ", ".join(diff.agents)
    lines = [
        f"policy {diff.policy} for {team} on {diff.steps} recorded perceptions "
        f"({diff.simulations} simulation(s), {diff.fallbacks} fallbacks):"
    ]
    for d in diff.differences[:200]:
        lines.append(
            f"  step {d.step:>5} {d.agent}: recorded {d.recorded or '-':<10} policy {d.policy}"
        )
    if len(diff.differences) > 200:
        lines.append(f"  ... {len(diff.differences) - 200} more")
    lines.append(
        f"final: {diff.compared} steps compared, {diff.same} same, "
        f"{diff.compared - diff.same} different"
    )
    return "\n".join(lines)
