"""The team's shared picture of the world, merged from all six local perceptions.

The server only gives each agent a 17x17 window; the team may pool what it sees. A
:class:`TeamView` keeps, on ``[x, y]``-indexed grids of the simulation's size:

- ``obstacles``: obstacles ever seen (obstacles never move);
- ``last_seen``: the step each cell was last perceived (-1: never), for exploration;
- cows by id with the step they were last seen (their *age* is ``step - seen``); a
  remembered cow is forgotten as soon as its remembered cell is seen again without it;
- ally positions this step, and enemy agents seen this step.

It is pure bookkeeping (no I/O, no randomness) and vectorised over cells, so it costs a
fraction of a millisecond per step even for six 289-cell perceptions.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam.protocol.messages import Content, Perception, SimStart

BoolGrid = npt.NDArray[np.bool_]
IntGrid = npt.NDArray[np.int32]

_UNKNOWN = np.uint8(Content.UNKNOWN)
_OBSTACLE = np.uint8(Content.OBSTACLE)
_COW = np.uint8(Content.COW)
_ENEMY = np.uint8(Content.ENEMY)


@dataclass(frozen=True, slots=True)
class CowSighting:
    cow_id: str
    x: int
    y: int
    seen_step: int


class TeamView:
    """Team-wide map knowledge; call :meth:`update` once per step with all perceptions."""

    def __init__(self, sim: SimStart) -> None:
        self.sim = sim
        self.width = sim.gsizex
        self.height = sim.gsizey
        shape = (self.width, self.height)
        self.obstacles: BoolGrid = np.zeros(shape, dtype=np.bool_)
        self.last_seen: IntGrid = np.full(shape, -1, dtype=np.int32)
        self.step = -1
        self.allies: dict[str, tuple[int, int]] = {}
        self.enemies: list[tuple[int, int]] = []
        # Cows live in growable parallel arrays indexed through ``_cow_index`` so that
        # forgetting stale sightings is one vectorised pass.
        self._cow_index: dict[str, int] = {}
        self._cow_ids: list[str] = []
        self._cow_xy = np.zeros((0, 2), dtype=np.int32)
        self._cow_seen = np.zeros(0, dtype=np.int32)
        # Which cells this update saw, and saw a cow on: the update's number stamped on
        # two grids kept across updates (no two fresh grids and no grid-wide mask a step).
        self._updates = 0
        self._seen_in: IntGrid = np.zeros(shape, dtype=np.int32)
        self._cow_in: IntGrid = np.zeros(shape, dtype=np.int32)

    # --- updating ---------------------------------------------------------------------

    def update(self, perceptions: Mapping[str, Perception]) -> None:
        """Fold one step's perceptions (agent name -> perception) into the view."""
        if not perceptions:
            return
        step = max(p.step for p in perceptions.values())
        self.step = step
        self.allies = {name: p.position for name, p in perceptions.items()}
        # All perceived cells of the step at once: one concatenation, then grid writes.
        xs = np.concatenate([p.xs for p in perceptions.values()])
        ys = np.concatenate([p.ys for p in perceptions.values()])
        cs = np.concatenate([p.contents for p in perceptions.values()])
        keep = ((cs & _UNKNOWN) == 0) & (xs >= 0) & (xs < self.width)
        keep &= (ys >= 0) & (ys < self.height)
        xs, ys, cs = xs[keep], ys[keep], cs[keep]
        self._updates += 1
        stamp = self._updates
        self._seen_in[xs, ys] = stamp
        obstacle = (cs & _OBSTACLE) != 0
        self.obstacles[xs[obstacle], ys[obstacle]] = True
        cow = (cs & _COW) != 0
        self._cow_in[xs[cow], ys[cow]] = stamp
        em = (cs & _ENEMY) != 0
        self.enemies = sorted(set(zip(xs[em].tolist(), ys[em].tolist(), strict=True)))
        self.last_seen[xs, ys] = step
        self._remember_cows(perceptions)
        self._forget_moved_cows(step, stamp)

    def _remember_cows(self, perceptions: Mapping[str, Perception]) -> None:
        # Flat lists, not a list of (x, y) pairs: numpy reads those far faster.
        ids: list[str] = []
        xs: list[int] = []
        ys: list[int] = []
        steps: list[int] = []
        for p in perceptions.values():
            cows = p.cows
            if cows:
                i, x, y = zip(*cows, strict=True)  # one pass for the three columns
                ids.extend(i)
                xs.extend(x)
                ys.extend(y)
                steps.extend([p.step] * len(cows))
        if not ids:
            return
        index = self._cow_index
        new = [c for c in ids if c not in index]
        if new:
            for cid in dict.fromkeys(new):  # first-seen order, no repeats
                index[cid] = len(self._cow_ids)
                self._cow_ids.append(cid)
            grow = len(self._cow_ids) - len(self._cow_seen)
            self._cow_xy = np.vstack([self._cow_xy, np.zeros((grow, 2), dtype=np.int32)])
            self._cow_seen = np.concatenate([self._cow_seen, np.full(grow, -1, np.int32)])
        idx = np.fromiter(map(index.__getitem__, ids), np.intp, len(ids))
        # a cow several agents see: the last sighting wins, as one row-wise assignment
        self._cow_xy[idx, 0] = xs
        self._cow_xy[idx, 1] = ys
        self._cow_seen[idx] = steps

    def _forget_moved_cows(self, step: int, stamp: int) -> None:
        seen = self._cow_seen
        if not len(seen):
            return
        # Remembered cows not re-seen this step ...
        old = ((seen >= 0) & (seen < step)).nonzero()[0]
        if not len(old):
            return
        x, y = self._cow_xy[old, 0], self._cow_xy[old, 1]
        inside = (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
        if not inside.all():
            old, x, y = old[inside], x[inside], y[inside]
        # ... whose old cell was seen empty of cows have moved on.
        cell = x.astype(np.intp) * self.height + y
        stale = (self._seen_in.reshape(-1)[cell] == stamp) & (
            self._cow_in.reshape(-1)[cell] != stamp
        )
        seen[old[stale]] = -1

    # --- queries ----------------------------------------------------------------------

    def cows(self, max_age: int | None = None) -> list[CowSighting]:
        """Remembered cows, newest knowledge only; ``max_age`` drops older sightings."""
        out = []
        for idx in np.flatnonzero(self._cow_seen >= 0).tolist():
            seen = int(self._cow_seen[idx])
            if max_age is not None and self.step - seen > max_age:
                continue
            x, y = self._cow_xy[idx].tolist()
            out.append(CowSighting(self._cow_ids[idx], x, y, seen))
        return out

    def cow_positions(self, max_age: int | None = None) -> npt.NDArray[np.int32]:
        """(n, 2) array of remembered cow positions (same filter as :meth:`cows`)."""
        keep = self._cow_seen >= 0
        if max_age is not None:
            keep &= (self.step - self._cow_seen) <= max_age
        return self._cow_xy[keep].copy()

    def in_corral(self, x: int, y: int) -> bool:
        s = self.sim
        return s.corralx0 <= x <= s.corralx1 and s.corraly0 <= y <= s.corraly1

    def is_free(self, x: int, y: int) -> bool:
        """Inside the grid and not a known obstacle (agents and cows not considered)."""
        return 0 <= x < self.width and 0 <= y < self.height and not self.obstacles[x, y]
