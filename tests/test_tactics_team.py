"""The team tactics the opponents share (herdteam/tactics): clusters from seeds, formation
slots and their assignment, the corral's depth, the opponent's corral, long detours, and
groups that follow their herd."""

from __future__ import annotations

import math

import numpy as np
import pytest

from herdteam.protocol.messages import Content, Direction, Perception
from herdteam.tactics.assignment import Group, HerdGroups
from herdteam.tactics.corral import Corral, CorralDepth, EnemyCorral
from herdteam.tactics.explore import strips
from herdteam.tactics.formation import (
    assign_greedy,
    free_slot,
    line_slots,
    reach_along,
    wedge_slots,
)
from herdteam.tactics.herd import seeded_clusters
from herdteam.tactics.navigation import Walker
from tests.test_teamview import percept


def test_seeded_clusters_grow_from_the_cow_nearest_the_mean_and_stop_at_the_cap() -> None:
    line = [(10 + 2 * i, 10) for i in range(20)]  # links of length 2 < 3: one chain
    far = [(60, 60), (62, 62)]  # distance 2.83 < 3: linked; 60 cells from the chain
    clusters = seeded_clusters([*line, *far], link=3.0, cap=15)
    sizes = [len(c) for c in clusters]
    assert sizes[0] == 15 and sum(sizes) == 22
    first = set(clusters[0].tolist())
    assert first <= set(range(20))  # the seed is in the chain (nearest the overall mean)
    # Grown from the seed outwards, so the capped cluster is a contiguous run of the chain.
    assert max(first) - min(first) == 14
    assert sorted(map(sorted, (c.tolist() for c in clusters if len(c) == 2))) == [[20, 21]]
    assert seeded_clusters([], 3.0) == []
    assert [c.tolist() for c in seeded_clusters([(0, 0), (3, 0)], 3.0)] in ([[0], [1]], [[1], [0]])
    assert len(seeded_clusters(line, 3.0, cap=100, limit=1)) == 1


def test_wedge_slots_one_behind_then_pairs_to_the_flanks_further_back() -> None:
    slots = wedge_slots((10.0, 10.0), (1.0, 0.0), 5, spacing=3.0, side_offset=1.0)
    assert slots[0] == (10.0, 10.0)
    assert sorted(slots[1:3]) == [pytest.approx((11.0, 7.0)), pytest.approx((11.0, 13.0))]
    assert sorted(slots[3:5]) == [pytest.approx((12.0, 4.0)), pytest.approx((12.0, 16.0))]


def test_line_slots_are_evenly_spaced_and_3k_minus_2_long() -> None:
    pts = line_slots((0.0, 0.0), (0.0, 1.0), 3, spacing=3.0)
    assert pts == [pytest.approx((0.0, -3.0)), (0.0, 0.0), pytest.approx((0.0, 3.0))]
    length = math.dist(pts[0], pts[-1]) + 1
    assert length == pytest.approx(3 * 3 - 2)
    assert line_slots((5.0, 5.0), (1.0, 0.0), 1) == [(5.0, 5.0)]


def test_assign_greedy_takes_the_shortest_pairs_first() -> None:
    agents = {"a": (0, 0), "b": (10, 0), "c": (20, 0)}
    got = assign_greedy(agents, [(19.0, 0.0), (1.0, 0.0)])
    assert got == {"c": 0, "a": 1}  # b is the farthest from both: no slot
    assert assign_greedy({}, [(0.0, 0.0)]) == {} and assign_greedy(agents, []) == {}


def test_free_slot_moves_off_walls_to_the_far_side() -> None:
    obstacles = np.zeros((10, 10), dtype=np.bool_)
    obstacles[5, :] = True  # a wall at x = 5
    assert free_slot((3.0, 4.0), (1.0, 4.0), obstacles) == (3.0, 4.0)
    # The slot is in the wall; the herd is west of it: the free cell east of the wall.
    x, _ = free_slot((5.0, 4.0), (1.0, 4.0), obstacles)
    assert x == 6.0
    full = np.ones((3, 3), dtype=np.bool_)
    assert free_slot((1.0, 1.0), (0.0, 0.0), full) == (1.0, 1.0)


def test_reach_along_is_how_far_the_herd_extends() -> None:
    cows = np.array([(0, 0), (4, 0), (2, 3)], dtype=np.int64)
    assert reach_along(cows, (2.0, 1.0), (1.0, 0.0)) == pytest.approx(2.0)
    assert reach_along(cows, (2.0, 1.0), (0.0, 1.0)) == pytest.approx(2.0)


def test_corral_depth_grows_from_the_open_side_of_a_fenced_corral() -> None:
    corral = Corral(0, 15, 4, 19)  # south-west corner of a 20x20 map
    obstacles = np.zeros((20, 20), dtype=np.bool_)
    obstacles[5, 15:20] = True  # fence along the east side: the way in is from the north
    depth = CorralDepth(corral, 20, 20)
    assert depth.update(obstacles)
    assert not depth.update(obstacles)  # nothing new: not recomputed
    assert depth.of(2, 15) == 1 and depth.of(2, 19) == 5
    assert depth.of(4, 19) == 5  # next to the fence is not shallow
    assert depth.of(10, 10) == 0
    assert depth.deeper_than(2)[2, 18] and not depth.deeper_than(2)[2, 16]
    open_depth = CorralDepth(corral, 20, 20)
    open_depth.update(np.zeros((20, 20), dtype=np.bool_))
    assert open_depth.of(4, 19) == 1  # without the fence the east side is a way in


