"""``jason``: the 2008 Jason team's herding rules as peer-teams.md gives them, taken
literally where they are specific (docs/opponents.md says how it differs from
``formation``, which follows some of them loosely).

- **Clusters** (peer-teams.md): seeded at the cow nearest the mean of the cows not yet
  clustered, grown by Euclidean distance < 3 to a member, transitively, up to 15 cows
  (:func:`~herdteam.tactics.herd.seeded_clusters`). A cluster that shares cows with one a
  group works is that group's (the Jason herders merged groups sharing cows).
- **Agents per cluster** (the Jason code's ``has_enough_boys``): a herder and one herdboy
  more per 5 cows, four agents at most: ceil(cows / 5), capped at 4. A cluster is staffed
  by the agents nearest it, clusters nearest an agent first (Jason's herding groups were
  formed by the explorer that saw the cows).
- **The path** (peer-teams.md): a path search over the known map from the herd's mean
  towards the corral's centre (a BFS field from the centre cell, round fences and into the
  corral through its open side), followed for max(4, radius + 1) steps.
- **The base point** (peer-teams.md): behind the herd, opposite the direction to the
  path's end, at the distance of the cow farthest from the corral (along the path) from
  the mean, plus one.
- **Slots** (peer-teams.md): 3 apart across, each flank pair one cell further back (one in
  the middle, pairs to the flanks: :func:`~herdteam.tactics.formation.wedge_slots`). They
  are allocated slot by slot, the middle first, each to the nearest agent left
  (:func:`~herdteam.tactics.formation.assign_in_order`), and kept for 3 steps (the Jason
  herder redefined its formation every 3 cycles).
- **Stall rotation** (peer-teams.md: "if the herd does not move for a while, rotate the
  formation by an angle"): when the herd's mean moved less than 1.5 cells in 15 steps with
  every herder within 5 cells of one of its cows, the formation turns 45 degrees towards
  the side the path bends to further on (where the herd has to go next), then 90, then
  45 and 90 to the other side, round again; it straightens once the herd moves.
- **Explorers** (peer-teams.md): pairs, one of three map strips per pair, the scout twice
  the perception distance off to the side (:meth:`RuleTeam.explore_pairs`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.opponents.base import KnownHerd, Point, RuleTeam, Target
from herdteam.tactics.assignment import Group, HerdGroups
from herdteam.tactics.corral import Corral, CorralField
from herdteam.tactics.formation import assign_in_order, detour, free_slot, wedge_slots
from herdteam.tactics.geometry import clamp_cell, clamp_point, rotate
from herdteam.tactics.herd import seeded_clusters
from herdteam.tactics.navigation import BoolGrid, IntGrid, descend_towards
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

LINK = 3.0  # cows closer than this (Euclidean) are one cluster
CAP = 15  # cows per cluster at most
MAX_HERDS = 30
COWS_PER_AGENT = 5  # a herdboy more per this many cows ...
MAX_GROUP = 4  # ... up to a herder and three herdboys
STANDOFF = 1.0  # the base point lies this far beyond the farthest cow's distance
SPACING = 3.0
SIDE_OFFSET = 1.0
HOLD_STEPS = 3  # a formation is redefined every this many steps
STALL_STEPS = 15  # the herd's mean moved less than STALL_MOVE cells in this many steps
STALL_MOVE = 1.5
FEAR = 5  # a herder within this Chebyshev distance of a cow is at the herd
TURN = 45.0  # degrees per stall


def group_size(cows: int) -> int:
    """A herder and a herdboy more per ``COWS_PER_AGENT`` cows, at most ``MAX_GROUP``."""
    return min(MAX_GROUP, -(-cows // COWS_PER_AGENT)) if cows > 0 else 0


def next_turn(turn: float, bend: float) -> float:
    """The stall rule's next angle: +45, +90, -45, -90 and round again, the first sign
    the path's ``bend`` (+1 or -1); ``turn`` is the current angle (0: straight)."""
    if turn == 0.0:
        return math.copysign(TURN, bend)
    if abs(turn) < 2 * TURN:
        return 2 * turn
    return -math.copysign(TURN, turn)


def turn_when_stalled(g: Group, step: int, ready: bool, bend: float) -> float:
    """Turn ``g``'s formation by :func:`next_turn` when its herd stalled for
    ``STALL_STEPS`` with the group ``ready`` (time spent getting there does not count);
    straighten it when the herd moved twice ``STALL_MOVE``. Returns the turn."""
    if not g.track:
        return g.turn
    now = g.track[-1][1]
    if not ready:
        last = g.track[-1]
        g.track.clear()
        g.track.append(last)
        return g.turn
    old = [p for s, p in g.track if s <= step - STALL_STEPS]
    if not old:
        return g.turn
    moved = numerics.fixed(numerics.dist(old[-1], now))
    if moved < numerics.fixed(STALL_MOVE):
        g.turn = next_turn(g.turn, bend)
        g.turns += 1
        g.track.clear()
        g.track.append((step, now))
    elif moved >= numerics.fixed(2 * STALL_MOVE):
        g.turn, g.turns = 0.0, 0
    return g.turn


