"""Corral geometry: entrances, their discovery lap (FullRound), the target and zones A/B,
and the corral's distance field (:class:`CorralField`: the way in, round fences).

An *entrance* is a corral border cell that is obstacle-free and whose outside neighbour
across that border side is obstacle-free and reachable from outside (from where the scout
walked). The scout agent chosen by the coordinator walks a lap around the corral through
waypoints two cells outside its borders (taken from the sim-start); its perceptions fill
the team's map, and when the lap is done (or its step budget runs out, or a waypoint is
unreachable and skipped) the entrances are read off the map. The lap always terminates:
every waypoint has a step budget and the whole lap a total budget.

Zones (Fig. 4): relative to the side of the corral the target entrance is on, zone A is
the half-plane in front of that side (facing the target: x > x1 for the east side ...),
zone B everything behind it, from where a herd must be transferred round the corral.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.protocol.messages import MOVES, Content, Direction, Perception, SimStart
from herdteam.tactics.geometry import clamp_cell, unit
from herdteam.tactics.navigation import (
    UNREACHED,
    BoolGrid,
    IntGrid,
    descend,
    distance_field,
    greedy_step,
    multi_source_field,
    step_down,
)

#: Field values at or above this are walls and cells no known path reaches (fill_unreached).
UNREACHED_FROM = 10_000


class Side(Enum):
    """A corral side, valued by its outward normal (dx, dy); y grows south."""

    NORTH = (0, -1)
    EAST = (1, 0)
    SOUTH = (0, 1)
    WEST = (-1, 0)


class Zone(Enum):
    A = "A"  # in front of the target's corral side
    B = "B"  # behind it


@dataclass(frozen=True, slots=True)
class Corral:
    """Inclusive corral bounds, as the sim-start gives them."""

    x0: int
    y0: int
    x1: int
    y1: int

    @classmethod
    def of(cls, sim: SimStart) -> Corral:
        return cls(
            min(sim.corralx0, sim.corralx1),
            min(sim.corraly0, sim.corraly1),
            max(sim.corralx0, sim.corralx1),
            max(sim.corraly0, sim.corraly1),
        )

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)

    def contains(self, x: float, y: float) -> bool:
        return self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1

    def holds(self, xy: npt.NDArray[np.number[Any]]) -> npt.NDArray[np.bool_]:
        """Which rows of ``xy`` (n, 2), cells or points, lie in the corral."""
        x, y = xy[:, 0], xy[:, 1]
        inside: npt.NDArray[np.bool_] = (x >= self.x0) & (x <= self.x1)
        return inside & (y >= self.y0) & (y <= self.y1)

    def beyond(self, side: Side, x: float, y: float) -> bool:
        """Is (x, y) in the open half-plane in front of ``side``?"""
        if side is Side.EAST:
            return x > self.x1
        if side is Side.WEST:
            return x < self.x0
        if side is Side.NORTH:
            return y < self.y0
        return y > self.y1

    def border_cells(self) -> list[tuple[int, int, Side]]:
        """(x, y, side) of each border cell per side it lies on (corners twice)."""
        out: list[tuple[int, int, Side]] = []
        for x in range(self.x0, self.x1 + 1):
            out.append((x, self.y0, Side.NORTH))
            out.append((x, self.y1, Side.SOUTH))
        for y in range(self.y0, self.y1 + 1):
            out.append((self.x1, y, Side.EAST))
            out.append((self.x0, y, Side.WEST))
        return out


@dataclass(frozen=True, slots=True)
class Entrance:
    x: int
    y: int
    sides: tuple[Side, ...]

    @property
    def position(self) -> tuple[int, int]:
        return (self.x, self.y)


def provisional_entrances(corral: Corral) -> tuple[Entrance, ...]:
    """The four side midpoints: the target set until the scout reports real entrances."""
    cx, cy = numerics.nearest_int(corral.center[0]), numerics.nearest_int(corral.center[1])
    return (
        Entrance(cx, corral.y0, (Side.NORTH,)),
        Entrance(corral.x1, cy, (Side.EAST,)),
        Entrance(cx, corral.y1, (Side.SOUTH,)),
        Entrance(corral.x0, cy, (Side.WEST,)),
    )


def find_entrances(
    corral: Corral, obstacles: BoolGrid, seen: BoolGrid, outside_reachable: BoolGrid
) -> tuple[Entrance, ...]:
    """Entrances per the module docstring; ``outside_reachable`` marks reachable cells."""
    w, h = obstacles.shape
    sides: dict[tuple[int, int], list[Side]] = {}
    for x, y, side in corral.border_cells():
        ox, oy = x + side.value[0], y + side.value[1]
        if not (0 <= ox < w and 0 <= oy < h):
            continue
        if obstacles[x, y] or not seen[x, y] or obstacles[ox, oy] or not seen[ox, oy]:
            continue
        if not outside_reachable[ox, oy]:
            continue
        got = sides.setdefault((x, y), [])
        if side not in got:
            got.append(side)
    return tuple(Entrance(x, y, tuple(s)) for (x, y), s in sorted(sides.items()))


def nearest_entrance(entrances: Sequence[Entrance], point: tuple[float, float]) -> Entrance:
    """The target: the entrance nearest (Euclidean) to the herd's centre."""
    if not entrances:
        raise ValueError("no entrances")
    best, best_d = entrances[0], math.inf
    px, py = point
    for e in entrances:
        dx, dy = e.x - px, e.y - py
        d = numerics.fixed(dx * dx + dy * dy)
        if d < best_d:
            best, best_d = e, d
    return best


