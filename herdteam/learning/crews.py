"""Learnt crews: how many agents the contest layer sends to each herd (issue 22).

The contest layer ranks the herds and gives each, best first, its nearest free agents. How
many was a hand rule (one for a lone cow or two, two up to six cows, three beyond). Here
a table decides it: per herd and step, the choice of a *crew* of 0-3 agents (0: leave the
herd this step, its agents go to the next one) in a state of the herd's size, its corral
field distance, the enemy agents working it, the nearest free agent's distance, whether an
agent sent to another herd already stands near it and whether our corral leaks
(docs/contest.md, "Learnt crews").

What a choice earns: the progress its herd's cows made down the corral potential over the
next ``HORIZON`` steps (the cells of the team's map, as last seen; a cow scored counts its
whole way in, one that walks out again counts back), minus ``cost`` per agent and step of
the crew. ``cost`` is the price of an agent: what an agent's step is worth elsewhere, so
a crew is worth its agents only where they herd more than that. Each (state, crew) keeps
the running mean of what its choices earned (a bandit's value, learning rate one over the
visits), so tables of many games hold the mean over all of them.

Exploring and ties keep a crew too: every ``EXPLORE_PERIOD`` steps each state, with the
team's exploration rate, plays one uniform crew for the period, and ties (every crew of
an empty table) are broken by an order drawn once per game, so empty tables play a
consistent random crew policy rather than a new one each step.
Values are compared in fixed point (:func:`herdteam.numerics.fixed_np`); the sums are of
whole numbers and the update is one IEEE division: the same on any machine.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.learning.knowledge import EVERY_GRID, TableKey

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

CREWS = (0, 1, 2, 3)  # the agents a herd may be given this step
SIZE_EDGES = (3, 7, 13)  # cows: 1-2, 3-6, 7-12, 13+ (the hand rule's steps at 2 and 6)
DISTANCE_EDGES = (10, 25, 50)  # corral field distance (cells)
RIVAL_EDGES = (1, 3)  # enemy agents working the herd: 0, 1-2, 3+
NEAR_EDGES = (10, 25)  # Chebyshev cells from the herd's centre to the nearest free agent
COVER_REACH = 8  # Chebyshev cells: a herd this near an agent sent elsewhere is covered
HORIZON = 100  # steps over which a choice's progress is measured
EXPLORE_PERIOD = 100  # steps an exploring state keeps its crew
#: the state's axes: size, distance, rivals, nearest agent, covered, leaks
STATE_SHAPE = (
    len(SIZE_EDGES) + 1, len(DISTANCE_EDGES) + 1, len(RIVAL_EDGES) + 1, len(NEAR_EDGES) + 1,
    2, 2,
)  # fmt: skip
N_STATES = int(np.prod(STATE_SHAPE))
N_CREWS = len(CREWS)
#: what a crew table's cells mean (the table file's ``action_frame`` of its entry)
CREW_FRAME = "crew-v2"
CREW_TABLE = "crew"  # the entry's one "behaviour" name


def crew_key(d: int, a: int) -> TableKey:
    """The crew table's entry in the team's knowledge: one table for every map and
    team (its state does not depend on the grid), stored as one agent's one behaviour."""
    return TableKey(d, a, EVERY_GRID, N_STATES, (CREW_TABLE,), N_CREWS, CREW_FRAME, 1)


def rule_crew(size: int) -> int:
    """The hand rule the table replaces (``ContestConfig.crews = false`` plays it)."""
    return 1 if size <= 2 else (2 if size <= 6 else 3)


@dataclass(frozen=True, slots=True)
class HerdScene:
    """What the crew choice of one herd sees (besides the herd's size)."""

    distance: int  # the herd's corral field distance (cells)
    rivals: int  # enemy agents working it
    nearest: int  # Chebyshev cells from its centre to the nearest free agent
    covered: bool  # an agent of ours already sent elsewhere stands within COVER_REACH
    free: int  # free agents left


def crew_state(size: int, scene: HerdScene, leaks: bool) -> int:
    """The state of a herd's crew choice (an index below ``N_STATES``)."""
    s = int(np.searchsorted(SIZE_EDGES, size, side="right"))
    d = int(np.searchsorted(DISTANCE_EDGES, scene.distance, side="right"))
    r = int(np.searchsorted(RIVAL_EDGES, scene.rivals, side="right"))
    n = int(np.searchsorted(NEAR_EDGES, scene.nearest, side="right"))
    return int(np.ravel_multi_index((s, d, r, n, int(scene.covered), int(leaks)), STATE_SHAPE))


