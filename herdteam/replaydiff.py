"""Re-run a policy on a recorded session's perceptions and diff its actions.

The recorded agent's perceptions are replayed in order through a one-agent team view;
the policy's action for each step is compared with the action the recording shows
(the first answer to that request). Useful to check that a change of policy code does
(or does not) change behaviour on real server data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from herdteam.errors import HerdteamError, ProtocolError
from herdteam.policies import make_policy
from herdteam.protocol.codec import decode_agent_message, decode_server_message
from herdteam.protocol.messages import Action, RequestAction, SimStart
from herdteam.recording import Session, Way
from herdteam.teamview import TeamView


@dataclass(slots=True)
class StepDiff:
    step: int
    recorded: str | None
    policy: str


@dataclass(slots=True)
class PolicyDiff:
    policy: str
    steps: int = 0
    compared: int = 0
    same: int = 0
    differences: list[StepDiff] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "policy": self.policy,
            "steps": self.steps,
            "compared": self.compared,
            "same": self.same,
            "different": len(self.differences),
            "differences": [
                {"step": d.step, "recorded": d.recorded, "policy": d.policy}
                for d in self.differences
            ],
        }


def diff_policy(session: Session, policy_name: str, *, seed: int = 0) -> PolicyDiff:
    answers: dict[str, str] = {}
    for frame in session.frames(Way.SENT):
        try:
            sent = decode_agent_message(frame.data)
        except ProtocolError:
            continue
        if isinstance(sent, Action):
            answers.setdefault(sent.request_id, sent.direction.value)
    agent = session.account or "agent"
    policy = make_policy(policy_name)
    diff = PolicyDiff(policy=policy_name)
    view: TeamView | None = None
    seen_requests: set[str] = set()
    for frame in session.frames(Way.RECV):
        try:
            received = decode_server_message(frame.data)
        except ProtocolError:
            continue
        if isinstance(received, SimStart):
            if view is None or view.sim != received:
                view = TeamView(received)
                policy.start(received, [agent], np.random.default_rng(seed))
                seen_requests.clear()
        elif isinstance(received, RequestAction) and view is not None:
            p = received.perception
            if p.request_id in seen_requests:
                continue
            seen_requests.add(p.request_id)
            view.update({agent: p})
            chosen = policy.act(view, {agent: p})[agent].value
            diff.steps += 1
            recorded = answers.get(p.request_id)
            if recorded is not None:
                diff.compared += 1
                if recorded == chosen:
                    diff.same += 1
                    continue
            diff.differences.append(StepDiff(p.step, recorded, chosen))
    if diff.steps == 0:
        raise HerdteamError("the recording holds no perceptions after a sim-start")
    return diff


def format_diff(diff: PolicyDiff) -> str:
    lines = [f"policy {diff.policy} on {diff.steps} recorded perceptions:"]
    for d in diff.differences[:200]:
        lines.append(f"  step {d.step:>5}: recorded {d.recorded or '-':<10} policy {d.policy}")
    if len(diff.differences) > 200:
        lines.append(f"  ... {len(diff.differences) - 200} more")
    lines.append(
        f"final: {diff.compared} steps compared, {diff.same} same, "
        f"{diff.compared - diff.same} different"
    )
    return "\n".join(lines)
