"""``strombom``: the Strömbom et al. (2014) shepherding heuristic, one flock per shepherd.

Flocks are the connected components (Chebyshev distance <= 3) of the remembered cows,
ranked by size over path length to the corral. Every flock gets a shepherd (the nearest
free agent), flocks of 8 and 16 cows a second and a third; agents left over explore.

The flock's lead shepherd follows the heuristic with r_a = 2 (peer-teams.md): if every
cow lies within f_N = r_a N^(2/3) of the flock's centre (GCM), *drive*: go to
P_d = GCM + r_a sqrt(N) unit(GCM - goal), at least one cell behind the last cow and at
most ``R_S`` - 1 (the paper's sheep notice the dog within r_s = 65; cows here notice an
agent within four cells, and a herd pushed from farther than a cell or two off only packs
tighter, so the formula alone would stand the dog out of reach); else *collect*: go to
P_c = A_f + r_a unit(A_f - GCM), A_f the cow farthest from the GCM, which pushes it back to
the flock (cows already in the corral are never collected). The goal is a few cells down
the corral field from the GCM (the way into the corral round fences). Within 3 r_a of a
cow a shepherd slows down (it moves on two steps of three). The second and third
shepherd drive from points turned 40 degrees to either side.
"""

from __future__ import annotations

import math

import numpy as np

from herdteam import numerics
from herdteam.opponents.base import KnownHerd, Point, RuleTeam, Target
from herdteam.protocol.messages import Direction
from herdteam.tactics.assignment import HerdGroups
from herdteam.tactics.corral import Corral
from herdteam.tactics.formation import detour, free_slot, reach_along
from herdteam.tactics.geometry import clamp_point, rotate, unit
from herdteam.tactics.navigation import IntGrid
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

LINK = 3
LOOKAHEAD = 6  # cells of the corral field followed for the goal
R_A = 2.0  # sheep-sheep repulsion range of the paper (cells here)
#: The drive point is at most R_S - 1 cells behind the last cow. A cow notices an agent
#: within four cells (the paper's sheep within r_s = 65), but measured on the 2008 map and
#: generated maps a shepherd 1.5 cells off herds best (3 cells off: half the cows).
R_S = 2.5
FLANK = 40.0  # degrees off the drive direction for the second and third shepherd
SLOW_PERIOD = 3  # near cows a shepherd skips one step in this many


def shepherds_for(cows: int) -> int:
    """One shepherd per flock; a second from 8 cows, a third from 16."""
    return 0 if cows <= 0 else 1 + (cows >= 8) + (cows >= 16)


def strombom_point(
    h: KnownHerd, home: Corral | None = None, r_a: float = R_A
) -> tuple[Point, bool]:
    """The lead shepherd's target and whether it is driving (else collecting). Cows
    already in ``home`` (the corral) are never collected: they are where they should be."""
    n = h.size
    rel = h.positions.astype(np.float64) - np.asarray(h.gcm)
    dist = numerics.hypot_np(rel[:, 0], rel[:, 1])
    if home is not None:
        dist = np.where(home.holds(h.positions), -1.0, dist)
    far = int(np.argmax(numerics.fixed_np(dist)))
    # |far| <= r_a n^(2/3), cubed (no pow: its last bits differ between machines)
    reach = float(dist[far]) / r_a
    if reach <= 0.0 or reach * reach * reach <= n * n:
        return drive_point(h, 0.0, r_a), True
    ax, ay = (float(v) for v in h.positions[far])
    ux, uy = unit(ax - h.gcm[0], ay - h.gcm[1])
    return (ax + r_a * ux, ay + r_a * uy), False


def drive_point(h: KnownHerd, turn: float, r_a: float = R_A) -> Point:
    """P_d, turned by ``turn`` degrees round the GCM: r_a sqrt(N) from it, but at least a
    cell behind the last cow and within the cows' range ``R_S`` of it."""
    hx, hy = h.heading
    back = rotate((-hx, -hy), turn)
    reach = reach_along(h.positions, h.gcm, back)
    d = min(max(r_a * math.sqrt(h.size), reach + 1.0), reach + R_S - 1.0)
    return (h.gcm[0] + d * back[0], h.gcm[1] + d * back[1])


class StrombomPolicy(RuleTeam):
    """Strömbom's collect/drive heuristic for a team of shepherds (module docstring)."""

    name = "strombom"

    def reset(self) -> None:
        self.groups: HerdGroups[KnownHerd] = HerdGroups()

    def flocks(self, view: TeamView, field: IntGrid) -> list[KnownHerd]:
        """The flocks, biggest for their way to the corral first."""
        out = self.component_herds(view, field, LINK, LOOKAHEAD)
        out.sort(key=lambda h: (-h.size / (h.distance + 20.0), h.gcm))
        return out

    def plan(self, view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        flocks = self.flocks(view, field)
        staffed = self.groups.assign(
            flocks, now.positions, lambda h: shepherds_for(h.size), now.step
        )
        pos = now.positions
        targets: dict[str, Target] = {}
        for g, h in staffed:
            for rank, a in enumerate(g.members):
                if rank == 0:
                    point, _ = strombom_point(h, self.corral)
                else:
                    point = drive_point(h, FLANK if rank % 2 else -FLANK)
                point = free_slot(
                    clamp_point(point, self.width, self.height), h.gcm, view.obstacles
                )
                targets[a] = self.slow_near_cows(
                    view, pos[a], h, detour(pos[a], h.gcm, h.radius, point)
                )
        return self.explore_rest(view, now, targets, [h.gcm for _, h in staffed])

    def slow_near_cows(
        self, view: TeamView, pos: tuple[int, int], h: KnownHerd, target: Point
    ) -> Target:
        """Within 3 r_a of a cow, wait every third step (the paper's slowing down)."""
        rel = h.positions - np.asarray(pos)
        near = float(np.abs(rel).max(axis=1).min()) <= 3 * R_A
        if near and view.step % SLOW_PERIOD == 0:
            return Direction.SKIP
        return target