class JasonPolicy(RuleTeam):
    """The Jason 2008 team's rules (module docstring)."""

    name = "jason"

    def reset(self) -> None:
        self.groups: HerdGroups[KnownHerd] = HerdGroups()
        cx, cy = self.centre_cell = clamp_cell(self.corral.center, self.width, self.height)
        self.centre = CorralField(Corral(cx, cy, cx, cy), self.width, self.height)
        self._held: dict[tuple[str, ...], tuple[int, float, list[Point]]] = {}

    # --- herds ----------------------------------------------------------------------------

    def herds(self, view: TeamView, cfield: IntGrid, now: TeamStep) -> list[KnownHerd]:
        """The clusters, nearest one of our agents first."""
        ids, pos = self.known_cows(view)
        herds = [
            self.herd_of([ids[i] for i in idx.tolist()], pos[idx], cfield)
            for idx in seeded_clusters(pos, LINK, CAP, MAX_HERDS)
        ]
        agents = np.array([now.positions[a] for a in now.names], dtype=np.int64).reshape(-1, 2)

        def nearest_agent(h: KnownHerd) -> int:
            if not len(agents):
                return 0
            rel = h.positions[:, None, :] - agents[None, :, :]
            return int(np.abs(rel).max(axis=2).min())

        herds.sort(key=lambda h: (nearest_agent(h), -h.size, h.gcm))
        return herds

    def herd_of(
        self, ids: list[str], positions: npt.NDArray[np.int64], cfield: IntGrid
    ) -> KnownHerd:
        """A herd whose goal is max(4, radius + 1) steps along the path to the centre."""
        mean = positions.mean(axis=0)
        gcm = (float(mean[0]), float(mean[1]))
        rel = positions.astype(np.float64) - np.asarray(gcm)
        radius = float(numerics.hypot_np(rel[:, 0], rel[:, 1]).max())
        steps = max(4, numerics.nearest_int(radius) + 1)

        def route(p: Point) -> Point:
            return self.path_point(cfield, p, steps)

        dist = self.centre.distance(cfield, gcm)
        return KnownHerd(tuple(ids), positions, gcm, radius, dist, route)

    def path_point(self, cfield: IntGrid, p: Point, steps: int) -> Point:
        """Where the path search from ``p`` towards the corral's centre is after ``steps``
        steps: shortest over the known map, and of the shortest the straightest
        (:func:`~herdteam.tactics.navigation.descend_towards`); the centre itself when
        ``p`` is on it."""
        start = clamp_cell(p, self.width, self.height)
        x, y = descend_towards(cfield, start, steps, self.centre_cell)
        if (x, y) == start:
            return (float(self.centre_cell[0]), float(self.centre_cell[1]))
        return (float(x), float(y))

    # --- the formation ----------------------------------------------------------------------

    def base_distance(self, h: KnownHerd, cfield: IntGrid) -> float:
        """The farthest cow's distance from the mean plus ``STANDOFF``: the cow farthest
        from the corral along the path (the first of equals)."""
        along = cfield[h.positions[:, 0], h.positions[:, 1]]
        far = h.positions[int(np.argmax(along))]
        return numerics.dist((float(far[0]), float(far[1])), h.gcm) + STANDOFF

    def bend(self, h: KnownHerd, cfield: IntGrid) -> float:
        """+1 when the path turns towards positive angles beyond the goal, else -1."""
        gx, gy = h.goal
        far = self.path_point(cfield, h.gcm, 3 * max(4, numerics.nearest_int(h.radius) + 1))
        cross = (gx - h.gcm[0]) * (far[1] - h.gcm[1]) - (gy - h.gcm[1]) * (far[0] - h.gcm[0])
        return -1.0 if numerics.fixed(cross) < 0 else 1.0

    def slots(
        self, h: KnownHerd, n: int, turn: float, d: float, obstacles: BoolGrid
    ) -> list[Point]:
        hx, hy = h.heading
        back = rotate((-hx, -hy), turn)
        base = (h.gcm[0] + d * back[0], h.gcm[1] + d * back[1])
        return [
            free_slot(clamp_point(p, self.width, self.height), h.gcm, obstacles)
            for p in wedge_slots(base, back, n, SPACING, SIDE_OFFSET)
        ]

    def formation(
        self, g: Group, h: KnownHerd, cfield: IntGrid, now: TeamStep, obstacles: BoolGrid
    ) -> list[Point]:
        """The group's slots: kept ``HOLD_STEPS`` steps while its members and turn stay."""
        key = tuple(g.members)
        held = self._held.get(key)
        if held is not None and now.step - held[0] < HOLD_STEPS and held[1] == g.turn:
            return held[2]
        slots = self.slots(h, len(g.members), g.turn, self.base_distance(h, cfield), obstacles)
        self._held[key] = (now.step, g.turn, slots)
        return slots

    # --- one step ---------------------------------------------------------------------------

    def plan(self, view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        # One full-map field a step: not the centre's when the corral's was just redone.
        own_fresh = self.corral_field.refreshed_at == view.step
        cfield = self.centre.field(view.obstacles, view.step, refresh=not own_fresh)
        herds = self.herds(view, cfield, now)
        staffed = self.groups.assign(herds, now.positions, lambda h: group_size(h.size), now.step)
        pos = now.positions
        targets: dict[str, Target] = {}
        live = {tuple(g.members) for g, _ in staffed}
        self._held = {k: v for k, v in self._held.items() if k in live}
        for g, h in staffed:
            slots = self.formation(g, h, cfield, now, view.obstacles)
            for a, k in assign_in_order({a: pos[a] for a in g.members}, slots).items():
                targets[a] = detour(pos[a], h.gcm, h.radius, slots[k])
            ready = all(self.at_herd(pos[a], h) for a in g.members)
            turn_when_stalled(g, now.step, ready, self.bend(h, cfield))
        free = [a for a in now.names if a not in targets]
        taken: list[Point] = []
        self.explore_pairs(view, free, pos, [h.gcm for _, h in staffed], taken, targets)
        return targets

    @staticmethod
    def at_herd(pos: tuple[int, int], h: KnownHerd) -> bool:
        rel = h.positions - np.asarray(pos)
        return int(np.abs(rel).max(axis=1).min()) <= FEAR