def summary(q: FloatArray, m: IntArray) -> list[str]:
    """What a crew table plays, in words: per herd size and field distance (herds no
    enemy works), the crew of the best visit-weighted mean value over the other features
    (the nearest agent's distance, covered, whether the corral leaks) and the choices
    behind it."""
    shape = (*STATE_SHAPE, N_CREWS)
    qs = np.asarray(q, np.float64).reshape(shape)[:, :, 0]  # rivals 0
    ms = np.asarray(m, np.int64).reshape(shape)[:, :, 0]
    others = (2, 3, 4)  # nearest agent, covered, leaks
    visits = ms.sum(axis=others)
    mean = np.divide((qs * ms).sum(axis=others), visits, out=np.zeros(visits.shape),
                     where=visits > 0)  # fmt: skip
    sizes = _bin_names(SIZE_EDGES, "cows")
    dists = _bin_names(DISTANCE_EDGES, "cells")
    lines = ["crews of herds no enemy works (crew, choices), by size and corral distance:",
             "  " + " | ".join(["size \\ distance", *dists])]  # fmt: skip
    for i, size in enumerate(sizes):
        cells = []
        for j in range(len(dists)):
            n = int(visits[i, j].sum())
            best = int(np.argmax(numerics.fixed_np(mean[i, j]))) if n else None
            cells.append("-" if best is None else f"{CREWS[best]} ({n})")
        lines.append("  " + " | ".join([size, *cells]))
    return lines


def _bin_names(edges: tuple[int, ...], unit: str) -> list[str]:
    lows = (0, *edges) if unit == "cells" else (1, *edges)
    names = [f"{lo}-{hi - 1}" for lo, hi in zip(lows, edges, strict=False)]
    return [*names, f"{edges[-1]}+ {unit}"]


@dataclass(frozen=True, slots=True)
class CrewChoice:
    """One herd's crew this step: its state, the crew and the herd's cows (keys)."""

    state: int
    crew: int
    cows: IntArray


@dataclass(slots=True)
class _Pending:
    step: int
    choices: list[CrewChoice]
    cells: IntArray  # every cow's last known cell (by key) when chosen


class CrewTable:
    """The crew values and visit counts (``N_STATES`` x ``N_CREWS``), the game's tie
    order and the choices still waiting for their ``HORIZON``."""

    def __init__(
        self,
        q: FloatArray | None,
        m: IntArray | None,
        rng: np.random.Generator,
        cost: float,
        learn: bool,
    ) -> None:
        shape = (N_STATES, N_CREWS)
        self.q = np.zeros(shape) if q is None else np.array(q, dtype=np.float64).reshape(shape)
        self.m = np.zeros(shape, np.int64) if m is None else np.array(m, np.int64).reshape(shape)
        self.tie_order = rng.permuted(np.tile(np.arange(N_CREWS), (N_STATES, 1)), axis=1)
        self.cost = cost
        self.explored = np.full(N_STATES, -1, dtype=np.int64)  # per state: crew, or -1
        self.learn = learn
        self._pending: deque[_Pending] = deque()

    def explore(self, rng: np.random.Generator, epsilon: float) -> None:
        """Draw the next ``EXPLORE_PERIOD``'s exploration: each state, with probability
        ``epsilon``, plays one uniform crew for the whole period (a crew's worth shows
        only when it is kept: one step's crew changes nothing a herd does)."""
        coins, crews = rng.random(N_STATES), rng.integers(0, N_CREWS, N_STATES)
        self.explored = np.where(coins < epsilon, crews, -1)

    def choose(self, state: int, free: int) -> int:
        """The crew for a herd in ``state`` with ``free`` agents left: the period's
        exploring crew, else the best value, ties by the game's order; only crews the
        free agents can make up (an exploring crew beyond them takes them all)."""
        valid = min(free, CREWS[-1]) + 1
        if self.explored[state] >= 0:
            return min(int(self.explored[state]), valid - 1)
        values = numerics.fixed_np(self.q[state, :valid])
        best = np.flatnonzero(values == values.max())
        return int(best[np.argmin(self.tie_order[state, best])])

    def record(self, step: int, choices: list[CrewChoice], cells: IntArray) -> None:
        """This step's choices and every cow's last known cell (by key)."""
        if self.learn and choices:
            self._pending.append(_Pending(step, choices, cells.copy()))

    def settle(self, step: int, cells: IntArray, potential: FloatArray) -> None:
        """Credit the choices made ``HORIZON`` steps ago: ``cells`` is every cow's last
        known cell now, ``potential`` the corral potential grid now (both ends of a cow's
        way on the same field: a wall seen meanwhile is no progress)."""
        while self._pending and step - self._pending[0].step >= HORIZON:
            done = self._pending.popleft()
            for c in done.choices:
                p_then, p_now = _at(potential, done.cells[c.cows]), _at(potential, cells[c.cows])
                moved = np.clip(p_then - p_now, -HORIZON, HORIZON)
                self._update(c.state, c.crew, float(moved.sum()) - self.cost * c.crew * HORIZON)

    def _update(self, state: int, crew: int, reward: float) -> None:
        self.m[state, crew] += 1
        self.q[state, crew] += (reward - self.q[state, crew]) / float(self.m[state, crew])


def _at(grid: FloatArray, cells: IntArray) -> FloatArray:
    """``grid`` at ``cells``, each clipped into the grid."""
    w, h = grid.shape
    return grid[np.clip(cells[:, 0], 0, w - 1), np.clip(cells[:, 1], 0, h - 1)]


__all__ = [
    "COVER_REACH",
    "CREWS",
    "CREW_FRAME",
    "CREW_TABLE",
    "HORIZON",
    "N_CREWS",
    "N_STATES",
    "STATE_SHAPE",
    "CrewChoice",
    "CrewTable",
    "HerdScene",
    "crew_key",
    "crew_state",
    "rule_crew",
    "summary",
]
