"""Small movement helpers: feasible moves, greedy steps, a vectorised BFS distance field,
following a field downhill, and :class:`Walker` (greedy with a BFS fallback) for agents.

Agents move one cell a step; a move into an obstacle, off the grid or into an occupied
cell fails (it becomes a skip), so every helper here filters those out first.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics
from herdteam.protocol.messages import ALL_DIRECTIONS, MOVES, Direction
from herdteam.tactics.geometry import clamp_cell

BoolGrid = npt.NDArray[np.bool_]
IntGrid = npt.NDArray[np.int32]

#: Unreached cells of a distance field.
UNREACHED = np.iinfo(np.int32).max
STUCK_STEPS = 6  # steps a walker keeps BFS-stepping after greedy got stuck
BFS_MARGIN = 8  # cells round the agent and its target in a walker's BFS box
_OFFSETS = tuple((m.dx, m.dy) for m in MOVES)
_F = numerics.fixed  # distances are compared in fixed point
UNREACHED_FIXED = 2**62  # farther than any distance in fixed point


def feasible_moves(pos: tuple[int, int], is_blocked: Callable[[int, int], bool]) -> list[Direction]:
    """The eight moves whose destination ``is_blocked`` says is enterable."""
    x, y = pos
    return [m for m in MOVES if not is_blocked(x + m.dx, y + m.dy)]


def closest_move(
    moves: list[Direction], pos: tuple[int, int], goal: tuple[float, float]
) -> tuple[Direction, int]:
    """The move (of a non-empty list) ending nearest ``goal`` (ties: the first), and that
    distance in fixed point (:func:`herdteam.numerics.fixed`: moves equally near in exact
    arithmetic tie on every machine)."""
    x, y = pos
    best, best_d = moves[0], UNREACHED_FIXED
    for m in moves:
        d = numerics.fixed(numerics.hypot(goal[0] - x - m.dx, goal[1] - y - m.dy))
        if d < best_d:
            best, best_d = m, d
    return best, best_d


def greedy_step(
    pos: tuple[int, int],
    goal: tuple[float, float],
    is_blocked: Callable[[int, int], bool],
    rng: np.random.Generator,
) -> Direction:
    """The feasible move that gets closest to ``goal``; a random one when none gets closer.

    The random escape keeps agents from freezing in front of an obstacle (a greedy rule has
    no memory; a few random steps usually get round the sparse obstacles of the maps).
    """
    x, y = pos
    here = numerics.fixed(numerics.hypot(goal[0] - x, goal[1] - y))
    if here < _F(0.5):
        return Direction.SKIP
    moves = feasible_moves(pos, is_blocked)
    if not moves:
        return Direction.SKIP
    best, best_d = closest_move(moves, pos, goal)
    if best_d >= here:
        return moves[int(rng.integers(len(moves)))]
    return best


def distance_field(
    passable: BoolGrid, goal: tuple[int, int], stop_at: tuple[int, int] | None = None
) -> IntGrid:
    """8-connected BFS step counts from ``goal`` over ``passable`` cells (numpy dilation).

    ``stop_at``: stop as soon as that cell is reached (the rest stays UNREACHED). The goal
    itself counts as passable. Cost: one whole-array pass per BFS layer, so keep the grid
    small (callers crop to a box).
    """
    w, h = passable.shape
    gx, gy = goal
    sources = np.zeros((w, h), dtype=np.bool_)
    if 0 <= gx < w and 0 <= gy < h:
        sources[gx, gy] = True
    return multi_source_field(passable, sources, stop_at)


def multi_source_field(
    passable: BoolGrid, sources: BoolGrid, stop_at: tuple[int, int] | None = None
) -> IntGrid:
    """8-connected BFS step counts from every ``sources`` cell over ``passable`` cells.

    Sources count as passable; ``stop_at`` as in :func:`distance_field`. With the ``fast``
    extra the compiled queue search of :mod:`herdteam.kernels` gives the same counts.
    """
    w, h = passable.shape
    if kernels.layered_bfs is not None and (
        stop_at is None or (0 <= stop_at[0] < w and 0 <= stop_at[1] < h)
    ):
        sx, sy = stop_at if stop_at is not None else (-1, -1)
        return kernels.layered_bfs(
            np.ascontiguousarray(passable, dtype=np.bool_),
            np.ascontiguousarray(sources, dtype=np.bool_),
            int(sx),
            int(sy),
            UNREACHED,
        )
    return dilation_field(passable, sources, stop_at)


def dilation_field(
    passable: BoolGrid, sources: BoolGrid, stop_at: tuple[int, int] | None = None
) -> IntGrid:
    """:func:`multi_source_field` in numpy: one whole-array dilation per BFS layer."""
    dist = np.full(passable.shape, UNREACHED, dtype=np.int32)
    frontier = sources.copy()
    dist[frontier] = 0
    seen = frontier.copy()
    layer = 0
    while frontier.any():
        layer += 1
        grown = frontier.copy()
        grown[1:, :] |= frontier[:-1, :]
        grown[:-1, :] |= frontier[1:, :]
        g2 = grown.copy()
        g2[:, 1:] |= grown[:, :-1]
        g2[:, :-1] |= grown[:, 1:]
        frontier = g2 & passable & ~seen
        seen |= frontier
        dist[frontier] = layer
        if stop_at is not None and seen[stop_at]:
            break
    return dist


def step_down(
    dist: IntGrid, pos: tuple[int, int], is_blocked: Callable[[int, int], bool]
) -> Direction | None:
    """The feasible move to the neighbour with the smallest distance (None: no progress)."""
    w, h = dist.shape
    x, y = pos
    here = int(dist[x, y]) if 0 <= x < w and 0 <= y < h else UNREACHED
    best: Direction | None = None
    best_d = here
    for m in MOVES:
        nx, ny = x + m.dx, y + m.dy
        if not (0 <= nx < w and 0 <= ny < h) or is_blocked(nx, ny):
            continue
        dv = int(dist[nx, ny])
        if dv < best_d:
            best, best_d = m, dv
    return best


def random_direction(rng: np.random.Generator) -> Direction:
    """RandomAction() of Algorithm 2: one of the nine actions, uniformly."""
    return ALL_DIRECTIONS[int(rng.integers(len(ALL_DIRECTIONS)))]


def descend(field: IntGrid, start: tuple[int, int], steps: int) -> tuple[int, int]:
    """Follow ``field`` downhill from ``start`` for up to ``steps`` cells (off-grid
    neighbours count as the edge cell they clip to; ties: the first in ``MOVES`` order)."""
    w, h = field.shape
    x, y = start
    for _ in range(steps):
        here = int(field[x, y])
        if here == 0:
            break
        best, bx, by = here, x, y
        for dx, dy in _OFFSETS:
            nx = min(max(x + dx, 0), w - 1)
            ny = min(max(y + dy, 0), h - 1)
            v = int(field[nx, ny])
            if v < best:
                best, bx, by = v, nx, ny
        if best >= here:
            break
        x, y = bx, by
    return x, y



def descend_towards(
    field: IntGrid, start: tuple[int, int], steps: int, goal: tuple[int, int]
) -> tuple[int, int]:
    """Follow ``field`` downhill from ``start`` for up to ``steps`` cells, like
    :func:`descend`, but of the neighbours equally far down take the one nearest ``goal``
    (squared distance, in integers; then ``MOVES`` order): on an 8-connected grid many
    shortest paths lead to a far goal, and the first-in-order one leaves the straight line
    by up to 90 degrees (north or east first) until it has to turn; this one keeps close
    to the line."""
    w, h = field.shape
    x, y = start
    gx, gy = goal
    for _ in range(steps):
        here = int(field[x, y])
        if here == 0:
            break
        best, bx, by, bd = here, x, y, 0
        for dx, dy in _OFFSETS:
            nx = min(max(x + dx, 0), w - 1)
            ny = min(max(y + dy, 0), h - 1)
            v = int(field[nx, ny])
            d = (nx - gx) * (nx - gx) + (ny - gy) * (ny - gy)
            if v < best or (v == best and v < here and d < bd):
                best, bx, by, bd = v, nx, ny, d
        if best >= here:
            break
        x, y = bx, by
    return x, y

class Walker:
    """Moves agents towards targets: greedy while that makes progress, else a BFS step on
    the known map (a box round the agent and its target), for a few steps once greedy got
    stuck against an obstacle. ``no_go`` cells (e.g. the own corral's inside) are never
    entered by the BFS. One walker per team; it remembers per agent when it got stuck.

    With ``whole_map``, when the box holds no way to the target (a long detour round a
    wall), the BFS runs over the whole known map once per agent and target cell and is
    reused while the target stays on that cell.
    """

    def __init__(self, no_go: BoolGrid, whole_map: bool = False) -> None:
        self.no_go = no_go
        self.whole_map = whole_map
        self._stuck: dict[str, int] = {}
        self._far: dict[str, tuple[tuple[int, int], int, IntGrid]] = {}

    def step(
        self,
        name: str,
        pos: tuple[int, int],
        target: tuple[float, float],
        obstacles: BoolGrid,
        now: int,
        blocked: Callable[[int, int], bool],
        rng: np.random.Generator,
    ) -> Direction:
        """The move of agent ``name`` at step ``now`` (SKIP when on the target)."""
        x, y = pos
        here = numerics.fixed(numerics.hypot(target[0] - x, target[1] - y))
        if here < _F(0.75):
            return Direction.SKIP
        moves = feasible_moves(pos, blocked)
        if not moves:
            return Direction.SKIP
        best, best_d = closest_move(moves, pos, target)
        if self.whole_map and here >= _F(2.0):
            detour = self.follow_far(name, pos, target, blocked)
            if detour is not None:
                return detour
        stuck = self._stuck.get(name, -(10**9))
        if best_d < here - _F(0.2) and now - stuck > STUCK_STEPS:
            return best
        if here < _F(2.0):
            return best if best_d < here else Direction.SKIP
        bfs = self.bfs_step(pos, target, obstacles, blocked)
        if bfs is None and self.whole_map:
            bfs = self.far_step(name, pos, target, obstacles, blocked)
        if bfs is not None:
            if best_d >= here - _F(0.2):
                self._stuck[name] = now
            return bfs
        if best_d < here:
            return best
        return moves[int(rng.integers(len(moves)))]

    def bfs_step(
        self,
        pos: tuple[int, int],
        target: tuple[float, float],
        obstacles: BoolGrid,
        blocked: Callable[[int, int], bool],
    ) -> Direction | None:
        """One step along a shortest known path to ``target`` (None: none in the box)."""
        w, h = obstacles.shape
        tx, ty = clamp_cell(target, w, h)
        x0 = max(0, min(pos[0], tx) - BFS_MARGIN)
        y0 = max(0, min(pos[1], ty) - BFS_MARGIN)
        x1 = min(w, max(pos[0], tx) + BFS_MARGIN + 1)
        y1 = min(h, max(pos[1], ty) + BFS_MARGIN + 1)
        passable = ~(obstacles[x0:x1, y0:y1] | self.no_go[x0:x1, y0:y1])
        local = (pos[0] - x0, pos[1] - y0)
        field = distance_field(passable, (tx - x0, ty - y0), stop_at=local)
        if int(field[local]) == UNREACHED:
            return None
        return step_down(field, local, lambda a, b: blocked(a + x0, b + y0))

    def follow_far(
        self,
        name: str,
        pos: tuple[int, int],
        target: tuple[float, float],
        blocked: Callable[[int, int], bool],
    ) -> Direction | None:
        """Keep to the whole-map path found earlier while the target stays within two
        cells of where it was (greedy would walk back into the dead end)."""
        kept = self._far.get(name)
        if kept is None:
            return None
        (gx, gy), _, field = kept
        if max(abs(gx - target[0]), abs(gy - target[1])) > 2.5:
            del self._far[name]
            return None
        return step_down(field, pos, blocked)

    def far_step(
        self,
        name: str,
        pos: tuple[int, int],
        target: tuple[float, float],
        obstacles: BoolGrid,
        blocked: Callable[[int, int], bool],
    ) -> Direction | None:
        """One step along a shortest path over the whole known map (field cached per agent
        and target cell; recomputed when new obstacles were seen)."""
        w, h = obstacles.shape
        goal = clamp_cell(target, w, h)
        n_obst = int(obstacles.sum())
        kept = self._far.get(name)
        if kept is None or kept[0] != goal or kept[1] != n_obst:
            passable = ~(obstacles | self.no_go)
            kept = (goal, n_obst, distance_field(passable, goal))
            self._far[name] = kept
        field = kept[2]
        if int(field[pos]) == UNREACHED:
            return None
        return step_down(field, pos, blocked)
