"""``brainbug``: after the MAPC 2010 winner (peer-teams.md).

- **Clusters** of remembered cows (Chebyshev distance <= 3, connected components), ranked
  by their path length to the corral (the corral field at the cluster's centre), nearest
  first.
- **Shepherds per cluster by size**: 1 cow -> 1, 2-5 -> 2, 6-15 -> 3, more -> 4, taken
  in rank order from the nearest free agents (an agent keeps its cluster from step to
  step while the cluster keeps its cows).
- **The drive line** runs perpendicular to the path (the corral field followed from the
  cluster's centre), behind the last cow (the one farthest back along the path), 3k-2
  cells long for k shepherds, with k evenly spaced points, each taken by the nearest
  shepherd; a shepherd on the wrong side goes round the cluster.
- Agents with no cluster explore (a remembered cow nobody drives, else the least
  recently seen block).
"""

from __future__ import annotations

import numpy as np

from herdteam.opponents.base import KnownHerd, Point, RuleTeam, Target
from herdteam.tactics.assignment import HerdGroups
from herdteam.tactics.formation import (
    assign_greedy,
    detour,
    free_slot,
    line_slots,
    reach_along,
)
from herdteam.tactics.geometry import clamp_point, perpendicular
from herdteam.tactics.navigation import IntGrid
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

LINK = 3  # Chebyshev distance linking two cows of one cluster
LOOKAHEAD = 5  # cells of path followed for the drive direction
BEHIND = 1.0  # cells between the drive line and the last cow
SPACING = 3.0  # between the line's points (a line of 3k-2 cells)


def shepherds_for(cows: int) -> int:
    """Brainbug's table: 1 -> 1, 2-5 -> 2, 6-15 -> 3, more -> 4."""
    if cows <= 0:
        return 0
    if cows == 1:
        return 1
    if cows <= 5:
        return 2
    return 3 if cows <= 15 else 4


def drive_line(h: KnownHerd, k: int) -> list[Point]:
    """k points on the line perpendicular to ``h``'s path, ``BEHIND`` cells behind its
    last cow."""
    hx, hy = h.heading
    d = reach_along(h.positions, h.gcm, (-hx, -hy)) + BEHIND
    centre = (h.gcm[0] - d * hx, h.gcm[1] - d * hy)
    return line_slots(centre, perpendicular((hx, hy)), k, SPACING)


class BrainbugPolicy(RuleTeam):
    """Brainbug-style herding team (see the module docstring)."""

    name = "brainbug"

    def reset(self) -> None:
        self.groups: HerdGroups[KnownHerd] = HerdGroups()

    def clusters(self, view: TeamView, field: IntGrid) -> list[KnownHerd]:
        """The clusters, nearest the corral (by path) first."""
        herds = self.component_herds(view, field, LINK, LOOKAHEAD)
        herds.sort(key=lambda h: (h.distance, -h.size, h.gcm))
        return herds

    def drive(
        self, staffed: list[tuple[list[str], KnownHerd]], now: TeamStep, obstacles: np.ndarray
    ) -> dict[str, Target]:
        """Each cluster's shepherds on its drive line."""
        pos = now.positions
        targets: dict[str, Target] = {}
        for members, h in staffed:
            line = [
                free_slot(clamp_point(p, self.width, self.height), h.gcm, obstacles)
                for p in drive_line(h, len(members))
            ]
            for a, k in assign_greedy({a: pos[a] for a in members}, line).items():
                targets[a] = detour(pos[a], h.gcm, h.radius, line[k])
        return targets

    def plan(self, view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        herds = self.clusters(view, field)
        staffed = self.groups.assign(
            herds, now.positions, lambda h: shepherds_for(h.size), now.step
        )
        targets = self.drive([(g.members, h) for g, h in staffed], now, view.obstacles)
        return self.explore_rest(view, now, targets, [h.gcm for _, h in staffed])