def zone_of(corral: Corral, entrance: Entrance, point: tuple[float, float]) -> Zone:
    """Zone A if ``point`` is in front of (one of) the target entrance's sides."""
    for side in entrance.sides:
        if corral.beyond(side, point[0], point[1]):
            return Zone.A
    return Zone.B


# --- discovery lap (FullRound) -----------------------------------------------------------


def lap_waypoints(
    corral: Corral, width: int, height: int, margin: int = 2, spacing: int = 8
) -> list[tuple[int, int]]:
    """Cells on the ring ``margin`` outside the corral, clockwise from the north-west
    corner, at most ``spacing`` apart (so the scout sees every border cell), clipped to
    the grid and deduplicated."""
    x0, y0 = max(0, corral.x0 - margin), max(0, corral.y0 - margin)
    x1, y1 = min(width - 1, corral.x1 + margin), min(height - 1, corral.y1 + margin)
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    pts: list[tuple[int, int]] = []
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
        n = max(1, math.ceil(max(abs(bx - ax), abs(by - ay)) / spacing))
        for k in range(n):
            p = (
                numerics.nearest_int(ax + (bx - ax) * k / n),
                numerics.nearest_int(ay + (by - ay) * k / n),
            )
            if not pts or pts[-1] != p:
                pts.append(p)
    return list(dict.fromkeys(pts))


