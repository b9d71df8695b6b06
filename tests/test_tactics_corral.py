"""Entrance discovery (FullRound) on maps with blocked corral sides, and its termination."""

from __future__ import annotations

import numpy as np

from herdteam.protocol.messages import Direction
from herdteam.tactics.corral import (
    Corral,
    EntranceScout,
    Side,
    find_entrances,
    lap_waypoints,
)

SIZE = 30
CORRAL = Corral(10, 10, 15, 15)


def _walk(
    obstacles: np.ndarray, start: tuple[int, int], sight: int = 8
) -> tuple[EntranceScout, set[tuple[tuple[int, int], tuple[Side, ...]]], int]:
    """Drive the scout with a perfect local view; return it, what it found and its steps."""
    w, h = obstacles.shape
    seen = np.zeros_like(obstacles)
    known = np.zeros_like(obstacles)
    pos = start
    rng = np.random.default_rng(0)
    scout = EntranceScout(CORRAL, w, h, start, sight)

    def blocked(x: int, y: int) -> bool:
        return not (0 <= x < w and 0 <= y < h) or bool(known[x, y])

    steps = 0
    while not scout.full_round():
        x0, x1 = max(0, pos[0] - sight), min(w, pos[0] + sight + 1)
        y0, y1 = max(0, pos[1] - sight), min(h, pos[1] + sight + 1)
        seen[x0:x1, y0:y1] = True
        known[x0:x1, y0:y1] = obstacles[x0:x1, y0:y1]
        move = scout.action(pos, known, blocked, rng)
        nx, ny = pos[0] + move.dx, pos[1] + move.dy
        if move is not Direction.SKIP and 0 <= nx < w and 0 <= ny < h and not obstacles[nx, ny]:
            pos = (nx, ny)
        steps += 1
        assert steps <= scout.total_budget + 1, "the lap must terminate"
    found = {(e.position, e.sides) for e in scout.entrances(known, seen, pos)}
    return scout, found, steps


def test_waypoints_ring_the_corral_clockwise() -> None:
    wps = lap_waypoints(CORRAL, SIZE, SIZE, margin=2, spacing=8)
    assert wps[0] == (8, 8) and (17, 8) in wps and (17, 17) in wps and (8, 17) in wps
    assert len(set(wps)) == len(wps)


def test_blocked_east_side_has_no_entrances() -> None:
    obstacles = np.zeros((SIZE, SIZE), dtype=bool)
    obstacles[16, 9:17] = True  # a wall right outside the east border
    obstacles[12, 10] = True  # an obstacle on the north border itself
    scout, found, _ = _walk(obstacles, (2, 2))
    cells = {pos for pos, _ in found}
    assert not scout.skipped  # the lap is possible
    assert all(x != 15 or y in (10, 15) for x, y in cells)  # east border only as corners
    assert (12, 10) not in cells
    assert ((10, 10), (Side.NORTH, Side.WEST)) in found
    assert ((15, 10), (Side.NORTH,)) in found  # corner: the east side is walled
    assert ((13, 15), (Side.SOUTH,)) in found
    # North 6 - 1 obstacle, south 6, west 4 more (rows 11-14).
    assert len(cells) == 5 + 6 + 4


def test_lap_impossible_terminates_with_what_was_found() -> None:
    obstacles = np.zeros((SIZE, SIZE), dtype=bool)
    # Walls from the corral's east and west borders to the grid edges cut the map in two.
    obstacles[16:, 12] = True
    obstacles[:10, 12] = True
    scout, found, steps = _walk(obstacles, (12, 2))
    assert scout.skipped, "the southern waypoints are unreachable and must be skipped"
    cells = {pos for pos, _ in found}
    assert any(y == 10 for _, y in cells)  # the north side was found
    assert not any(y == 15 for _, y in cells)  # the south side is not reachable from here
    assert steps <= scout.total_budget


def test_corral_in_a_grid_corner() -> None:
    corral = Corral(0, 24, 5, 29)
    obstacles = np.zeros((SIZE, SIZE), dtype=bool)
    seen = np.ones_like(obstacles)
    reach = ~obstacles
    reach[0:6, 24:30] = False
    found = find_entrances(corral, obstacles, seen, reach)
    sides = {s for e in found for s in e.sides}
    assert sides == {Side.NORTH, Side.EAST}  # west and south face the grid's edge


def test_a_corral_holds_the_rows_inside_its_bounds_edges_included() -> None:
    c = Corral(2, 3, 5, 7)
    cells = np.array([(2, 3), (5, 7), (1, 3), (6, 7), (3, 2), (4, 8), (3, 5)])
    assert c.holds(cells).tolist() == [True, True, False, False, False, False, True]
    assert c.holds(cells.astype(np.float64) + 0.5).tolist()[-1]
    assert [c.contains(int(x), int(y)) for x, y in cells] == c.holds(cells).tolist()
