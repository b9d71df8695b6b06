"""The in-process driver: team cores fed straight from ``fake_massim.core``, no wire.

Per step the world builds each agent's :class:`~herdteam.protocol.messages.Perception`,
each team's :class:`~herdteam.teamcore.team.TeamCore` gathers them (all at once, on a
frozen clock, so it decides at once and never falls back), the decision runs inline, and
the world steps with the actions the cores hand out. The cores are the ones the TCP
driver uses, with the same seed rule, so a game in process and the same game over
loopback TCP act and score the same (``tests/test_inprocess_equivalence.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fake_massim.config import WorldConfig
from fake_massim.core import World, simulation_rng
from herdteam.policy import TeamPolicy
from herdteam.protocol.messages import Direction, RequestAction, SimEnd, SimResult
from herdteam.teamcore.team import TeamCore


@dataclass(slots=True)
class InProcessResult:
    steps: int
    herded: npt.NDArray[np.float32]  # (steps, n_teams) share of cows herded after each step
    scores: list[tuple[int, ...]] = field(default_factory=list)  # per step, if kept
    actions: list[dict[str, Direction]] = field(default_factory=list)  # per step, if kept

    @property
    def final_herded(self) -> float:
        """Team 0's share of the cows herded at the end (the paper's success)."""
        return float(self.herded[-1, 0]) if len(self.herded) else 0.0

    @property
    def mean_herded(self) -> float:
        """Team 0's share herded, averaged over the game's steps."""
        return float(self.herded[:, 0].mean()) if len(self.herded) else 0.0


StepHook = Callable[[int, World], None]


def _frozen() -> float:
    return 0.0


def play_inprocess(
    config: WorldConfig,
    policies: Sequence[TeamPolicy],
    *,
    seeds: Sequence[int] | None = None,
    steps: int | None = None,
    simulation: int = 0,
    keep_actions: bool = False,
    on_step: StepHook | None = None,
) -> InProcessResult:
    """Play simulation ``simulation`` of ``config`` with one policy per team (in order).

    ``seeds[t]`` seeds team t's policy exactly as ``TeamRunner(seed=...)`` does in the
    match's simulation of that index.
    """
    if len(policies) != len(config.teams):
        raise ValueError(f"{len(policies)} policies for {len(config.teams)} teams")
    seeds = list(seeds) if seeds is not None else [0] * len(policies)
    world = World(config, simulation_rng(config, simulation))
    total = config.steps if steps is None else min(steps, config.steps)
    teams: list[tuple[TeamCore, list[tuple[str, int]]]] = []
    for t, policy in enumerate(policies):
        members = [(a.username, a.index) for a in world.agents if a.team == t]
        core = TeamCore(
            [name for name, _ in members],
            policy,
            seed=seeds[t],
            clock=_frozen,
            first_simulation=simulation,
        )
        for name, i in members:
            core.sim_started(name, world.sim_start_for(i, sim_id="0"))
        teams.append((core, members))
    herded = np.zeros((total, len(policies)), dtype=np.float32)
    result = InProcessResult(steps=total, herded=herded)
    for step in range(total):
        actions: dict[int, Direction] = {}
        chosen: dict[str, Direction] = {}
        for core, members in teams:
            index_of = dict(members)
            for name, i in members:
                core.perceived(name, RequestAction(world.perception(i)), 0.0)
            decision = core.take_decision()
            if decision is not None:
                core.completed(decision, decision.run())  # a policy's bug propagates
            for send in core.take_sends():
                actions[index_of[send.agent]] = send.direction
                chosen[send.agent] = send.direction
        world.step(actions)
        herded[step] = world.herded()[: len(policies)]
        if keep_actions:
            result.actions.append(chosen)
            result.scores.append(tuple(world.scores[: len(policies)]))
        if on_step is not None:
            on_step(step, world)
    scores = [int(world.scores[t]) for t in range(len(policies))]
    for t, (core, members) in enumerate(teams):
        core.sim_ended(members[0][0], SimEnd(scores[t], _result(scores, t)))
    return result


def _result(scores: Sequence[int], team: int) -> SimResult:
    others = [s for t, s in enumerate(scores) if t != team]
    if not others or scores[team] > max(others):
        return SimResult.WIN
    return SimResult.DRAW if scores[team] == max(others) else SimResult.LOSE
