"""G games of the learning team in one process: the simulator's batch and the team's
arrays stepped together, as Gymnasium's vector environments step many envs at once.

Each game keeps its own generators (the world's from its config's seed, the team's from
the one seed rule of the team core, ``policy_rng(seed, 0)``), and the team's cow keys are
given in first-sighting order (agent by agent, each perception's cells in the server's
order), as live play gives them; so a game plays the same alone, in a batch of 16, or
through the in-process driver and its team core (tests/test_batch_play.py).

Only the learning team plays (the paper's experiments have no opponent); its corral is
the config's first.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fake_massim.batch import WorldBatch
from fake_massim.config import WorldConfig
from fake_massim.core import simulation_rng
from fake_massim.perceive import BatchObservation
from herdteam.errors import ConfigError
from herdteam.learning.config import LearningConfig, PlayMode
from herdteam.learning.core import paper_step
from herdteam.learning.teamobs import TeamObservation
from herdteam.learning.teamstate import TeamState, new_team, team_settings
from herdteam.tactics.corral import Corral
from herdteam.teamcore.team import policy_rng

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

#: Steps a game may have at most: the run keeps every step's herded cows in memory (8
#: bytes a step and game) and writes a line a step to the game's curve file (about 15
#: bytes); a million is 20 times the paper's 50,000 and still a few MB a game.
MAX_STEPS = 1_000_000


class FirstSightKeys:
    """Team cow keys per game in first-sighting order (see the module text)."""

    def __init__(self, games: int, cows: int) -> None:
        self.key = np.full((games, cows), -1, dtype=np.int64)  # world cow -> team key
        self.cow = np.zeros((games, cows), dtype=np.int64)  # team key -> world cow
        self.count = np.zeros(games, dtype=np.int64)

    def update(self, seen: BoolArray, cow_pos: IntArray) -> None:
        """Give keys to the cows ``seen`` (G, N, C) for the first time."""
        team = seen.any(axis=1)
        g, c = np.nonzero(team & (self.key < 0))
        if not len(g):
            return
        first = np.argmax(seen[g, :, c], axis=1)  # the first agent that sees it
        x, y = cow_pos[g, c, 0], cow_pos[g, c, 1]
        order = np.lexsort((y, x, first, g))
        g, c = g[order], c[order]
        start = np.searchsorted(g, np.arange(len(self.count)))
        key = self.count[g] + np.arange(len(g)) - start[g]
        self.key[g, c] = key
        self.cow[g, key] = c
        self.count += np.bincount(g, minlength=len(self.count))

    def team_observation(self, ob: BatchObservation, agents: int) -> TeamObservation:
        """The learning team's (team 0, the first ``agents``) observation, cows by key
        (a key not given yet reads world cow 0, never seen: its row is all False)."""
        seen = ob.cows_seen[:, :agents]
        self.update(seen, ob.cow_pos)
        given = np.arange(self.key.shape[1])[None, :] < self.count[:, None]  # (G, C)
        cow_xy = np.take_along_axis(ob.cow_pos, self.cow[:, :, None], axis=1).astype(np.int64)
        cow_seen = np.take_along_axis(seen, self.cow[:, None, :], axis=2) & given[:, None, :]
        enemy_seen = np.asarray(ob.agents_seen[:, :agents, agents:].any(axis=1), dtype=np.bool_)
        return TeamObservation(
            step=ob.step,
            pos=ob.agent_pos[:, :agents].astype(np.int64),
            present=np.ones(seen.shape[:2], dtype=np.bool_),
            cow_xy=cow_xy,
            cow_seen=cow_seen,
            seen=ob.visible[:, :agents],
            obstacles=ob.obstacles[:, :agents],
            enemy_xy=ob.agent_pos[:, agents:].astype(np.int64),
            enemy_seen=enemy_seen,
            score=ob.scores[:, 0].astype(np.int64),
        )


@dataclass(slots=True)
class BatchResult:
    """Per game: the share of the cows herded into each corral after every step."""

    herded: npt.NDArray[np.float32]  # (steps, G, 2)
    team: TeamState


StepHook = Callable[[int], None]


def play_learning_batch(
    configs: Sequence[WorldConfig],
    learning: LearningConfig,
    seeds: Sequence[int],
    on_step: StepHook | None = None,
) -> BatchResult:
    """Play ``configs`` (one game each, same shape) with the learning team of
    ``learning`` (paper mode), game g's team seeded ``seeds[g]``."""
    if learning.mode is not PlayMode.PAPER:
        raise ValueError("the batch runner plays the paper's mode (the contest team: G = 1)")
    if len(configs) != len(seeds):
        raise ValueError(f"{len(seeds)} seeds for {len(configs)} games")
    if configs[0].steps > MAX_STEPS:
        raise ConfigError(f"steps {configs[0].steps}: at most {MAX_STEPS:,} a game")
    world = WorldBatch([(cfg, simulation_rng(cfg, 0)) for cfg in configs])
    first = configs[0]
    agents = len(first.teams[0].accounts)
    corrals = [Corral(*_rect(cfg)) for cfg in configs]
    settings = team_settings(
        learning,
        corrals,
        first.width,
        first.height,
        first.steps,
        first.weights,
        first.line_of_sight,
        [learning.total_cows or 0] * len(configs),
    )
    team = new_team(settings, agents, [policy_rng(s, 0) for s in seeds], cows=len(first.cows))
    keys = FirstSightKeys(len(configs), len(first.cows))
    n_all = world.agent_pos.shape[1]
    herded = np.zeros((first.steps, len(configs), 2), dtype=np.float32)
    actions = np.zeros((len(configs), n_all), dtype=np.int64)
    for step in range(first.steps):
        obs = keys.team_observation(world.observe(), agents)
        actions[:, :agents] = paper_step(team, obs).reshape(len(configs), agents)
        world.step(actions)
        herded[step] = world.herded()
        if on_step is not None:
            on_step(step)
    return BatchResult(herded, team)


def _rect(cfg: WorldConfig) -> tuple[int, int, int, int]:
    c = cfg.corrals[0]
    return (c.x0, c.y0, c.x1, c.y1)
