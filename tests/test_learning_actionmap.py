"""The action mapper on constructed scenes, the herd frame and the heuristics."""

from __future__ import annotations

import numpy as np
import pytest

from herdteam.cowmodel import CowWeights
from herdteam.learning.actionmap import (
    REL_BACK,
    REL_FORWARD,
    REL_INWARD,
    REL_OUTWARD,
    REL_SKIP,
    CowBoard,
    frame_for,
    map_action,
)
from herdteam.learning.behaviours import Behaviour
from herdteam.learning.heuristics import exploration_action, middle_action, rotational_motion
from herdteam.protocol.messages import MOVES, Direction
from herdteam.tactics.herd import Herd

W = CowWeights()


def _scene(
    agent: tuple[int, int], cows: list[tuple[int, int]], obstacles: list[tuple[int, int]] = ()
) -> tuple[Herd, CowBoard]:
    grid = np.zeros((60, 60), dtype=bool)
    for o in obstacles:
        grid[o] = True
    herd = Herd.of([str(i) for i in range(len(cows))], cows)
    return herd, CowBoard.of(W, grid, cows, [agent])


def test_frame_round_trip_and_mirroring() -> None:
    f = frame_for((10.0, 18.0), (20.0, 20.0), (40.0, 20.0))  # agent north of the axis
    assert f.forward == pytest.approx((1.0, 0.0))
    assert f.inward == pytest.approx((0.0, 1.0))  # towards the axis: south
    for rel in range(1, 9):
        assert f.relative_of(*f.world(rel)) == rel
    g = frame_for((10.0, 22.0), (20.0, 20.0), (40.0, 20.0))  # mirrored: south of the axis
    assert g.inward == pytest.approx((0.0, -1.0))


@pytest.mark.parametrize(
    ("agent", "rel", "expected"),
    [
        ((15, 20), REL_FORWARD, Direction.EAST),
        ((15, 20), REL_BACK, Direction.WEST),
        ((15, 17), REL_INWARD, Direction.SOUTH),
        ((15, 17), REL_OUTWARD, Direction.NORTH),
        ((15, 20), REL_SKIP, Direction.SKIP),
    ],
)
def test_mapper_on_a_constructed_scene(
    agent: tuple[int, int], rel: int, expected: Direction
) -> None:
    cows = [(20, 19), (20, 20), (21, 20), (20, 21)]
    herd, board = _scene(agent, cows)
    frame = frame_for(agent, herd.gcm, (40.0, 20.0))
    assert map_action(rel, frame, agent, herd, (40.0, 20.0), board, MOVES, W) is expected


def test_mapper_avoids_blocked_moves() -> None:
    agent = (15, 20)
    herd, board = _scene(agent, [(20, 20), (21, 20)], obstacles=[(16, 20)])
    frame = frame_for(agent, herd.gcm, (40.0, 20.0))
    moves = [m for m in MOVES if m is not Direction.EAST]
    got = map_action(REL_FORWARD, frame, agent, herd, (40.0, 20.0), board, moves, W)
    assert got in (Direction.NORTHEAST, Direction.SOUTHEAST)


def test_mapper_is_the_same_for_agents_in_different_places() -> None:
    """Fig. 7: the same relative action means the same thing for agents elsewhere."""
    a_agent, b_agent = (15, 20), (45, 20)
    ha, ba = _scene(a_agent, [(20, 20), (21, 20)])
    hb, bb = _scene(b_agent, [(40, 20), (39, 20)])
    fa = frame_for(a_agent, ha.gcm, (50.0, 20.0))  # target east of herd A
    fb = frame_for(b_agent, hb.gcm, (10.0, 20.0))  # target west of herd B
    assert map_action(REL_FORWARD, fa, a_agent, ha, (50.0, 20.0), ba, MOVES, W) is Direction.EAST
    assert map_action(REL_FORWARD, fb, b_agent, hb, (10.0, 20.0), bb, MOVES, W) is Direction.WEST


def test_heuristics() -> None:
    gcm, target = (20.0, 20.0), (40.0, 20.0)
    f = frame_for((20.0, 12.0), gcm, target)  # agent due north of the herd
    assert middle_action(f) == REL_FORWARD
    rel = rotational_motion(f, (20.0, 12.0), gcm, herd_radius=2.0)
    vx, vy = f.world(rel)
    assert vx < 0  # circling towards the herd's back (west, away from the target)
    rng = np.random.default_rng(0)
    assert exploration_action(Behaviour.SOLO_HERDING, f, (0, 0), gcm, 2.0, True, rng) == 1
    picks = {
        exploration_action(Behaviour.SOLO_HERDING, f, (0, 0), gcm, 2.0, False, rng)
        for _ in range(300)
    }
    assert picks == set(range(9))  # heuristics off: uniform random actions
