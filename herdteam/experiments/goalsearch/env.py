"""The cooperative goal-search world: pure, seeded, continuous positions.

An agent at (x, y) picks one of four actions; the move is ``step`` units in that
direction, or (with ``slip_prob``) in one of the two perpendicular directions, plus
Gaussian noise of ``noise_sigma`` per axis. A move whose end point leaves the walled
world or lands in an obstacle is cancelled (the agent stays; a "bump"). Entering the
goal region ends the agent's episode. Agents do not block one another.

The per-step code is plain Python floats on purpose: a million small numpy calls cost
far more than the arithmetic. Randomness comes from a :class:`RandomStream`, which
draws from a numpy Generator in blocks, so a run is a pure function of its seed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from enum import IntEnum
from itertools import chain

import numpy as np

from herdteam.experiments.goalsearch.config import EnvConfig, Rect


class Action(IntEnum):
    UP = 0  # +y (north)
    DOWN = 1
    LEFT = 2  # -x (west)
    RIGHT = 3


N_ACTIONS = 4
DIRECTIONS: tuple[tuple[float, float], ...] = ((0.0, 1.0), (0.0, -1.0), (-1.0, 0.0), (1.0, 0.0))


class RandomStream:
    """Uniform and normal draws served from blocks of a numpy Generator.

    Each kind of draw is a chain of blocks (``rng.random(block)`` resp.
    ``rng.standard_normal(block)`` as lists), drawn from the Generator when the previous
    block of that kind is used up, so the sequence of draws is a pure function of the
    Generator. ``uniform`` and ``normal`` are the chains' ``__next__``: a call costs no
    Python frame, which matters where [2]'s replay draws millions of them.
    """

    __slots__ = ("normal", "uniform")

    def __init__(self, rng: np.random.Generator, block: int = 8192) -> None:
        self.uniform: Callable[[], float] = chain.from_iterable(
            _blocks(rng.random, block)
        ).__next__  # a float in [0, 1)
        self.normal: Callable[[], float] = chain.from_iterable(
            _blocks(rng.standard_normal, block)
        ).__next__

    def below(self, n: int) -> int:
        """An int in [0, n)."""
        return min(int(self.uniform() * n), n - 1)


def _blocks(draw: Callable[[int], np.ndarray], block: int) -> Iterator[list[float]]:
    while True:
        yield draw(block).tolist()


class GoalSearchEnv:
    """Dynamics of one agent's move; holds no agent positions (callers do)."""

    def __init__(self, cfg: EnvConfig) -> None:
        self.cfg = cfg
        self.size = cfg.size
        self.goal_point = cfg.goal.centre
        self.n_agents = len(cfg.starts)
        self.n_areas = len(cfg.areas)
        self._obstacles = tuple((r.x0, r.y0, r.x1, r.y1) for r in cfg.obstacles)
        self._areas = tuple((r.x0, r.y0, r.x1, r.y1) for r in cfg.areas)
        g = cfg.goal
        self._goal = (g.x0, g.y0, g.x1, g.y1)

    def blocked(self, x: float, y: float) -> bool:
        """True outside the walls or inside an obstacle."""
        if x < 0.0 or y < 0.0 or x > self.size or y > self.size:
            return True
        for x0, y0, x1, y1 in self._obstacles:  # noqa: SIM110 (a loop beats any() here)
            if x0 <= x <= x1 and y0 <= y <= y1:
                return True
        return False

    def in_goal(self, x: float, y: float) -> bool:
        x0, y0, x1, y1 = self._goal
        return x0 <= x <= x1 and y0 <= y <= y1

    def area_of(self, x: float, y: float) -> int:
        """Index of the first area containing (x, y) (config validation ensures one does)."""
        for k, (x0, y0, x1, y1) in enumerate(self._areas):
            if x0 <= x <= x1 and y0 <= y <= y1:
                return k
        return 0

    def start_position(self, agent: int, rs: RandomStream) -> tuple[float, float]:
        """A uniformly random point of the agent's own start region."""
        r: Rect = self.cfg.starts[agent]
        return (r.x0 + rs.uniform() * r.width, r.y0 + rs.uniform() * r.height)

    def step(
        self, x: float, y: float, action: int, rs: RandomStream
    ) -> tuple[float, float, float, bool]:
        """(x', y', reward, reached_goal) for one move."""
        cfg = self.cfg
        dx, dy = DIRECTIONS[action]
        if cfg.slip_prob > 0.0 and rs.uniform() < cfg.slip_prob:
            # perpendicular: (dx, dy) -> (dy, dx) or (-dy, -dx)
            dx, dy = (dy, dx) if rs.uniform() < 0.5 else (-dy, -dx)
        nx = x + dx * cfg.step
        ny = y + dy * cfg.step
        if cfg.noise_sigma > 0.0:
            nx += cfg.noise_sigma * rs.normal()
            ny += cfg.noise_sigma * rs.normal()
        if self.blocked(nx, ny):
            return x, y, cfg.reward_step + cfg.reward_bump, False
        if self.in_goal(nx, ny):
            return nx, ny, cfg.reward_goal, True
        return nx, ny, cfg.reward_step, False
