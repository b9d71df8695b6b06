"""``formation``: a team in the style of the 2008 Jason team (peer-teams.md).

- **Herds.** The remembered cows outside the corral are clustered from seeds: the cow
  nearest the mean of the cows not yet clustered, grown transitively by distance < 3,
  capped at 15 cows (:func:`~herdteam.tactics.herd.seeded_clusters`). Herds are worked
  biggest-and-nearest first (size over corral-path length).
- **Groups.** A herd gets a group of herders sized by the herd (``GROUP_SIZE``: one, two
  from 8 cows; Jason's bigger formations herded fewer cows here, docs/opponents.md); a
  group follows its herd from step to step by the cows they share, recruits the nearest
  free agents when its herd grows and lets the farthest go when it shrinks, and dissolves
  when its cows are all home or lost.
- **Formation.** From the herd's mean a path is followed down the corral field for
  max(4, radius + 1) cells; the formation's base point lies behind the herd, opposite that
  direction, just beyond its last cow; slots are spaced by 3 across, each pair one cell
  further back (one in the middle, pairs to the flanks); slots go to agents greedily by
  path length, and an agent on the wrong side circles round the herd to its slot. When
  the herd has not moved for a while with its herders in position, the formation turns
  by an angle (alternating sides, wider each time) until it moves again.
- **Explorers.** Agents without a group explore in pairs, one map strip per pair: the
  explorer heads for the least recently seen block of its strip (or a remembered cow
  nobody works), its partner keeps about twice the perception distance off to the side.
"""

from __future__ import annotations

from herdteam import numerics
from herdteam.opponents.base import KnownHerd, Point, RuleTeam, Target
from herdteam.tactics.assignment import HerdGroups
from herdteam.tactics.formation import (
    assign_greedy,
    detour,
    free_slot,
    reach_along,
    wedge_slots,
)
from herdteam.tactics.geometry import clamp_point, rotate
from herdteam.tactics.herd import seeded_clusters
from herdteam.tactics.navigation import BoolGrid, IntGrid
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

LINK = 3.0  # cows closer than this (Euclidean) are one herd
CAP = 15  # cows per cluster at most
MAX_HERDS = 30
#: herders per herd by its size: (at least this many cows, herders)
GROUP_SIZE = ((8, 2), (1, 1))
STANDOFF = 1.0  # cells between the base point and the last cow
SPACING = 3.0
SIDE_OFFSET = 1.0
STALL_STEPS = 24  # a herd whose mean moved less than STALL_MOVE cells in this many steps
STALL_MOVE = 1.5
READY = 2.5  # a group is in position when every herder is this close to its slot
TURN = 30.0  # degrees per formation turn
MAX_TURN = 90.0


def group_size(cows: int) -> int:
    for at_least, herders in GROUP_SIZE:
        if cows >= at_least:
            return herders
    return 0


class FormationPolicy(RuleTeam):
    """Jason-2008-style herding team (see the module docstring)."""

    name = "formation"

    def reset(self) -> None:
        self.groups: HerdGroups[KnownHerd] = HerdGroups()

    # --- herds and groups -----------------------------------------------------------------

    def herds(self, view: TeamView, field: IntGrid) -> list[KnownHerd]:
        ids, pos = self.known_cows(view)
        herds = [
            self.make_herd([ids[i] for i in idx.tolist()], pos[idx], field)
            for idx in seeded_clusters(pos, LINK, CAP, MAX_HERDS)
        ]
        herds.sort(key=lambda h: (-h.size / (h.distance + 20.0), h.gcm))
        return herds

    # --- the formation ----------------------------------------------------------------------

    def slots(self, h: KnownHerd, n: int, turn: float, obstacles: BoolGrid) -> list[Point]:
        hx, hy = h.heading
        back = rotate((-hx, -hy), turn)
        reach = reach_along(h.positions, h.gcm, back)
        d = reach + STANDOFF
        base = (h.gcm[0] + d * back[0], h.gcm[1] + d * back[1])
        return [
            free_slot(clamp_point(p, self.width, self.height), h.gcm, obstacles)
            for p in wedge_slots(base, back, n, SPACING, SIDE_OFFSET)
        ]

    # --- one step ---------------------------------------------------------------------------

    def plan(self, view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        herds = self.herds(view, field)
        staffed = self.groups.assign(herds, now.positions, lambda h: group_size(h.size), now.step)
        pos = now.positions
        targets: dict[str, Target] = {}
        for g, h in staffed:
            slots = self.slots(h, len(g.members), g.turn, view.obstacles)
            chosen = assign_greedy({a: pos[a] for a in g.members}, slots)
            for a, k in chosen.items():
                targets[a] = detour(pos[a], h.gcm, h.radius, slots[k])
            off = max(numerics.fixed_dist(pos[a], slots[k]) for a, k in chosen.items())
            ready = off <= numerics.fixed(READY)
            g.turn_when_stuck(now.step, ready, STALL_STEPS, STALL_MOVE, TURN, MAX_TURN)
        free = [a for a in now.names if a not in targets]
        claimed = [h.gcm for _, h in staffed]
        taken: list[Point] = []
        self.explore_pairs(view, free, pos, claimed, taken, targets)
        return targets