def _perception(pos: tuple[int, int], cells: list[tuple[int, int, int]]) -> Perception:
    return percept(0, pos, cells)


def test_enemy_corral_is_the_mirror_until_seen_elsewhere() -> None:
    enemy = EnemyCorral(Corral(0, 15, 4, 19), 20, 20)
    assert enemy.rect == Corral(15, 0, 19, 4)
    inside = _perception((14, 2), [(16, 2, Content.CORRAL_ENEMY), (14, 2, Content.ALLY)])
    assert not enemy.update({"a": inside})  # consistent with the guess
    assert enemy.rect == Corral(15, 0, 19, 4)
    cells = [(x, y, Content.CORRAL_ENEMY) for x in (8, 9) for y in (8, 9, 10)]
    assert enemy.update({"a": _perception((7, 9), cells)})
    assert enemy.rect == Corral(8, 2, 16, 10)  # the box of every enemy-corral cell seen
    assert not enemy.update({"a": _perception((7, 9), [(7, 9, Content.ALLY)])})


def test_walker_whole_map_gets_round_a_long_wall() -> None:
    """A dead end the BFS box cannot see out of: a wall from (20, 5) to (20, 59) and
    another closing it off below; the target lies beyond the wall's far end."""
    w = h = 60
    obstacles = np.zeros((w, h), dtype=np.bool_)
    obstacles[20, 5:] = True
    obstacles[21:, 40] = True
    no_go = np.zeros_like(obstacles)
    rng = np.random.default_rng(0)

    def walk(walker: Walker, steps: int) -> tuple[int, int]:
        pos = (22, 38)
        for step in range(steps):
            move = walker.step(
                "a",
                pos,
                (5.0, 50.0),
                obstacles,
                step,
                lambda x, y: not (0 <= x < w and 0 <= y < h) or bool(obstacles[x, y]),
                rng,
            )
            if move is Direction.SKIP:
                continue
            nxt = (pos[0] + move.dx, pos[1] + move.dy)
            if 0 <= nxt[0] < w and 0 <= nxt[1] < h and not obstacles[nxt]:
                pos = nxt
        return pos

    far = walk(Walker(no_go, whole_map=True), 150)
    assert math.dist(far, (5, 50)) <= 1.5
    boxed = walk(Walker(no_go), 150)
    assert boxed[0] > 20  # the box-limited walker stays behind the wall


class _H:
    def __init__(self, ids: tuple[str, ...], gcm: tuple[float, float]) -> None:
        self.ids, self.gcm = ids, gcm


def test_herd_groups_follow_their_herd_and_resize() -> None:
    groups: HerdGroups[_H] = HerdGroups()
    pos = {"a": (0, 0), "b": (1, 0), "c": (30, 30), "d": (31, 30)}
    want = {"big": 3, "small": 1}
    big, small = _H(("1", "2", "3"), (2.0, 2.0)), _H(("9",), (29.0, 29.0))
    got = groups.assign([big, small], pos, lambda h: want["big" if h is big else "small"], 0)
    assert [sorted(g.members) for g, _ in got] == [["a", "b", "c"], ["d"]]
    # Next step the herds are re-clustered: new objects, the same cows (one left, one new).
    big2, small2 = _H(("2", "3", "4"), (20.0, 20.0)), _H(("9",), (29.0, 29.0))
    got2 = groups.assign([small2, big2], pos, lambda h: 1 if h is small2 else 2, 1)
    by_herd = {id(h): sorted(g.members) for g, h in got2}
    assert by_herd[id(small2)] == ["d"]  # kept its herd (not the nearer agent c)
    assert by_herd[id(big2)] == ["b", "c"]  # shrank to 2: the farthest (a) was let go
    assert groups.assign([], pos, lambda h: 1, 2) == []


def test_the_stall_rule_turns_only_while_in_position() -> None:
    g = Group(["a"], {"1"})
    for step in range(30):
        g.track.append((step, (5.0, 5.0)))
        g.turn_when_stuck(step, False, 24, 1.5, 30.0, 90.0)
    assert g.turn == 0.0  # still getting into position: no turn
    turns = []
    for step in range(30, 200):
        g.track.append((step, (5.0, 5.0)))
        turns.append(g.turn_when_stuck(step, True, 24, 1.5, 30.0, 90.0))
    seen = list(dict.fromkeys(turns))
    assert seen[:5] == [0.0, 30.0, -30.0, 60.0, -60.0] and max(map(abs, seen)) == 90.0
    for step in range(200, 260):  # the herd moves again: straight
        g.track.append((step, (5.0 + (step - 200), 5.0)))
        g.turn_when_stuck(step, True, 24, 1.5, 30.0, 90.0)
    assert g.turn == 0.0


def test_strips_cut_the_longer_side() -> None:
    assert strips(90, 30, 3) == [
        (0.0, 0.0, 29.0, 29.0),
        (30.0, 0.0, 59.0, 29.0),
        (60.0, 0.0, 89.0, 29.0),
    ]
    assert strips(10, 40, 2)[1] == (0.0, 20.0, 9.0, 39.0)
    assert len(strips(10, 10, 0)) == 1
