"""Where herders stand round a herd: slots behind it, and how to reach them.

A herd is pushed by agents behind it (cows flee agents within four cells), so every
formation here is a set of points on the far side of the herd from where it should go,
plus the way there: :func:`detour` circles round the herd instead of through it (an agent
crossing a herd scatters it). :func:`assign_greedy` hands slots to agents, shortest
distance first.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.tactics.geometry import Vec, perpendicular, rotate, unit

Point = tuple[float, float]


def detour(pos: tuple[int, int], gcm: Point, radius: float, slot: Point) -> Point:
    """Where to head for ``slot`` without crossing the herd: the slot itself if the way is
    clear, else a point circling round the herd's centre at ``radius + 3``, towards it."""
    vx, vy = pos[0] - gcm[0], pos[1] - gcm[1]
    sx, sy = slot[0] - gcm[0], slot[1] - gcm[1]
    d = numerics.hypot(vx, vy)
    ang = numerics.signed_angle(vx, vy, sx, sy)  # pos -> slot
    safe = radius + 3.0
    # decided in fixed point: a way at exactly 45 degrees, or exactly 6 cells beyond
    # the safe radius, goes the same way on every machine
    turn, fx = numerics.fixed(abs(ang)), numerics.fixed
    if turn <= fx(45.0) or (fx(d) > fx(safe + 6.0) and turn <= fx(70.0)):
        return slot
    u = unit(vx, vy) if d > 1e-9 else unit(sx, sy)
    rx, ry = rotate(u, math.copysign(min(abs(ang), 50.0), ang))
    r = max(safe, min(d, safe + 2.0))
    return (gcm[0] + r * rx, gcm[1] + r * ry)


#: Slot directions round the back of a herd, in degrees from straight behind it, by the
#: number of agents: one straight behind, two at +-30, three at 0 and +-50.
ARC = {1: (0.0,), 2: (-30.0, 30.0), 3: (0.0, -50.0, 50.0)}


def arc_slots(
    cows: npt.NDArray[np.int64], gcm: Point, goal: Point, n: int, gap: float
) -> list[Point]:
    """``n`` points on an arc behind the herd (opposite ``goal``), each ``gap`` cells
    beyond the herd's outermost cow in its direction (:data:`ARC`): the formation of the
    baseline and of the contest team."""
    back = unit(gcm[0] - goal[0], gcm[1] - goal[1])
    if back == (0.0, 0.0):
        back = (1.0, 0.0)
    out = []
    for a in ARC[min(max(n, 1), 3)]:
        d = rotate(back, a)
        r = reach_along(cows, gcm, d) + gap
        out.append((gcm[0] + r * d[0], gcm[1] + r * d[1]))
    return out


def match_slots(
    team: Sequence[str],
    slots: Sequence[Point],
    positions: Mapping[str, tuple[int, int]],
    gcm: Point,
) -> list[str]:
    """The agents in slot order: agents and slots both sorted by their angle round the
    herd, counted from the first slot's, so the agents' paths don't cross. Angles are
    compared in fixed point; equal angles go by slot index and agent name."""
    if len(team) == 1:
        return list(team)
    half = numerics.fixed(numerics.PI)

    def angle(p: Point) -> int:
        return numerics.fixed(numerics.atan2(p[1] - gcm[1], p[0] - gcm[0]))

    ref = angle(slots[0])

    def rel(p: Point) -> int:  # in [0, 2 pi): the first slot's angle is pi
        return (angle(p) - ref + half) % (2 * half)

    slot_order = sorted(range(len(slots)), key=lambda i: (rel(slots[i]), i))
    agents = sorted(team, key=lambda a: (rel(positions[a]), a))
    out = [""] * len(slots)
    for i, a in zip(slot_order, agents, strict=True):
        out[i] = a
    return out


def herd_radius(cows: npt.NDArray[np.int64], gcm: Point) -> float:
    """Largest Euclidean distance of a cow from ``gcm`` (0 for one cow)."""
    rel = cows.astype(np.float64) - np.asarray(gcm)
    return float(numerics.hypot_np(rel[:, 0], rel[:, 1]).max()) if len(rel) else 0.0


def reach_along(cows: npt.NDArray[np.int64], gcm: Point, direction: Vec) -> float:
    """How far the herd extends from ``gcm`` along ``direction`` (a unit vector), >= 0."""
    if not len(cows):
        return 0.0
    along = (cows[:, 0] - gcm[0]) * direction[0] + (cows[:, 1] - gcm[1]) * direction[1]
    return float(max(0.0, along.max()))