class EntranceScout:
    """Walks the lap; :meth:`full_round` is the paper's FullRound()."""

    def __init__(
        self,
        corral: Corral,
        width: int,
        height: int,
        start: tuple[int, int],
        line_of_sight: int = 8,
        total_budget: int | None = None,
    ) -> None:
        self.corral = corral
        self.width, self.height = width, height
        wps = lap_waypoints(corral, width, height, spacing=max(2, line_of_sight))
        first = min(range(len(wps)), key=lambda i: (numerics.fixed_dist(wps[i], start), i))
        # Start at the nearest waypoint and end back on it: a closed lap.
        self.waypoints = [*wps[first:], *wps[:first], wps[first]]
        self._index = 0
        perimeter = 2 * (corral.x1 - corral.x0 + corral.y1 - corral.y0 + 8)
        self.total_budget = total_budget or 2 * (width + height) + 4 * perimeter
        self._wp_budget = 0
        self.steps = 0
        self._field: IntGrid | None = None
        self._box = self._make_box(margin=6)
        self.skipped: list[tuple[int, int]] = []

    def _make_box(self, margin: int) -> tuple[int, int, int, int]:
        c = self.corral
        return (
            max(0, c.x0 - margin),
            max(0, c.y0 - margin),
            min(self.width, c.x1 + margin + 1),
            min(self.height, c.y1 + margin + 1),
        )

    def full_round(self) -> bool:
        return self._index >= len(self.waypoints) or self.steps >= self.total_budget

    def _advance(self, skipped: bool) -> None:
        if skipped:
            self.skipped.append(self.waypoints[self._index])
        self._index += 1
        self._field = None

    def action(
        self,
        pos: tuple[int, int],
        obstacles: BoolGrid,
        is_blocked: Callable[[int, int], bool],
        rng: np.random.Generator,
    ) -> Direction:
        """Algorithm 2 line 14: the next move of the lap (SKIP once the lap is done)."""
        self.steps += 1
        while not self.full_round():
            goal = self.waypoints[self._index]
            if max(abs(goal[0] - pos[0]), abs(goal[1] - pos[1])) <= 1:
                self._advance(skipped=False)
                continue
            if self._wp_budget <= 0 and self._field is not None:
                self._advance(skipped=True)  # took too long: take what was seen
                continue
            move = self._move_towards(goal, pos, obstacles, is_blocked, rng)
            if move is None:
                self._advance(skipped=True)  # unreachable from here
                continue
            return move
        return Direction.SKIP

    def _move_towards(
        self,
        goal: tuple[int, int],
        pos: tuple[int, int],
        obstacles: BoolGrid,
        is_blocked: Callable[[int, int], bool],
        rng: np.random.Generator,
    ) -> Direction | None:
        bx0, by0, bx1, by1 = self._box
        inside = bx0 <= pos[0] < bx1 and by0 <= pos[1] < by1
        if not inside:
            # Far from the corral: walk greedily until the BFS box is reached.
            if self._field is None:
                self._field = np.zeros((1, 1), dtype=np.int32)
                steps = numerics.fixed_dist(goal, pos) // numerics.FIXED_UNITS
                self._wp_budget = 3 * steps + 20
            self._wp_budget -= 1
            return greedy_step(pos, goal, is_blocked, rng)
        local = (pos[0] - bx0, pos[1] - by0)
        if self._field is None or self._field.shape != (bx1 - bx0, by1 - by0):
            self._field = self._compute_field(goal, local, obstacles)
            reach = int(self._field[local])
            if reach == UNREACHED:
                return None
            self._wp_budget = 2 * reach + 10
        self._wp_budget -= 1

        def blocked_local(x: int, y: int) -> bool:
            return is_blocked(x + bx0, y + by0)

        move = step_down(self._field, local, blocked_local)
        if move is None:
            # New obstacles or an agent in the way: recompute once, else side-step.
            self._field = self._compute_field(goal, local, obstacles)
            if int(self._field[local]) == UNREACHED:
                return None
            move = step_down(self._field, local, blocked_local)
        if move is None:
            free = [m for m in MOVES if not is_blocked(pos[0] + m.dx, pos[1] + m.dy)]
            return free[int(rng.integers(len(free)))] if free else Direction.SKIP
        return move

    def _compute_field(
        self, goal: tuple[int, int], local: tuple[int, int], obstacles: BoolGrid
    ) -> IntGrid:
        bx0, by0, bx1, by1 = self._box
        passable = ~obstacles[bx0:bx1, by0:by1]
        c = self.corral
        passable[
            max(0, c.x0 - bx0) : max(0, c.x1 - bx0 + 1), max(0, c.y0 - by0) : max(0, c.y1 - by0 + 1)
        ] = False
        lg = (min(max(goal[0] - bx0, 0), bx1 - bx0 - 1), min(max(goal[1] - by0, 0), by1 - by0 - 1))
        return distance_field(passable, lg, stop_at=local)

    def entrances(
        self, obstacles: BoolGrid, seen: BoolGrid, pos: tuple[int, int]
    ) -> tuple[Entrance, ...]:
        """The entrances found: border cells reachable from where the scout stands."""
        bx0, by0, bx1, by1 = self._make_box(margin=3)
        passable = ~obstacles[bx0:bx1, by0:by1]
        c = self.corral
        passable[c.x0 - bx0 : c.x1 - bx0 + 1, c.y0 - by0 : c.y1 - by0 + 1] = False
        reach = np.zeros_like(obstacles)
        # Flood from the box cell nearest the scout (it stands outside the corral).
        sx = min(max(pos[0], bx0), bx1 - 1) - bx0
        sy = min(max(pos[1], by0), by1 - 1) - by0
        field = distance_field(passable, (sx, sy))
        reach[bx0:bx1, by0:by1] = (field != UNREACHED) & passable
        return find_entrances(c, obstacles, seen, reach)


