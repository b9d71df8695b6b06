"""``raider``: an adversarial team. Half of it herds (as ``brainbug``); the other half
works against the opponent:

- **the blocker** parks in the entrance of the opponent's corral: the first corral cell
  on the way in from the opponent herd nearest its corral (else from the mean of the
  known cows), where its presence turns arriving cows away;
- **the thieves** drive cows out of the opponent's corral (from behind them, towards the
  entrance) when two or more are seen in it; else they intercept an opponent herd on its
  way in (a cluster with an opponent agent next to it, nearer the opponent's corral than
  ours), standing in front of it to turn it back; with nothing to steal they herd.

The opponent's corral is not in the sim-start: it is estimated
(:class:`~herdteam.tactics.corral.EnemyCorral`: mirrored through the map's centre, then
corrected by the enemy-corral cells the agents perceive). Roles go by the account order:
with six agents three herd, one blocks and two steal (fewer agents: herding first).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.opponents.base import KnownHerd, Point, Target
from herdteam.opponents.brainbug import BrainbugPolicy
from herdteam.tactics.corral import UNREACHED_FROM
from herdteam.tactics.formation import assign_greedy, detour, free_slot, line_slots, reach_along
from herdteam.tactics.geometry import clamp_point, perpendicular, unit
from herdteam.tactics.herd import cluster_labels
from herdteam.tactics.navigation import IntGrid, descend
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

STEAL_MAX_AGE = 30  # steps a sighting of a cow in the opponent's corral stays useful
EXPEL_MIN = 2  # cows in the opponent's corral worth going in for
ESCORT = 6  # an opponent agent this close (Chebyshev) to a herd is herding it
STANDOFF = 1.5
PAIR_FROM = 8
#: (herders, blockers, thieves) by team size
ROLES = {1: (1, 0, 0), 2: (1, 0, 1), 3: (1, 1, 1), 4: (2, 1, 1), 5: (3, 1, 1)}


def herders_for(cows: int) -> int:
    """Few herders, many herds: one per herd, two from ``PAIR_FROM`` cows."""
    return 0 if cows <= 0 else 1 + (cows >= PAIR_FROM)


def roles(n: int) -> tuple[int, int, int]:
    return ROLES.get(n, (n - 3, 1, 2))


class RaiderPolicy(BrainbugPolicy):
    """Herds with half the team, blocks and steals with the rest (module docstring)."""

    name = "raider"

    def reset(self) -> None:
        super().reset()
        self.watch_enemy_corral()
        herders, blockers, _ = roles(len(self.agents))
        self.herders = self.agents[:herders]
        self.blockers = self.agents[herders : herders + blockers]
        self.thieves = self.agents[herders + blockers :]

    def plan(self, view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        efield = self.enemy_corral_field(view, now)
        pos = now.positions
        herds = self.clusters(view, field)
        targets: dict[str, Target] = {}
        thieves = [a for a in self.thieves if a in pos]
        job = self.expel(view, efield, len(thieves)) or self.intercept(view, herds, efield, thieves)
        if job and thieves:
            slots, gcm, radius = job
            for a, k in assign_greedy({a: pos[a] for a in thieves}, slots).items():
                targets[a] = detour(pos[a], gcm, radius, slots[k])
        pool = {a: pos[a] for a in [*self.herders, *thieves] if a in pos and a not in targets}
        staffed = self.groups.assign(herds, pool, lambda h: herders_for(h.size), now.step)
        targets.update(self.drive([(g.members, h) for g, h in staffed], now, view.obstacles))
        park = self.park_spot(herds, efield)
        for a in self.blockers:
            if a in pos:
                targets[a] = park
        return self.explore_rest(view, now, targets, [h.gcm for _, h in staffed])

    # --- the opponent's corral ---------------------------------------------------------

    def entrance_from(self, efield: IntGrid, point: Point) -> Point:
        """The first opponent-corral cell on the way in from ``point``."""
        cell = (
            min(max(round(point[0]), 0), self.width - 1),
            min(max(round(point[1]), 0), self.height - 1),
        )
        dist = int(efield[cell])
        if dist >= UNREACHED_FROM:  # UNREACHED itself is larger
            return self.enemy.rect.center
        x, y = descend(efield, cell, dist)
        return (float(x), float(y))

    def park_spot(self, herds: list[KnownHerd], efield: IntGrid) -> Point:
        """The blocker's cell: the entrance on the way of the herd nearest the opponent's
        corral (else of the mean of the known herds, else of the map's centre)."""
        if herds:
            near = min(herds, key=lambda h: (self.enemy_field.distance(efield, h.gcm), h.gcm))
            origin = near.gcm
        else:
            origin = ((self.width - 1) / 2.0, (self.height - 1) / 2.0)
        return self.entrance_from(efield, origin)

    def expel(
        self, view: TeamView, efield: IntGrid, thieves: int
    ) -> tuple[list[Point], Point, float] | None:
        """Slots behind the biggest bunch of cows in the opponent's corral, to drive it
        out through the entrance; None when fewer than ``EXPEL_MIN`` are known there."""
        if thieves <= 0:
            return None
        r = self.enemy.rect
        pos = view.cow_positions(max_age=STEAL_MAX_AGE)
        cows = pos[r.holds(pos)].astype(np.int64)
        if len(cows) < EXPEL_MIN:
            return None
        labels = cluster_labels(cows, 3)
        biggest = int(np.bincount(labels).argmax())
        bunch = cows[labels == biggest]
        gcm = (float(bunch[:, 0].mean()), float(bunch[:, 1].mean()))
        mouth = self.entrance_from(efield, ((self.width - 1) / 2.0, (self.height - 1) / 2.0))
        out = unit(mouth[0] - gcm[0], mouth[1] - gcm[1])
        if out == (0.0, 0.0):
            out = unit((self.width - 1) / 2.0 - gcm[0], (self.height - 1) / 2.0 - gcm[1])
        return self._slots_behind(bunch, gcm, out, thieves, view)

    def intercept(
        self, view: TeamView, herds: list[KnownHerd], efield: IntGrid, thieves: list[str]
    ) -> tuple[list[Point], Point, float] | None:
        """Slots in front of the opponent herd nearest the opponent's corral."""
        if not thieves or not view.enemies or not herds:
            return None
        enemies = np.asarray(view.enemies, dtype=np.float64).reshape(-1, 2)
        best: tuple[int, KnownHerd] | None = None
        for h in herds:
            near = np.abs(enemies - np.asarray(h.gcm)).max(axis=1).min() <= ESCORT + h.radius
            theirs = self.enemy_field.distance(efield, h.gcm)
            if near and theirs < h.distance and (best is None or theirs < best[0]):
                best = (theirs, h)
        if best is None:
            return None
        h = best[1]
        goal = self.enemy_field.herd_goal(efield, h.gcm)
        towards = unit(goal[0] - h.gcm[0], goal[1] - h.gcm[1])
        if towards == (0.0, 0.0):
            return None
        # "Behind" a herd that should go away from the opponent's corral is its front.
        back = (-towards[0], -towards[1])
        return self._slots_behind(h.positions, h.gcm, back, len(thieves), view)

    def _slots_behind(
        self,
        cows: npt.NDArray[np.int64],
        gcm: Point,
        way: tuple[float, float],
        n: int,
        view: TeamView,
    ) -> tuple[list[Point], Point, float]:
        """``n`` slots on a line behind ``cows`` for driving them along ``way``."""
        back = (-way[0], -way[1])
        d = reach_along(cows, gcm, back) + STANDOFF
        centre = (gcm[0] + d * back[0], gcm[1] + d * back[1])
        slots = [
            free_slot(clamp_point(p, self.width, self.height), gcm, view.obstacles)
            for p in line_slots(centre, perpendicular(way), n)
        ]
        rel = cows.astype(np.float64) - np.asarray(gcm)
        radius = float(numerics.hypot_np(rel[:, 0], rel[:, 1]).max()) if len(rel) else 0.0
        return slots, gcm, radius
