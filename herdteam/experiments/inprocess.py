"""Drive team policies directly on the simulator core: no sockets, no XML, same code.

Exactly what the live runtime does per step, minus the wire: the world builds each
agent's :class:`~herdteam.protocol.messages.Perception`, the team's
:class:`~herdteam.teamview.TeamView` folds them in (in account order), the policy acts,
the world steps. Seeds are derived the same way as in :class:`~herdteam.runtime.team
.TeamRunner` and the fake server, so for a seed an in-process game and a game over
loopback TCP produce the same actions and scores.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fake_massim.config import WorldConfig
from fake_massim.core import World, simulation_rng
from herdteam.policy import TeamPolicy
from herdteam.protocol.messages import Direction
from herdteam.teamview import TeamView


@dataclass(slots=True)
class InProcessResult:
    steps: int
    herded: npt.NDArray[np.float32]  # (steps, n_teams) share of cows herded after each step
    scores: list[tuple[int, ...]] = field(default_factory=list)  # per step, if kept
    actions: list[dict[str, Direction]] = field(default_factory=list)  # per step, if kept


StepHook = Callable[[int, World], None]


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
    """Play one simulation of ``config`` with one policy per team (in team order).

    ``seeds[t]`` seeds team t's policy exactly as ``TeamRunner(seed=...)`` would.
    """
    if len(policies) != len(config.teams):
        raise ValueError(f"{len(policies)} policies for {len(config.teams)} teams")
    seeds = list(seeds) if seeds is not None else [0] * len(policies)
    world = World(config, simulation_rng(config, simulation))
    total = config.steps if steps is None else min(steps, config.steps)
    teams = []
    for t, policy in enumerate(policies):
        members = [a for a in world.agents if a.team == t]
        sim = world.sim_start_for(members[0].index, sim_id="0")
        view = TeamView(sim)
        names = [a.username for a in members]
        policy.start(sim, names, np.random.default_rng([seeds[t], simulation]))
        teams.append((policy, view, members))
    herded = np.zeros((total, len(policies)), dtype=np.float32)
    result = InProcessResult(steps=total, herded=herded)
    for step in range(total):
        actions: dict[int, Direction] = {}
        chosen: dict[str, Direction] = {}
        for policy, view, members in teams:
            perceptions = {a.username: world.perception(a.index) for a in members}
            view.update(perceptions)
            acts = policy.act(view, perceptions)
            for a in members:
                d = acts.get(a.username, Direction.SKIP)
                actions[a.index] = d
                chosen[a.username] = d
        world.step(actions)
        herded[step] = world.herded()[: len(policies)]
        if keep_actions:
            result.actions.append(chosen)
            result.scores.append(tuple(world.scores[: len(policies)]))
        if on_step is not None:
            on_step(step, world)
    for t, (policy, _, _) in enumerate(teams):
        policy.end(int(world.scores[t]))
    return result