# --- the way into the corral ---------------------------------------------------------------

FIELD_REFRESH = 10  # steps between recomputations of a corral field (if obstacles changed)
LOOKAHEAD = 6  # cells of the corral field followed from a herd's centre for its goal


def corral_cells(corral: Corral, width: int, height: int) -> BoolGrid:
    """The corral's cells as a grid mask."""
    mask = np.zeros((width, height), dtype=np.bool_)
    mask[corral.x0 : corral.x1 + 1, corral.y0 : corral.y1 + 1] = True
    return mask


def corral_inside(corral: Corral, width: int, height: int) -> BoolGrid:
    """The corral without its border ring: where herders should not walk (the cows they
    would scare there leave the corral again)."""
    mask = np.zeros((width, height), dtype=np.bool_)
    mask[corral.x0 + 1 : corral.x1, corral.y0 + 1 : corral.y1] = True
    return mask


def fill_unreached(field: IntGrid, corral: Corral) -> IntGrid:
    """``field`` with every cell no path reaches set to ``UNREACHED_FROM`` plus its
    Chebyshev distance to ``corral``: walled-in cells still slope towards the corral, far
    above any real way."""
    if not (field == UNREACHED).any():
        return field
    w, h = field.shape
    xs = np.arange(w)[:, None]
    ys = np.arange(h)[None, :]
    dx = np.maximum(np.maximum(corral.x0 - xs, xs - corral.x1), 0)
    dy = np.maximum(np.maximum(corral.y0 - ys, ys - corral.y1), 0)
    cheb = np.maximum(dx, dy).astype(np.int32) + UNREACHED_FROM
    return np.where(field == UNREACHED, cheb, field).astype(np.int32)


class CorralField:
    """A multi-source BFS distance field from a corral's cells over the cells not known to
    be obstacles (unknown counts as free), recomputed at most every ``FIELD_REFRESH`` steps
    when new obstacles have been seen. Cells it cannot reach get their Chebyshev distance
    to the corral plus 10,000, so following the field downhill never stalls on them."""

    def __init__(self, corral: Corral, width: int, height: int) -> None:
        self.corral = corral
        self.width, self.height = width, height
        self._sources = corral_cells(corral, width, height)
        self._field: IntGrid | None = None
        self._obstacles = -1
        self._step = -(10**9)

    @property
    def refreshed_at(self) -> int:
        """The step of the last recomputation."""
        return self._step

    def field(self, obstacles: BoolGrid, step: int, refresh: bool = True) -> IntGrid:
        """The field; with ``refresh`` False it is only computed if there is none yet (a
        caller keeping two fields recomputes one a step, to bound a step's time)."""
        n_obst = int(obstacles.sum())
        due = refresh and step - self._step >= FIELD_REFRESH
        if self._field is None or (n_obst != self._obstacles and due):
            field = multi_source_field(~obstacles, self._sources)
            self._field = fill_unreached(field, self.corral)
            self._obstacles = n_obst
            self._step = step
        return self._field

    def distance(self, field: IntGrid, point: tuple[float, float]) -> int:
        """The field's value at the cell nearest ``point``."""
        return int(field[clamp_cell(point, self.width, self.height)])

    def herd_goal(
        self, field: IntGrid, gcm: tuple[float, float], lookahead: int = LOOKAHEAD
    ) -> tuple[float, float]:
        """Where a herd centred on ``gcm`` should head: ``lookahead`` cells down the field
        (so round fences to the entrance); at the corral, deeper in towards its centre."""
        gx, gy = clamp_cell(gcm, self.width, self.height)
        x, y = descend(field, (gx, gy), lookahead)
        c = self.corral
        if int(field[x, y]) == 0:
            cx, cy = c.center
            ux, uy = unit(cx - x, cy - y)
            return (x + 4.0 * ux, y + 4.0 * uy)
        if (x, y) == (gx, gy):
            return c.center
        return (float(x), float(y))


