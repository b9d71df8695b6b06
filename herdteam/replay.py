"""Walk through a recorded session and summarise it (``herdteam replay``).

Pure: a :class:`~herdteam.recording.Session` in, a :class:`ReplaySummary` out; printing
is the CLI's business. Every frame is decoded independently, so one bad frame counts
as an error and the walk goes on.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from herdteam.errors import ProtocolError
from herdteam.protocol.codec import decode_agent_message, decode_server_message
from herdteam.protocol.messages import (
    Action,
    AuthResponse,
    AuthResult,
    Bye,
    Content,
    RequestAction,
    SimEnd,
    SimStart,
)
from herdteam.recording import Event, Frame, Session, Way


@dataclass(slots=True)
class StepLine:
    sim: int
    step: int
    request_id: str
    posx: int
    posy: int
    score: int
    cows: int
    allies: int
    enemies: int
    unknown: int
    action: str | None = None


@dataclass(slots=True)
class SimLine:
    sim_id: str
    opponent: str
    steps: int
    grid: str
    corral: str
    result: str | None = None
    score: int | None = None
    timestamp: int = 0  # the sim-start's: a restarted server repeats the id, not this


@dataclass(slots=True)
class ReplaySummary:
    account: str
    messages: int = 0
    sent: int = 0
    steps: int = 0
    simulations: int = 0
    errors: int = 0  # undecodable received frames
    sent_errors: int = 0  # undecodable frames the agent itself sent
    final_score: int | None = None
    connections: int = 0
    auth_ok: int = 0
    auth_failures: int = 0
    byes: int = 0
    truncated: str = ""
    sims: list[SimLine] = field(default_factory=list)
    step_lines: list[StepLine] = field(default_factory=list)
    error_lines: list[str] = field(default_factory=list)

    def to_json(self, with_steps: bool = False) -> dict[str, Any]:
        out = asdict(self)
        if not with_steps:
            out.pop("step_lines")
        return out


def summarise(session: Session) -> ReplaySummary:
    """Decode every frame of a session and tally what happened."""
    summary = ReplaySummary(account=session.account, truncated=session.truncated)
    summary.connections = len(session.connections)
    open_steps: dict[str, StepLine] = {}
    for entry in session.entries:
        if isinstance(entry, Event):
            continue
        if entry.way is Way.SENT:
            _sent(summary, entry, open_steps)
        else:
            _received(summary, entry, open_steps)
    return summary


def _received(summary: ReplaySummary, frame: Frame, open_steps: dict[str, StepLine]) -> None:
    summary.messages += 1
    try:
        msg = decode_server_message(frame.data)
    except ProtocolError as exc:
        summary.errors += 1
        summary.error_lines.append(f"conn {frame.conn}: received frame: {exc.reason}")
        return
    if isinstance(msg, RequestAction):
        p = msg.perception
        summary.steps += 1
        summary.final_score = p.score
        line = StepLine(
            sim=summary.simulations,
            step=p.step,
            request_id=p.request_id,
            posx=p.posx,
            posy=p.posy,
            score=p.score,
            cows=len(p.cows),
            # the agent's own cell lists the agent itself as an ally: not counted
            allies=sum(1 for xy in p.allies() if xy != p.position),
            enemies=len(p.enemies()),
            unknown=int(p.mask(Content.UNKNOWN).sum()),
        )
        summary.step_lines.append(line)
        open_steps[p.request_id] = line
    elif isinstance(msg, SimStart):
        if summary.sims and summary.sims[-1].result is None and _same_sim(summary, msg):
            return  # a reconnect re-sends the running simulation's sim-start
        summary.simulations += 1
        open_steps.clear()
        summary.sims.append(
            SimLine(
                sim_id=msg.sim_id,
                opponent=msg.opponent,
                steps=msg.steps,
                grid=f"{msg.gsizex}x{msg.gsizey}",
                corral=f"x{msg.corralx0}-{msg.corralx1} y{msg.corraly0}-{msg.corraly1}",
                timestamp=msg.timestamp,
            )
        )
    elif isinstance(msg, SimEnd):
        summary.final_score = msg.score
        if summary.sims:
            summary.sims[-1].result = msg.result.value
            summary.sims[-1].score = msg.score
    elif isinstance(msg, AuthResponse):
        if msg.result is AuthResult.OK:
            summary.auth_ok += 1
        else:
            summary.auth_failures += 1
    elif isinstance(msg, Bye):
        summary.byes += 1


def _same_sim(summary: ReplaySummary, msg: SimStart) -> bool:
    last = summary.sims[-1]
    return (last.sim_id, last.opponent, last.timestamp) == (msg.sim_id, msg.opponent, msg.timestamp)


def _sent(summary: ReplaySummary, frame: Frame, open_steps: dict[str, StepLine]) -> None:
    summary.sent += 1
    try:
        msg = decode_agent_message(frame.data)
    except ProtocolError as exc:
        summary.sent_errors += 1
        summary.error_lines.append(f"conn {frame.conn}: sent frame: {exc.reason}")
        return
    if isinstance(msg, Action):
        line = open_steps.get(msg.request_id)
        if line is not None and line.action is None:
            line.action = msg.direction.value  # the first answer is the one a server takes


def format_text(summary: ReplaySummary) -> str:
    """The human-readable step-by-step summary."""
    out = [
        f"replay of {summary.account or '(unknown account)'}: {summary.connections} connection(s)"
    ]
    sims = iter(summary.sims)
    current = 0
    for line in summary.step_lines:
        while line.sim > current:
            current += 1
            sim = next(sims, None)
            if sim is not None:
                out.append(
                    f"simulation {sim.sim_id} vs {sim.opponent}: grid {sim.grid}, "
                    f"corral {sim.corral}, {sim.steps} steps"
                )
        action = line.action or "-"
        out.append(
            f"  step {line.step:>5}  pos ({line.posx:>3},{line.posy:>3})  score {line.score:>3}"
            f"  cows {line.cows:>3}  allies {line.allies}  enemies {line.enemies}"
            f"  unknown {line.unknown:>3}  -> {action}"
        )
    for sim in summary.sims:
        if sim.result is not None:
            out.append(f"simulation {sim.sim_id} ended: {sim.result}, score {sim.score}")
    if summary.auth_failures:
        out.append(f"authentication failed {summary.auth_failures} time(s)")
    out.extend(f"error: {e}" for e in summary.error_lines)
    if summary.truncated:
        out.append(f"truncated: {summary.truncated}")
    score = "-" if summary.final_score is None else summary.final_score
    out.append(
        f"final: {summary.messages} messages, {summary.steps} steps, "
        f"{summary.simulations} simulation(s), {summary.errors} errors, final score {score}"
    )
    return "\n".join(out)
