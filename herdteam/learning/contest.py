"""The contest mode's team layer: what surrounds the paper's player agents in a real game.

The paper's agents each push the herd they see towards the nearest corral entrance. In a
contest the team must spread over the map's herds, follow walls and fences, keep the cows
it has, and score the way the real server counts (cows standing in the corral). Per step:

1. **The team's picture.** Cow phases (:class:`~herdteam.tactics.phases.PhaseTracker`),
   the corral potential (:class:`~herdteam.tactics.push.CorralPotential`: BFS distance
   outside, capped depth inside), every cow the team sees.
2. **Herds and who works them.** The cows outside the corral clustered once (the
   detectors' clusters, :class:`~herdteam.tactics.herd.TeamSightings`); herds ranked by
   size over their distance into the corral; each gets its nearest free agents (one for a
   lone cow or two, two for a small herd, three for a big one). An agent with a herd in
   sight plays the paper's part on it: its behaviour, state and Q-table action, with the
   herd's *local goal* (a few cells down the corral field: round fences to the opening)
   as the target. An agent whose herd is out of sight walks to the herd's back; an agent
   without a herd explores (:class:`~herdteam.tactics.explore.Explorer`).
3. **Entrances** for the zones of Fig. 4 come from the team's map (no scouting lap).

Every agent's move then goes through the model-predictive mapper
(:mod:`herdteam.learning.contestmap`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.cowmodel import CowWeights
from herdteam.learning.config import LearningConfig
from herdteam.learning.contestmap import Intent, PushScene
from herdteam.learning.crews import COVER_REACH, HerdScene, rule_crew
from herdteam.tactics.corral import (
    UNREACHED_FROM,
    Corral,
    EnemyCorral,
    Entrance,
    corral_cells,
    find_entrances,
    provisional_entrances,
)
from herdteam.tactics.explore import (
    CLAIM_RADIUS,
    KEEP_TARGET_STEPS,
    BlockMap,
    Explorer,
    ExploreTarget,
    nearest_unclaimed_cow,
)
from herdteam.tactics.formation import arc_slots, detour, free_slot, match_slots, way_is_clear
from herdteam.tactics.geometry import clamp_cell, unit
from herdteam.tactics.herd import Herd
from herdteam.tactics.navigation import UNREACHED, descend, distance_field, step_down
from herdteam.tactics.phases import PhaseTracker
from herdteam.tactics.push import MAX_GAIN, CodeBoard, CorralPotential, PaddedPotential
from herdteam.teamview import TeamView

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
Point = tuple[float, float]

RANK_OFFSET = 15.0  # herds rank by size / (field distance + this)
PUSH_GAP = 2.0  # cells between the herd's back edge and an agent's slot behind it
ENTRANCE_REFRESH = 10  # steps between re-reading the entrances off the map
WALK_WEIGHT = 1.0  # intent weight of a walking agent (it means to get somewhere)
STUCK_AFTER = 4  # steps without progress before a walker takes BFS steps
BFS_STEPS = 8  # how long it keeps doing so
BFS_MARGIN = 12  # cells round the agent and its goal in a walker's BFS box
GOAL_SLACK = 1  # cells a walker's target may move before its goal cell follows
FLIP_WINDOW = 2  # steps within which a target's return to the goal before is a flip
FLIP_HOLD = 20  # steps a walker then keeps its goal against the flips
INTRUDER_MARGIN = 0  # an enemy agent inside our corral is an intruder (a thief)
CONTESTED_REACH = 3  # enemy agents this far beyond a herd's radius work it (yield_to)
BLOCKER_REACH = 4  # an enemy agent this close (Chebyshev) to our corral may block it
BLOCKER_RADIUS = 2  # cells round such an agent that cows should not be pushed onto
BLOCKER_PENALTY = 3.0  # potential added there: the push predictor steers herds round it
GUARD_MIN_COWS = 2  # cows of ours in the corral worth guarding
MAX_GUARDS = 2
GUARD_OFFSET = 3.0  # cells from the cows' centre towards the corral's opening
GUARD_SPREAD = 2.0  # two guards stand this far to either side of that point
OPEN_EDGE = 0.75  # share of free cells among those seen round a corral: an open one
RING_SEEN = 0.25  # share of the cells round the corral seen before it is judged


class CrewPicker(Protocol):
    """How many agents (0-3, at most ``free``) a herd gets: the learnt crews
    (:mod:`herdteam.learning.crews`) through the contest play."""

    def __call__(self, herd: Herd, scene: HerdScene) -> int: ...


@dataclass(frozen=True, slots=True)
class HerdPlan:
    """A herd of this step, its local goal and field distance, and its agents."""

    herd: Herd
    goal: Point
    distance: int
    agents: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Assignment:
    """What one agent does this step: work ``herd`` (an index into the plan's herds) with
    its herd in sight (``engaged``), or walk to ``target``."""

    herd: int | None
    engaged: bool
    target: Point
    guard: bool = False


class ContestLayer:
    """The team layer of one simulation (see the module text). Cows are the team's
    integer keys (:class:`~herdteam.learning.teamobs.CowKeys`)."""

    def __init__(
        self,
        config: LearningConfig,
        corral: Corral,
        width: int,
        height: int,
        weights: CowWeights,
        names: Sequence[str],
        total_steps: int = 0,
    ) -> None:
        self.config = config
        self.total_steps = total_steps  # 0: unknown (no end game)
        self.cfg = config.contest
        self.corral = corral
        self.width, self.height = width, height
        self.weights = weights
        self.names = tuple(names)
        self.phases = PhaseTracker()
        self.potential = CorralPotential(corral, width, height, self.cfg.depth_cap)
        self.enemy = EnemyCorral(corral, width, height)
        self.potential.set_enemy(self.enemy.rect)
        # Cows pressed into a corral in the map's east half can escape only westwards,
        # which the real server's misspelt draws never do (docs/fidelity.md): such a
        # corral holds its cows. One in the west half leaks east and north, so the team
        # settles its shallow cows deeper (ContestConfig.settle_depth) where the corral
        # is open along most of its edge (a fenced one holds them at its fence).
        east_half = corral.x0 + corral.x1 >= width - 1
        self.leaks = not (self.cfg.west_bug and east_half)
        self._settle = 0 if not self.leaks else self.cfg.settle_depth
        self._ring = _ring_cells(corral, width, height)
        self._ring_size = int(self._ring.sum())
        self.settle_depth = 0
        self.no_go = np.zeros((width, height), dtype=np.bool_)
        self.explorers = {n: Explorer() for n in names}
        self.blocks = BlockMap(width, height, corral)
        self._walks: dict[str, _WalkState] = {}
        self._entrances: tuple[Entrance, ...] = ()
        self._entrance_step = -(10**9)
        self.cow_keys = np.zeros(0, dtype=np.int64)  # every cow the team sees now
        self.cow_cells = np.zeros((0, 2), dtype=np.int64)
        self._step = 0
        self._goals: dict[tuple[int, int], Point] = {}
        self._goals_of: npt.NDArray[np.int32] | None = None
        self.herds: list[HerdPlan] = []
        self.assignments: dict[str, Assignment] = {}

    # --- the team's picture ---------------------------------------------------------------

    def begin(
        self,
        view: TeamView,
        keys: IntArray,
        cells: IntArray,
        enemy_corral: tuple[IntArray, IntArray],
    ) -> None:
        """Phases, potential and the cows in sight for this step: ``keys`` and ``cells``
        of every cow the team sees (corral ones included), the enemy-corral cells seen."""
        self._step = view.step
        self.phases.observe_keys(view.step, keys, cells)
        pot = self.potential
        if self.enemy.update_cells(*enemy_corral):
            pot.set_enemy(self.enemy.rect)
        pot.update(view.obstacles, view.step)
        if view.step % ENTRANCE_REFRESH == 0:
            self.update_settle(view.obstacles, view.last_seen >= 0)
        self.no_go = pot.inside & (pot.depth > self.cfg.inner_depth)
        self.cow_keys = keys
        self.cow_cells = cells

    def update_settle(self, obstacles: npt.NDArray[np.bool_], seen: npt.NDArray[np.bool_]) -> None:
        """``settle_depth`` for the team's map (see ``__init__``): settling while the
        cells round the corral that the team has seen are at least ``OPEN_EDGE`` free,
        once it has seen ``RING_SEEN`` of them (a fenced corral is not taken for an open
        one before the team has looked at it)."""
        if self._settle <= 0:
            return
        looked = self._ring & seen
        n_looked = int(looked.sum())
        if n_looked < RING_SEEN * self._ring_size:
            self.settle_depth = 0
            return
        free = int((looked & ~obstacles).sum())
        self.settle_depth = self._settle if free >= OPEN_EDGE * n_looked else 0

    def entrances(self, view: TeamView) -> tuple[Entrance, ...] | None:
        """New entrances read off the team's map (every ``ENTRANCE_REFRESH`` steps), or
        None when they did not change."""
        if view.step - self._entrance_step < ENTRANCE_REFRESH:
            return None
        self._entrance_step = view.step
        reachable = self.potential.distance < UNREACHED_FROM
        found = find_entrances(self.corral, view.obstacles, view.last_seen >= 0, reachable)
        if not found or found == self._entrances:
            return None
        self._entrances = found
        return found

    def scene(self, board: CodeBoard, enemies: Sequence[tuple[int, int]] = ()) -> PushScene:
        due = self.phases.due_key_weights(self.cow_keys, self._step, self.cfg.not_due)
        return PushScene(
            board,
            self._blocked_potential(board.pad, enemies),
            self.cow_cells,
            due,
            self.no_go,
            self.weights,
            self.cfg.west_bug,
        )

    def _blocked_potential(
        self, pad: int, enemies: Sequence[tuple[int, int]]
    ) -> PaddedPotential:
        """The corral potential, plus a penalty round enemy agents at our corral: an agent
        parked in its opening turns arriving cows away, so the push predictor brings
        herds in beside it rather than onto it."""
        c, r = self.corral, BLOCKER_REACH
        near = [
            e for e in enemies if c.x0 - r <= e[0] <= c.x1 + r and c.y0 - r <= e[1] <= c.y1 + r
        ]
        if not near:
            return self.potential.padded(pad)
        values = self.potential.values.copy()
        w, h, b = self.width, self.height, BLOCKER_RADIUS
        for ex, ey in near:
            values[max(0, ex - b) : min(w, ex + b + 1), max(0, ey - b) : min(h, ey + b + 1)] += (
                BLOCKER_PENALTY
            )
        return PaddedPotential.of(values, pad)

    # --- herds and who works them ---------------------------------------------------------

    def assign(
        self,
        view: TeamView,
        herds: list[tuple[Herd, Point, int]],
        positions: Mapping[str, tuple[int, int]],
        held: IntArray | None = None,
        crew: CrewPicker | None = None,
    ) -> dict[str, Assignment]:
        """This step's herds (:meth:`rank_herds`) and every present agent's assignment;
        ``held``: the cells of our cows in the corral, seen now or remembered there (the
        end game's keepers, :meth:`_keepers`); ``crew``: how many agents each herd gets
        (None: :func:`~herdteam.learning.crews.rule_crew` of its size)."""
        guards = self._guards(view.enemies, positions)
        out = dict(guards)
        herds = self._arriving(herds, view.step)
        free = sorted(set(positions) - set(out))
        plans: list[HerdPlan] = []
        sight = self.cfg.engage
        for herd, goal, dist in herds:
            if not free:
                break
            gx, gy = herd.gcm
            free.sort(key=lambda a: (numerics.fixed_dist(positions[a], (gx, gy)), a))
            if crew is None:
                want = min(rule_crew(herd.size), len(free))
            else:
                busy = [positions[a] for a in out]
                want = crew(herd, HerdScene(
                    dist,
                    _rivals_at(herd, view.enemies),
                    _chebyshev(positions[free[0]], herd.gcm),
                    any(_chebyshev(p, herd.gcm) <= COVER_REACH for p in busy),
                    len(free),
                ))  # fmt: skip
            if want <= 0:
                continue  # left this step: its agents go to the next herd
            team, free = free[:want], free[want:]
            k = len(plans)
            plans.append(HerdPlan(herd, goal, dist, tuple(sorted(team))))
            # slots on free cells of the grid (a slot off the map or in a wall is
            # moved to the nearest free cell away from the herd)
            slots = [
                free_slot(slot, herd.gcm, view.obstacles)
                for slot in formation_slots(herd, goal, len(team))
            ]
            for a, slot in zip(match_slots(team, slots, positions, herd.gcm), slots, strict=True):
                gap = np.abs(herd.positions - positions[a]).max(axis=1).min()
                # The paper's part on the herd only with the herd in sight and a clear way
                # to the slot: behind a wall the Q-table's intents only push the agent
                # into the wall, so it walks round (docs/contest.md).
                engaged = int(gap) <= sight and way_is_clear(view.obstacles, positions[a], slot)
                out[a] = Assignment(k, engaged, detour(positions[a], herd.gcm, herd.radius, slot))
        # at most MAX_GUARDS in the corral: the keepers share the room with the guards
        keep = self._keepers(free, positions, held, view.step, MAX_GUARDS - len(guards))
        out.update(keep)
        free = [a for a in free if a not in keep]
        claimed: list[Point] = [p.herd.gcm for p in plans]
        for a in free:
            t = self._explore_target(view, a, positions[a], claimed)
            claimed.append(t)
            out[a] = Assignment(None, False, t)
        self.herds = plans
        self.assignments = out
        return out

    def _guards(
        self, enemies: Sequence[tuple[int, int]], positions: Mapping[str, tuple[int, int]]
    ) -> dict[str, Assignment]:
        """Guards for the cows in our corral while enemy agents are in it (an opponent that
        drives cows out of our corral, docs/contest.md): one per intruder, at most
        ``MAX_GUARDS``, at :meth:`_guard_points`. Cows driven at a guard turn back, and a
        guard on the opening's side never drives them out itself."""
        c = self.corral
        m = INTRUDER_MARGIN
        intruders = [
            e for e in enemies if c.x0 - m <= e[0] <= c.x1 + m and c.y0 - m <= e[1] <= c.y1 + m
        ]
        cells = self.cow_cells
        inside = self.potential.inside[cells[:, 0], cells[:, 1]] if len(cells) else cells[:0, 0]
        if not intruders or int(inside.sum()) < GUARD_MIN_COWS:
            return {}
        n_guards = min(len(intruders), MAX_GUARDS, len(positions) - 1)
        points = self._guard_points(cells[inside], n_guards)
        return self._posted(points, sorted(positions), positions)

    def _arriving(
        self, herds: list[tuple[Herd, Point, int]], step: int
    ) -> list[tuple[Herd, Point, int]]:
        """The herds that can still reach the corral before the simulation ends: a herd
        takes about ``endgame_pace`` steps per cell of field distance or more (the
        median in world logs of contest100 games is 5-6, the lower quartile 4), and
        agents on one that cannot arrive herd nothing that counts."""
        pace = self.cfg.endgame_pace
        if not pace or not self.total_steps:
            return herds
        left = self.total_steps - step
        return [h for h in herds if h[2] * pace <= left]

    def _keepers(
        self,
        free: Sequence[str],
        positions: Mapping[str, tuple[int, int]],
        held: IntArray | None,
        step: int,
        room: int,
    ) -> dict[str, Assignment]:
        """The end game's keepers: in the last ``keep_steps`` steps, agents with no herd
        that can arrive (they would explore for one) stand guard over our corral's cows
        (at least ``GUARD_MIN_COWS`` of them, seen or remembered there), ``room`` at most.
        Nobody near, an open corral loses its cows by the end (a contest100 game lost all
        17 in its last 100 steps), and only cows in the corral at the end count. All game
        long, a keeper cost more herding than it kept (docs/contest.md)."""
        keep = self.cfg.keep_steps
        if not keep or not self.total_steps or self.total_steps - step > keep:
            return {}
        n = min(len(free), room)
        if held is None or n <= 0 or len(held) < GUARD_MIN_COWS:
            return {}
        return self._posted(self._guard_points(held, n), list(free), positions)

    def _guard_points(self, cows: IntArray, n: int) -> list[Point]:
        """``n`` (1 or 2) points between our corral's ``cows`` and the opening they would
        leave by: ``GUARD_OFFSET`` cells from their centre towards the nearest entrance,
        two points ``GUARD_SPREAD`` to either side; inside the corral."""
        c = self.corral
        cx, cy = cows.mean(axis=0).tolist()
        # a provisional entrance on the map's edge is no way out (a corral in a corner)
        doors = [
            e
            for e in self._entrances or provisional_entrances(c)
            if all(
                0 <= e.x + s.value[0] < self.width and 0 <= e.y + s.value[1] < self.height
                for s in e.sides
            )
        ] or list(provisional_entrances(c))
        door = min(doors, key=lambda e: (numerics.fixed_dist(e.position, (cx, cy)), e.position))
        ux, uy = unit(door.x - cx, door.y - cy)
        points: list[Point] = []
        for k in range(n):
            side = 0.0 if n == 1 else (-GUARD_SPREAD if k == 0 else GUARD_SPREAD)
            tx = min(max(cx + GUARD_OFFSET * ux - side * uy, c.x0), c.x1)
            ty = min(max(cy + GUARD_OFFSET * uy + side * ux, c.y0), c.y1)
            points.append((tx, ty))
        return points

    @staticmethod
    def _posted(
        points: Sequence[Point], pool: list[str], positions: Mapping[str, tuple[int, int]]
    ) -> dict[str, Assignment]:
        """Each point's guard: the nearest agent of ``pool`` left (ties by name)."""
        pool = sorted(pool)
        out: dict[str, Assignment] = {}
        for tx, ty in points:
            a = min(pool, key=lambda q: (numerics.fixed_dist(positions[q], (tx, ty)), q))
            pool.remove(a)
            out[a] = Assignment(None, False, (tx, ty), guard=True)
        return out

    def rank_herds(
        self,
        keys: IntArray,
        cells: IntArray,
        labels: IntArray,
        enemies: Sequence[tuple[int, int]] = (),
    ) -> list[tuple[Herd, Point, int]]:
        """The clusters (``labels``) of the cows in sight outside the own corral (``keys``
        at ``cells``), without those in the opponent's corral (not worth the walk: see
        docs/contest.md), with their local goal and field distance, best first."""
        if not len(keys):
            return []
        e = self.enemy.rect
        px, py = cells[:, 0], cells[:, 1]
        theirs = (e.x0 <= px) & (px <= e.x1) & (e.y0 <= py) & (py <= e.y1)
        dist_grid = self.potential.distance
        ranked: list[tuple[float, Point, Herd, Point, int]] = []
        for lab in np.unique(labels).tolist():
            rows = np.flatnonzero((labels == lab) & ~theirs)
            if not len(rows):
                continue
            k = keys[rows]
            herd = Herd.of([str(c) for c in k.tolist()], cells[rows], k)
            cell = herd_cell(herd, dist_grid)
            dist = int(dist_grid[cell])
            # whole numbers times 15.0: exact products, one IEEE division: the same on any machine
            rivals = _rivals_at(herd, enemies) if self.cfg.yield_to else 0
            cost = (dist + RANK_OFFSET) * (1 + self.cfg.yield_to * rivals)
            ranked.append((-herd.size / cost, herd.gcm, herd, self._goal(cell), dist))
        ranked.sort(key=lambda r: (r[0], r[1]))
        out = [(herd, goal, dist) for _, _, herd, goal, dist in ranked]
        return out

    def _goal(self, cell: tuple[int, int]) -> Point:
        """``lookahead`` cells down the corral field from ``cell``; at the corral, deeper
        in towards its centre (memoised per cell while the field stays the same)."""
        field = self.potential.distance
        if field is not self._goals_of:
            self._goals, self._goals_of = {}, field
        got = self._goals.get(cell)
        if got is None:
            got = self._goals[cell] = self._find_goal(field, cell)
        return got

    def _find_goal(self, field: npt.NDArray[np.int32], cell: tuple[int, int]) -> Point:
        x, y = descend(field, cell, self.cfg.lookahead)
        c = self.corral
        if int(field[x, y]) == 0:
            cx, cy = c.center
            n = numerics.hypot(cx - x, cy - y)
            return (x + 4.0 * (cx - x) / n, y + 4.0 * (cy - y) / n) if n > 1e-9 else (cx, cy)
        if (x, y) == cell:
            return c.center
        return (float(x), float(y))

    def _explore_target(
        self, view: TeamView, name: str, pos: tuple[int, int], claimed: Sequence[Point]
    ) -> Point:
        ex = self.explorers[name]
        t = ex.target
        stale = t is None or view.step - t.chosen_step >= KEEP_TARGET_STEPS
        if t is not None and not stale:
            near_claim = any(max(abs(t.x - c[0]), abs(t.y - c[1])) <= CLAIM_RADIUS for c in claimed)
            near_it = numerics.fixed_dist((t.x, t.y), pos) <= numerics.fixed(2.0)
            stale = near_it or (t.is_cow and near_claim)
        if stale:
            cells = [(numerics.nearest_int(c[0]), numerics.nearest_int(c[1])) for c in claimed]
            cow = nearest_unclaimed_cow(view, pos, self.corral, cells)
            if cow is not None:
                t = ExploreTarget(cow[0], cow[1], view.step, True)
            else:
                # the block seen least recently, the own corral and known walls counting
                # as just seen (agents do not walk deep into the corral)
                x, y = self.blocks.oldest(view, pos, [(c[0], c[1]) for c in claimed])
                t = ExploreTarget(x, y, view.step, False)
            ex.target = t
        assert t is not None
        return (t.x, t.y)

    def herd_progress(
        self,
        member: npt.NDArray[np.bool_],
        old: IntArray,
        now: IntArray,
        seen: npt.NDArray[np.bool_],
    ) -> tuple[FloatArray, FloatArray]:
        """Own-herd credit and shaping on the corral potential, per row of ``member`` (the
        cows of each agent's pending herd, by key): (cows of it now in the corral, their
        summed progress down the potential, clipped per cow as the mapper's). ``old``,
        ``now``: every cow's cell (by key) then and this step; ``seen``: whether the team
        sees it now (corral ones included). A cow out of sight counts nothing unless it
        stood next to the corral (taken as captured: under the documents' scoring a cow
        in the corral vanishes). Each cow's part is worked out once and summed per row (whole
        numbers: exact in any order)."""
        pot, inside = self.potential.values, self.potential.inside
        c = self.corral
        ox, oy = np.clip(old[:, 0], 0, self.width - 1), np.clip(old[:, 1], 0, self.height - 1)
        nx, ny = np.clip(now[:, 0], 0, self.width - 1), np.clip(now[:, 1], 0, self.height - 1)
        near = (
            (old[:, 0] >= c.x0 - 1) & (old[:, 0] <= c.x1 + 1)
            & (old[:, 1] >= c.y0 - 1) & (old[:, 1] <= c.y1 + 1)
        )  # fmt: skip
        p_old = pot[ox, oy]
        lost = ~seen & near
        counted = (seen & inside[nx, ny]) | lost
        gain = np.where(seen, np.clip(p_old - pot[nx, ny], -MAX_GAIN, MAX_GAIN), 0.0)
        gain = gain + np.where(lost, np.minimum(MAX_GAIN, p_old + 1.0), 0.0)
        caught = (member & counted[None, :]).sum(axis=1).astype(np.float64)
        return caught, np.where(member, gain[None, :], 0.0).sum(axis=1)

    # --- walking ------------------------------------------------------------------------------

    def walk_intent(self, name: str, pos: tuple[int, int], target: Point, view: TeamView) -> Intent:
        """Greedy towards ``target`` while that makes progress, BFS steps round walls
        for a while when it does not (the goal cell kept as :func:`_walk_goal` says)."""
        step = view.step
        cell = clamp_cell(target, self.width, self.height)
        w = self._walks[name] = _walk_goal(self._walks.get(name), cell, step, view.obstacles)
        # the target itself unless the goal is held against a flip (a guard's point moves
        # by a cell with the cows it guards, and a cell off is a gap in the opening)
        point = target if _near(w.goal, cell, GOAL_SLACK) else w.goal
        # distances in fixed point (numerics.fixed): the same progress on every machine
        d = numerics.fixed_dist(point, pos)
        if w.best < 0:
            w.best = d
        elif d < w.best - numerics.fixed(0.5):
            w.best, w.best_step = d, step
        elif step - w.best_step > STUCK_AFTER and d > numerics.fixed(2.0):
            w.bfs_until, w.best, w.best_step = step + BFS_STEPS, d, step
        # BFS steps while stuck, and whenever a known wall stands on the straight way (a
        # greedy walk would only press against it, and oscillate round its end)
        if step <= w.bfs_until or not way_is_clear(view.obstacles, pos, point):
            nxt = self._bfs_cell(pos, w.goal, view, self.roams(name, pos))
            if nxt is not None:
                return Intent((float(nxt[0]), float(nxt[1])), WALK_WEIGHT)
        return Intent((float(point[0]), float(point[1])), WALK_WEIGHT)

    def roams(self, name: str, pos: tuple[int, int]) -> bool:
        """Whether the agent may walk on the corral's no-go cells: a guard, and an agent
        standing on one (a guard whose intruders left): every cell round it is no-go,
        so keeping it off them would hold it where it stands."""
        a = self.assignments.get(name)
        return (a is not None and a.guard) or bool(self.no_go[pos])

    def _bfs_cell(
        self, pos: tuple[int, int], goal: tuple[int, int], view: TeamView, roam: bool
    ) -> tuple[int, int] | None:
        w, h = self.width, self.height
        x0 = max(0, min(pos[0], goal[0]) - BFS_MARGIN)
        y0 = max(0, min(pos[1], goal[1]) - BFS_MARGIN)
        x1 = min(w, max(pos[0], goal[0]) + BFS_MARGIN + 1)
        y1 = min(h, max(pos[1], goal[1]) + BFS_MARGIN + 1)
        blocked = view.obstacles[x0:x1, y0:y1]
        passable = ~blocked if roam else ~(blocked | self.no_go[x0:x1, y0:y1])
        local = (pos[0] - x0, pos[1] - y0)
        field = distance_field(passable, (goal[0] - x0, goal[1] - y0), stop_at=local)
        if int(field[local]) == UNREACHED:
            return None
        move = step_down(field, local, lambda a, b: not passable[a, b])
        if move is None:
            return None
        return (pos[0] + move.dx, pos[1] + move.dy)


def _walk_goal(
    w: _WalkState | None, cell: tuple[int, int], step: int, obstacles: npt.NDArray[np.bool_]
) -> _WalkState:
    """A walker's goal cell this step: its target's ``cell``, but a target that jitters by a cell
    (a herd's slot or detour point moves with the herd) leaves the goal where it is, and a
    target that flips back to the goal before within ``FLIP_WINDOW`` steps (a slot swapped
    between two agents, a detour round the other side) leaves it for ``FLIP_HOLD`` steps,
    while a target neither here nor there is followed at once; never a known obstacle.
    Without either, an agent beside a fence walked one way for one goal and back for the
    other, and stood still (85 steps on the 2008 map), its progress never checked: the
    walk started anew every step."""
    if w is None:
        return _WalkState(cell, -1, step, -1, step, None, -1)
    if not bool(obstacles[w.goal]):
        if _near(w.goal, cell, GOAL_SLACK):
            return w
        back = w.before is not None and _near(w.before, cell, GOAL_SLACK)
        if back and (step <= w.hold_until or step - w.started <= FLIP_WINDOW):
            if w.hold_until < step:
                w.hold_until = step + FLIP_HOLD
            return w
    return _WalkState(cell, -1, step, -1, step, w.goal, -1)


def _near(a: tuple[int, int], b: tuple[int, int], cells: int) -> bool:
    return max(abs(a[0] - b[0]), abs(a[1] - b[1])) <= cells


@dataclass(slots=True)
class _WalkState:
    goal: tuple[int, int]
    best: int  # fixed point, -1 until the first step
    best_step: int
    bfs_until: int
    started: int  # the step the goal was set
    before: tuple[int, int] | None  # the goal before it
    hold_until: int  # kept against a flip back until then


def _ring_cells(corral: Corral, width: int, height: int) -> npt.NDArray[np.bool_]:
    """The map's cells outside the corral next to it (8-connected): the corral grown by
    one cell on every side, clipped to the map, without the corral."""
    grown = Corral(
        max(corral.x0 - 1, 0), max(corral.y0 - 1, 0),
        min(corral.x1 + 1, width - 1), min(corral.y1 + 1, height - 1),
    )
    return corral_cells(grown, width, height) & ~corral_cells(corral, width, height)


def formation_slots(herd: Herd, goal: Point, n: int) -> list[Point]:
    """``n`` points on an arc behind the herd (opposite ``goal``), ``PUSH_GAP`` cells
    beyond its outermost cow in each direction (the baseline's formation)."""
    return arc_slots(herd.positions, herd.gcm, goal, n, PUSH_GAP)


def herd_cell(herd: Herd, field: npt.NDArray[np.int32]) -> tuple[int, int]:
    """The cell a herd is ranked and steered from: its centre's, unless the corral
    ``field`` puts that at ``UNREACHED_FROM`` or more (a wall, or cut off), as when the
    centre of a herd round an obstacle falls on it; then its cow nearest the centre (cows
    stand on free cells). Ranked from a wall, a herd would count as 10,000 cells away and
    be left unworked, and while nobody saw it its remembered centre would stay there."""
    w, h = field.shape
    cell = clamp_cell(herd.gcm, w, h)
    if int(field[cell]) < UNREACHED_FROM:
        return cell
    pos = herd.positions
    # squared distance to the centre times n^2, in integers: exact on any machine
    off = pos * len(pos) - pos.sum(axis=0)
    d2 = off[:, 0] * off[:, 0] + off[:, 1] * off[:, 1]
    k = int(np.lexsort((pos[:, 1], pos[:, 0], d2))[0])
    return (int(pos[k, 0]), int(pos[k, 1]))


def _chebyshev(cell: tuple[int, int], point: Point) -> int:
    """Whole cells (Chebyshev, rounded down in fixed point) from ``cell`` to ``point``."""
    far = max(abs(numerics.fixed(cell[0] - point[0])), abs(numerics.fixed(cell[1] - point[1])))
    return far // numerics.FIXED_UNITS


def _rivals_at(herd: Herd, enemies: Sequence[tuple[int, int]]) -> int:
    """Enemy agents working ``herd``: within its radius plus ``CONTESTED_REACH`` cells
    (Chebyshev) of its centre."""
    if not enemies:
        return 0
    gx, gy = herd.gcm
    reach = numerics.fixed(herd.radius + CONTESTED_REACH)
    return sum(
        1 for ex, ey in enemies
        if max(abs(numerics.fixed(ex - gx)), abs(numerics.fixed(ey - gy))) <= reach
    )
