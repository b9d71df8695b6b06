"""One step as the team sees it: where its agents stand, the cows in sight, what blocks.

A move fails when its target cell is off the grid, an obstacle, or holds an agent or a cow
at the start of the step, so every rule-based team asks the same question before moving;
:class:`TeamStep` answers it once per step for all agents.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from herdteam.protocol.messages import Perception
from herdteam.teamview import TeamView

BoolGrid = npt.NDArray[np.bool_]
Cell = tuple[int, int]


def seen_cows(perceptions: Mapping[str, Perception]) -> dict[str, Cell]:
    """Cow id -> cell of the cows some agent sees this step."""
    seen: dict[str, Cell] = {}
    for p in perceptions.values():
        for cid, x, y in p.cows:
            seen[cid] = (x, y)
    return seen


class TeamStep:
    """This step's agents (only those that perceived: a disconnected one is absent), the
    cows in sight, and :meth:`blocked`: off the grid, a known obstacle, a ``no_go`` cell,
    or a cell holding one of our agents, a cow in sight or an enemy in sight."""

    def __init__(
        self, view: TeamView, perceptions: Mapping[str, Perception], no_go: BoolGrid
    ) -> None:
        self.step = view.step
        self.perceptions = perceptions
        self.names = sorted(perceptions)
        self.positions: dict[str, Cell] = {n: perceptions[n].position for n in self.names}
        self.cows = seen_cows(perceptions)
        occupied: set[Cell] = set(self.positions.values())
        occupied.update(self.cows.values())
        occupied.update(view.enemies)
        self.occupied = occupied
        self._obstacles = view.obstacles
        self._no_go = no_go
        self._w, self._h = view.width, view.height

    def blocked(self, x: int, y: int) -> bool:
        if not (0 <= x < self._w and 0 <= y < self._h):
            return True
        return bool(self._obstacles[x, y] or self._no_go[x, y]) or (x, y) in self.occupied