class CorralDepth:
    """How deep inside the corral each of its cells lies: BFS steps from the passable cells
    just outside it (through known non-obstacles; a fenced side is no way in), so on the
    2008 map the depth grows from the open side. Cows shallower than a few cells walk out
    again by themselves (cows drift towards open space and each other, and under the real
    server's rules a cow blocked against a fence may escape out of a south-west corral);
    herders should push them deeper, but not walk deeper in themselves than the cows they
    push. Cells outside the corral have depth 0; corral cells with no way in count as
    deep (:data:`UNREACHED`)."""

    def __init__(self, corral: Corral, width: int, height: int) -> None:
        self.corral = corral
        self.width, self.height = width, height
        c = corral
        self._box = (
            max(0, c.x0 - 1),
            max(0, c.y0 - 1),
            min(width, c.x1 + 2),
            min(height, c.y1 + 2),
        )
        self._obstacles = -1
        self.depth = np.zeros((width, height), dtype=np.int32)

    def update(self, obstacles: BoolGrid) -> bool:
        """Recompute when the obstacles inside the corral's box changed; True if it did."""
        bx0, by0, bx1, by1 = self._box
        box = obstacles[bx0:bx1, by0:by1]
        n = int(box.sum())
        if n == self._obstacles:
            return False
        self._obstacles = n
        c = self.corral
        inside = np.zeros(box.shape, dtype=np.bool_)
        inside[c.x0 - bx0 : c.x1 - bx0 + 1, c.y0 - by0 : c.y1 - by0 + 1] = True
        field = multi_source_field(~box, ~inside & ~box)
        depth = np.zeros((self.width, self.height), dtype=np.int32)
        depth[bx0:bx1, by0:by1] = np.where(inside, field, 0)
        self.depth = depth
        return True

    def of(self, x: int, y: int) -> int:
        return int(self.depth[x, y]) if 0 <= x < self.width and 0 <= y < self.height else 0

    def deeper_than(self, depth: int) -> BoolGrid:
        """Corral cells deeper than ``depth`` (where herders should not walk)."""
        return self.depth > depth


class EnemyCorral:
    """Where the opponent's corral probably is. The sim-start gives only the own corral;
    contest maps put the other in the opposite corner, so the first guess is the own
    corral mirrored through the map's centre. Perceived enemy-corral cells
    (``Content.CORRAL_ENEMY``) then correct it: once some lie outside the guess, the
    estimate is the bounding box of all such cells seen so far."""

    def __init__(self, own: Corral, width: int, height: int) -> None:
        self.width, self.height = width, height
        self.guess = Corral(
            width - 1 - own.x1, height - 1 - own.y1, width - 1 - own.x0, height - 1 - own.y0
        )
        self.rect = self.guess
        self._seen: tuple[int, int, int, int] | None = None

    def update(self, perceptions: Mapping[str, Perception]) -> bool:
        """Fold in the step's perceptions; True when the estimate changed."""
        xs: list[npt.NDArray[np.int16]] = []
        ys: list[npt.NDArray[np.int16]] = []
        for p in perceptions.values():
            m = (p.contents & np.uint8(Content.CORRAL_ENEMY)) != 0
            if m.any():
                xs.append(p.xs[m])
                ys.append(p.ys[m])
        if not xs:
            return False
        return self.update_cells(np.concatenate(xs), np.concatenate(ys))

    def update_cells(self, xs: npt.ArrayLike, ys: npt.ArrayLike) -> bool:
        """Fold in enemy-corral cells seen this step; True when the estimate changed."""
        ax, ay = np.asarray(xs), np.asarray(ys)
        if not len(ax):
            return False
        box = (int(ax.min()), int(ay.min()), int(ax.max()), int(ay.max()))
        if self._seen is not None:
            s = self._seen
            box = (min(s[0], box[0]), min(s[1], box[1]), max(s[2], box[2]), max(s[3], box[3]))
        self._seen = box
        g = self.guess
        if g.x0 <= box[0] and g.y0 <= box[1] and box[2] <= g.x1 and box[3] <= g.y1:
            return False
        new = Corral(*box)
        changed = new != self.rect
        self.rect = new
        return changed