def wedge_slots(
    base: Point, back: Vec, n: int, spacing: float = 3.0, side_offset: float = 1.0
) -> list[Point]:
    """``n`` slots round ``base``: one on it, then pairs to the flanks ``spacing`` apart
    across ``back`` (the unit vector pointing away from the goal), each pair
    ``side_offset`` further back: the Jason 2008 team's formation (peer-teams.md)."""
    across = perpendicular(back)
    out: list[Point] = []
    for i in range(n):
        rank = (i + 1) // 2
        sign = 1.0 if i % 2 else -1.0
        lat = sign * spacing * rank if i else 0.0
        bk = side_offset * rank
        out.append(
            (base[0] + lat * across[0] + bk * back[0], base[1] + lat * across[1] + bk * back[1])
        )
    return out


def line_slots(centre: Point, along: Vec, n: int, spacing: float = 3.0) -> list[Point]:
    """``n`` evenly spaced points on a line through ``centre`` along the unit ``along``,
    ``spacing`` apart (the line is ``spacing * (n - 1) + 1`` cells long: Brainbug's 3k-2)."""
    half = spacing * (n - 1) / 2.0
    return [
        (centre[0] + (spacing * i - half) * along[0], centre[1] + (spacing * i - half) * along[1])
        for i in range(n)
    ]


def assign_greedy(agents: Mapping[str, tuple[int, int]], slots: Sequence[Point]) -> dict[str, int]:
    """Slot index per agent: repeatedly the (agent, slot) pair with the shortest
    Chebyshev distance (the 8-connected path length on an open grid), ties by name and
    slot order. With fewer agents than slots the farthest slots stay empty."""
    names = sorted(agents)
    if not names or not slots:
        return {}
    pos = np.array([agents[a] for a in names], dtype=np.float64).reshape(-1, 2)
    sl = np.asarray(slots, dtype=np.float64).reshape(-1, 2)
    cost = np.abs(pos[:, None, :] - sl[None, :, :]).max(axis=2)
    out: dict[str, int] = {}
    for _ in range(min(len(names), len(sl))):
        i, j = np.unravel_index(int(np.argmin(numerics.fixed_np(cost))), cost.shape)
        out[names[int(i)]] = int(j)
        cost[int(i), :] = np.inf
        cost[:, int(j)] = np.inf
    return out


def way_is_clear(obstacles: npt.NDArray[np.bool_], a: tuple[int, int], b: Point) -> bool:
    """No known obstacle on the cells of the straight segment from cell ``a`` to point
    ``b`` (one cell per Chebyshev step, each the segment's point rounded in fixed point)."""
    w, h = obstacles.shape
    bx, by = numerics.nearest_int(b[0]), numerics.nearest_int(b[1])
    n = max(abs(bx - a[0]), abs(by - a[1]))
    for k in range(1, n + 1):
        x = numerics.nearest_int(a[0] + (b[0] - a[0]) * k / n)
        y = numerics.nearest_int(a[1] + (b[1] - a[1]) * k / n)
        if 0 <= x < w and 0 <= y < h and obstacles[x, y]:
            return False
    return True


def free_slot(slot: Point, gcm: Point, obstacles: npt.NDArray[np.bool_], search: int = 3) -> Point:
    """``slot``, or, when it falls on a known obstacle or off the grid, the nearest free cell
    within ``search`` (Chebyshev) that lies farthest from the herd's centre ``gcm``: behind
    a wall rather than in the herd (a cow fears an agent through a wall as well)."""
    w, h = obstacles.shape
    x, y = numerics.nearest_int(slot[0]), numerics.nearest_int(slot[1])
    if 0 <= x < w and 0 <= y < h and not obstacles[x, y]:
        return slot
    for r in range(1, search + 1):
        best: Point | None = None
        best_d = -1
        for dx in range(-r, r + 1):
            for dy in range(-r, r + 1):
                if max(abs(dx), abs(dy)) != r:
                    continue
                cx, cy = x + dx, y + dy
                if not (0 <= cx < w and 0 <= cy < h) or obstacles[cx, cy]:
                    continue
                d = numerics.fixed_dist((cx, cy), gcm)
                if d > best_d:
                    best, best_d = (float(cx), float(cy)), d
        if best is not None:
            return best
    return slot


def assign_in_order(
    agents: Mapping[str, tuple[int, int]], slots: Sequence[Point]
) -> dict[str, int]:
    """Slot index per agent, slot by slot in the formation's order: each slot takes the
    nearest agent left (Chebyshev distance, in fixed point; ties by name), as the Jason
    team allocated its formation (the middle slot first, then the flanks). Unlike
    :func:`assign_greedy` the first slots are filled even when a later one has a nearer
    agent. With fewer agents than slots the last slots stay empty."""
    left = sorted(agents)
    out: dict[str, int] = {}
    for j, (sx, sy) in enumerate(slots):
        if not left:
            break
        best = min(
            left,
            key=lambda a: (
                numerics.fixed(max(abs(agents[a][0] - sx), abs(agents[a][1] - sy))),
                a,
            ),
        )
        out[best] = j
        left.remove(best)
    return out
