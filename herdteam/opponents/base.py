"""What every rule-based opponent shares: the per-simulation setup, the herds the team
knows, free agents exploring, and turning each agent's target into a move.

A subclass implements :meth:`RuleTeam.plan`: a target point (or a fixed action) per agent
that perceived this step. Agents absent from the perceptions (disconnected) get nothing
and are left out of every plan. Randomness only from the generator given to ``start``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.tactics.corral import Corral, CorralDepth, CorralField, EnemyCorral
from herdteam.tactics.explore import KEEP_TARGET_STEPS, BlockMap, nearest_unclaimed_cow, strips
from herdteam.tactics.formation import herd_radius
from herdteam.tactics.geometry import Vec, clamp_point, perpendicular, unit
from herdteam.tactics.herd import cluster_labels
from herdteam.tactics.navigation import IntGrid, Walker
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

Point = tuple[float, float]
Target = Point | Direction

#: Remembered cows older than this (steps) are left out of the herds.
HERD_MAX_AGE = 20
#: Cows this deep in the corral are home (shallower ones are still herded in) ...
SAFE_DEPTH = 5
#: ... and herders walk no deeper into the corral than this.
AGENT_DEPTH = 2
DEFAULT_SIGHT = 8


@dataclass(slots=True, eq=False)
class KnownHerd:
    """A cluster of remembered cows outside the own corral, with the way it should go
    (``goal``: a few cells down the corral field from its centre, found when first asked
    for: most clusters of a step are never worked)."""

    ids: tuple[str, ...]
    positions: npt.NDArray[np.int64]
    gcm: Point
    radius: float
    distance: int  # corral-field distance of its centre
    route: Callable[[Point], Point]  # the goal of a centre
    _goal: Point | None = None

    @property
    def size(self) -> int:
        return len(self.ids)

    @property
    def goal(self) -> Point:
        if self._goal is None:
            self._goal = self.route(self.gcm)
        return self._goal

    @property
    def heading(self) -> Vec:
        """Unit vector from the centre towards the goal ((1, 0) if they coincide)."""
        u = unit(self.goal[0] - self.gcm[0], self.goal[1] - self.gcm[1])
        return u if u != (0.0, 0.0) else (1.0, 0.0)


class RuleTeam:
    """Base of the opponents (see the module docstring)."""

    name = "rule"

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)
        self.agents: list[str] = []

    # --- TeamPolicy ---------------------------------------------------------------------

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self.rng = rng
        self.agents = list(agents)
        self.sim = sim
        self.corral = Corral.of(sim)
        self.width, self.height = sim.gsizex, sim.gsizey
        self.sight = (sim.line_of_sight // 2) if sim.line_of_sight else DEFAULT_SIGHT
        self.depth = CorralDepth(self.corral, self.width, self.height)
        self.depth.update(np.zeros((self.width, self.height), dtype=np.bool_))
        self.no_go = self.depth.deeper_than(AGENT_DEPTH)
        self.walker = Walker(self.no_go, whole_map=True)
        self.corral_field = CorralField(self.corral, self.width, self.height)
        self.blocks = BlockMap(self.width, self.height, self.corral)
        self.skip_corral: Corral | None = None  # cows in there are not herded home
        self._explore: dict[str, tuple[Point, int]] = {}
        # explorer pairs (the Jason team's): agents 2k and 2k+1, one map strip per pair
        n_pairs = max(1, len(self.agents) // 2)
        self.pair_of = {a: i // 2 for i, a in enumerate(self.agents)}
        self.regions = strips(self.width, self.height, n_pairs)
        self.reset()

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        if not perceptions:
            return {}
        if self.depth.update(view.obstacles):
            self.no_go = self.walker.no_go = self.depth.deeper_than(AGENT_DEPTH)
        now = TeamStep(view, perceptions, self.no_go)
        field = self.corral_field.field(view.obstacles, view.step)
        targets = self.plan(view, now, field)
        out: dict[str, Direction] = {}
        for a in now.names:
            t = targets.get(a, Direction.SKIP)
            if isinstance(t, Direction):
                out[a] = t
            else:
                pos = now.positions[a]
                out[a] = self.walker.step(
                    a, pos, t, view.obstacles, view.step, now.blocked, self.rng
                )
        return out

    def end(self, score: int | None) -> None:
        return None

    # --- for subclasses -------------------------------------------------------------------

    def reset(self) -> None:
        """Per-simulation state of the subclass (called at the end of ``start``)."""

    def plan(self, view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        raise NotImplementedError

    def watch_enemy_corral(self) -> None:
        """Start guessing the opponent's corral (``self.enemy``) and its field; its cows are
        not herded (``skip_corral``). For the teams that play against it."""
        self.enemy = EnemyCorral(self.corral, self.width, self.height)
        self.enemy_field = CorralField(self.enemy.rect, self.width, self.height)
        self.skip_corral = self.enemy.rect

    def enemy_corral_field(self, view: TeamView, now: TeamStep) -> IntGrid:
        """This step's field into the opponent's corral, its guess updated from what the
        team sees. One full-map field a step: not the opponent's when ours was just
        recomputed."""
        if self.enemy.update(now.perceptions):
            self.enemy_field = CorralField(self.enemy.rect, self.width, self.height)
            self.skip_corral = self.enemy.rect
        own_fresh = self.corral_field.refreshed_at == view.step
        return self.enemy_field.field(view.obstacles, view.step, refresh=not own_fresh)

    def known_cows(
        self, view: TeamView, max_age: int = HERD_MAX_AGE, skip: Corral | None = None
    ) -> tuple[list[str], npt.NDArray[np.int64]]:
        """Ids and (n, 2) cells of the cows remembered within ``max_age`` steps, without
        those safely home (``SAFE_DEPTH`` deep in the own corral) and those in ``skip``
        (default: ``skip_corral``), in id order."""
        skip = skip if skip is not None else self.skip_corral
        sightings = sorted(view.cows(max_age=max_age), key=lambda c: c.cow_id)
        depth = self.depth
        keep = [
            s
            for s in sightings
            if depth.of(s.x, s.y) < SAFE_DEPTH and (skip is None or not skip.contains(s.x, s.y))
        ]
        pos = np.array([(s.x, s.y) for s in keep], dtype=np.int64).reshape(-1, 2)
        return [s.cow_id for s in keep], pos

    def make_herd(
        self,
        ids: Sequence[str],
        positions: npt.NDArray[np.int64],
        field: IntGrid,
        lookahead: int | None = None,
    ) -> KnownHerd:
        """A herd of the given cows; its goal is ``lookahead`` cells down the corral field
        (default: max(4, radius + 1), the Jason team's path length)."""
        mean = positions.mean(axis=0)
        gcm = (float(mean[0]), float(mean[1]))
        radius = herd_radius(positions, gcm)
        steps = lookahead if lookahead is not None else max(4, math.ceil(radius) + 1)
        dist = self.corral_field.distance(field, gcm)
        herd_goal = self.corral_field.herd_goal
        return KnownHerd(
            tuple(ids), positions, gcm, radius, dist, lambda p: herd_goal(field, p, steps)
        )

    def component_herds(
        self, view: TeamView, field: IntGrid, link: int, lookahead: int
    ) -> list[KnownHerd]:
        """The known cows' connected components (Chebyshev distance <= ``link``) as herds
        whose goal is ``lookahead`` cells down the corral field, in label order."""
        ids, pos = self.known_cows(view)
        if not len(pos):
            return []
        labels = cluster_labels(pos, link)
        herds = []
        for lab in np.unique(labels).tolist():
            idx = np.flatnonzero(labels == lab)
            herds.append(self.make_herd([ids[i] for i in idx.tolist()], pos[idx], field, lookahead))
        return herds

    def explore_rest(
        self, view: TeamView, now: TeamStep, targets: dict[str, Target], claimed: Sequence[Point]
    ) -> dict[str, Target]:
        """Every agent without a target explores (:meth:`explore_target`)."""
        taken: list[Point] = []
        for a in now.names:
            if a not in targets:
                targets[a] = self.explore_target(view, a, now.positions[a], claimed, taken)
        return targets

    def explore_target(
        self,
        view: TeamView,
        name: str,
        pos: tuple[int, int],
        claimed: Sequence[Point],
        taken: list[Point],
        region: tuple[float, float, float, float] | None = None,
    ) -> Point:
        """Where a free agent goes: the nearest remembered cow nobody claims, else the
        least recently seen block (of ``region``); kept for a few steps, added to
        ``taken``."""
        kept = self._explore.get(name)
        fresh = kept is not None and view.step - kept[1] < KEEP_TARGET_STEPS
        far = kept is not None and numerics.fixed_dist(kept[0], pos) > numerics.fixed(2.0)
        if kept is not None and fresh and far:
            target = kept[0]
        else:
            cow = nearest_unclaimed_cow(view, pos, self.corral, [*claimed, *taken])
            target = cow if cow is not None else self.blocks.oldest(view, pos, taken, region)
            self._explore[name] = (target, view.step)
        taken.append(target)
        return target

    def explore_pairs(
        self,
        view: TeamView,
        free: list[str],
        pos: dict[str, tuple[int, int]],
        claimed: list[Point],
        taken: list[Point],
        targets: dict[str, Target],
    ) -> None:
        """Free agents explore; a free agent whose pair partner is free too scouts beside
        it, twice the perception distance across its way."""
        leaders: dict[int, tuple[str, Point]] = {}
        for a in free:
            pair = self.pair_of.get(a, 0)
            region = self.regions[pair % len(self.regions)]
            if pair not in leaders:
                goal = self.explore_target(view, a, pos[a], claimed, taken, region)
                leaders[pair] = (a, goal)
                targets[a] = goal
                continue
            lead, goal = leaders[pair]
            lx, ly = pos[lead]
            way = unit(goal[0] - lx, goal[1] - ly)
            if way == (0.0, 0.0):
                way = (1.0, 0.0)
            side = perpendicular(way)
            off = 2.0 * self.sight
            spot = clamp_point((lx + off * side[0], ly + off * side[1]), self.width, self.height)
            # against the map's edge: the other side
            if numerics.fixed_dist(spot, (lx, ly)) < numerics.fixed(self.sight):
                spot = clamp_point(
                    (lx - off * side[0], ly - off * side[1]), self.width, self.height
                )
            targets[a] = clamp_point(
                (spot[0] + 3.0 * way[0], spot[1] + 3.0 * way[1]), self.width, self.height
            )
