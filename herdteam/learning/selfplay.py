"""A small in-process driver: one team's policy against fake_massim's pure core.

For tests and the benchmark (the experiment runner has its own, richer loop). Per step:
perceptions for the team's agents -> TeamView.update -> policy.act -> world.step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fake_massim.config import Rect, TeamConfig, WorldConfig, default_accounts
from fake_massim.core import World, simulation_rng
from fake_massim.maps import RandomMapSpec, generate_map
from herdteam.policy import TeamPolicy
from herdteam.teamview import TeamView


@dataclass(frozen=True, slots=True)
class PlayResult:
    steps: int
    final_herded: float  # fraction of the cows herded at the end (the paper's success)
    mean_herded: float  # mean of that fraction over the game's steps
    score: int


def small_world(
    seed: int,
    *,
    size: int = 30,
    cows: int = 20,
    obstacles: int = 10,
    corral: int = 6,
    steps: int = 1000,
    team: str = "herdteam",
) -> WorldConfig:
    """A small one-team world (corral in the south-west corner, the 2008 layout)."""
    spec = RandomMapSpec(size, size, cows, obstacles, (6,), corral, corral)
    rng = np.random.default_rng([seed, 7])
    far = Rect(size - 2, 0, size - 1, 1)  # unused second corral, tucked in a corner
    home = Rect(0, size - corral, corral - 1, size - 1)
    gen = generate_map(spec, rng, corrals=(home, far))
    return WorldConfig(
        width=size,
        height=size,
        obstacles=gen.obstacles,
        corrals=gen.corrals,
        teams=(TeamConfig(team, default_accounts(team, 6), gen.starts[0]),),
        cows=gen.cows,
        steps=steps,
        seed=seed,
        name=f"small{seed}",
    )


def play(config: WorldConfig, policy: TeamPolicy, seed: int, simulation: int = 0) -> PlayResult:
    """Run one simulation of ``config`` with ``policy`` playing team 0."""
    world = World(config, simulation_rng(config, simulation))
    mine = [a for a in world.agents if a.team == 0]
    names = [a.username for a in mine]
    sim = world.sim_start_for(mine[0].index, sim_id=str(simulation))
    view = TeamView(sim)
    policy.start(sim, names, np.random.default_rng([seed, simulation, 99]))
    herded_sum = 0.0
    while not world.finished:
        views = world.perceptions()
        perceptions = {a.username: views[a.index] for a in mine}
        view.update(perceptions)
        actions = policy.act(view, perceptions)
        world.step({a.index: actions[a.username] for a in mine if a.username in actions})
        herded_sum += world.herded()[0]
    policy.end(world.scores[0])
    return PlayResult(config.steps, world.herded()[0], herded_sum / config.steps, world.scores[0])
