"""Reading the other team's herding: which herds it works, and which way they go.

The opponent's plan is not visible, but its effect is: an enemy agent next to a herd is
probably herding it, and a herd whose cows come nearer the enemy's corral step after step
is being driven there. :class:`CowTrail` remembers where each cow was seen over the last
steps, :func:`advance` measures how far a herd's cows came along the enemy's corral field,
and :func:`escorted` says whether an enemy agent stands close to a herd. All in integers
(cells, field steps), so no decision hinges on float rounding.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from herdteam.tactics.corral import UNREACHED_FROM
from herdteam.tactics.navigation import IntGrid

Cell = tuple[int, int]


class CowTrail:
    """Where each cow was seen, step by step, over the last ``2 * lag`` steps."""

    def __init__(self, lag: int) -> None:
        self.lag = lag
        self._seen: dict[str, deque[tuple[int, int, int]]] = {}

    def record(self, step: int, cows: Mapping[str, Cell]) -> None:
        """This step's sightings (cow id -> cell)."""
        for cow, (x, y) in cows.items():
            trail = self._seen.get(cow)
            if trail is None:
                trail = self._seen[cow] = deque(maxlen=2 * self.lag + 1)
            trail.append((step, x, y))

    def earlier(self, cow: str, step: int) -> Cell | None:
        """The cow's latest cell seen at least ``lag`` and less than ``2 lag`` steps
        before ``step`` (None: not seen then)."""
        trail = self._seen.get(cow)
        if trail is None:
            return None
        for s, x, y in reversed(trail):
            if s <= step - self.lag:
                return (x, y) if s > step - 2 * self.lag else None
        return None


def advance(
    trail: CowTrail,
    step: int,
    ids: Sequence[str],
    positions: npt.NDArray[np.int64],
    field: IntGrid,
) -> tuple[int, int]:
    """How many field steps the herd's cows came nearer ``field``'s corral since the
    trail's lag, summed over the cows seen then and now, and how many such cows there
    were. Cows off every known path (values of ``UNREACHED_FROM`` and more) are left out."""
    total = counted = 0
    for cow, (x, y) in zip(ids, positions.tolist(), strict=True):
        then = trail.earlier(cow, step)
        if then is None:
            continue
        before, after = int(field[then]), int(field[x, y])
        if before >= UNREACHED_FROM or after >= UNREACHED_FROM:
            continue
        total += before - after
        counted += 1
    return total, counted


def escorted(positions: npt.NDArray[np.int64], enemies: Sequence[Cell], reach: int) -> bool:
    """Is an enemy agent within Chebyshev distance ``reach`` of one of the cows?"""
    if not enemies or not len(positions):
        return False
    them = np.asarray(enemies, dtype=np.int64).reshape(-1, 2)
    rel = positions[:, None, :] - them[None, :, :]
    return int(np.abs(rel).max(axis=2).min()) <= reach
