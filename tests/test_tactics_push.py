"""Cow phases and model-predictive push gains, checked against the simulator's own rules."""

from __future__ import annotations

import numpy as np
import pytest

from fake_massim.core import World, simulation_rng
from fake_massim.maps import small_world
from fake_massim.rules import RulesProfile
from herdteam.cowmodel import DIRECTION_OFFSETS, CowWeights
from herdteam.learning.actionmap import CowBoard
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction, Perception
from herdteam.tactics.corral import Corral
from herdteam.tactics.phases import PhaseTracker
from herdteam.tactics.push import ENEMY_PENALTY, MAX_GAIN, CorralPotential, push_gains


def _seen(step: int, cows: list[tuple[str, int, int]]) -> dict[str, Perception]:
    p = Perception.build(
        step=step, request_id="r", deadline=0, posx=0, posy=0, score=0,
        xs=[], ys=[], contents=[], cows=cows,
    )  # fmt: skip
    return {"a": p}


def test_one_move_tells_a_cows_phase() -> None:
    t = PhaseTracker()
    t.update(10, _seen(10, [("c1", 5, 5), ("c2", 7, 7)]))
    t.update(11, _seen(11, [("c1", 6, 5), ("c2", 7, 7)]))  # c1 moved into perception 11
    assert t.due_next("c2", 11) is None  # never seen moving
    # c1 moves again between perceptions 13 and 14, 16 and 17 ...
    assert [t.due_next("c1", s) for s in (11, 12, 13, 14, 15, 16)] == [
        False, False, True, False, False, True,
    ]  # fmt: skip
    w = t.due_weights(["c1", "c2"], 13, not_due=0.25)
    assert w.tolist() == [1.0, pytest.approx(1 / 3)]
    assert t.due_weights(["c1"], 14, not_due=0.25).tolist() == [0.25]


def test_a_gap_in_sightings_tells_nothing() -> None:
    t = PhaseTracker()
    t.update(10, _seen(10, [("c1", 5, 5)]))
    t.update(12, _seen(12, [("c1", 6, 5)]))  # not seen at 11: when it moved is unknown
    assert not t.known("c1")


def test_the_tracker_learns_the_simulators_phases() -> None:
    """Over a real game's perceptions the tracker's predictions are never wrong."""
    cfg = small_world(3, size=30, cows=20, obstacles=5, corral=6, steps=60)
    world = World(cfg, simulation_rng(cfg, 0))
    t = PhaseTracker()
    wrong = right = 0
    for _ in range(59):
        step = world.step_index
        t.update(step, {str(i): p for i, p in enumerate(world.perceptions(deadline=0))})
        due = set(world.due_cows().tolist())
        for cid in world.cow_ids:
            guess = t.due_next(cid, step)
            if guess is not None:
                right += guess == (world.cow_ids.index(cid) in due)
                wrong += guess != (world.cow_ids.index(cid) in due)
        world.step([Direction.SKIP] * len(world.agents))
    assert right > 100 and wrong == 0, (right, wrong)


def _scene(rules: RulesProfile) -> tuple[World, CorralPotential, list[int]]:
    """A tight herd in a corral corner with an agent next to it."""
    cfg = small_world(1, size=24, cows=0, obstacles=0, corral=6, steps=50)
    cfg = cfg.with_changes(rules=rules, cows=((4, 17), (5, 17), (5, 16), (6, 16), (4, 15)))
    world = World(cfg, simulation_rng(cfg, 0))
    c = cfg.corrals[0]
    pot = CorralPotential(Corral(c.x0, c.y0, c.x1, c.y1), cfg.width, cfg.height, depth_cap=4)
    pot.update(np.zeros((cfg.width, cfg.height), dtype=np.bool_), 0)
    return world, pot, list(range(len(cfg.cows)))


@pytest.mark.parametrize("rules", list(RulesProfile))
def test_push_gains_are_the_simulators_expected_progress(rules: RulesProfile) -> None:
    """For every move of an agent, push_gains equals the expected potential drop under
    the simulator's own claim distribution with the agent on the move's cell."""
    world, pot, cows = _scene(rules)
    agents = world.agent_pos.copy()
    here = (7, 14)
    agents[0] = here
    far = [(20 - i, 2) for i in range(1, len(agents))]
    agents[1:] = far
    shown = np.ones(len(world.cow_pos), dtype=bool)
    cow_pos = world.cow_pos.copy()
    world.restore(0, agents, cow_pos, shown)
    weights = CowWeights()
    board = CowBoard.of(
        weights, np.zeros((world.width, world.height), bool), cow_pos.tolist(), agents.tolist()
    )
    idx = np.array(cows)
    cands = np.array([(here[0] + dx, here[1] + dy) for dx, dy in DIRECTION_OFFSETS])
    padded = pot.padded(board.pad)
    west = rules is RulesProfile.MASSIM2011
    got = push_gains(board, padded, cow_pos[idx], np.ones(len(idx)), here, cands, weights, west)
    p = pot.values
    for k, cell in enumerate(cands.tolist()):
        moved = agents.copy()
        moved[0] = cell
        world.restore(0, moved, cow_pos, shown)
        probs = world.cow_claim_table(idx)
        want = 0.0
        for i, (x, y) in enumerate(cow_pos[idx].tolist()):
            for j, (dx, dy) in enumerate(DIRECTION_OFFSETS.tolist()):
                g = np.clip(p[x, y] - p[x + dx, y + dy], -MAX_GAIN, MAX_GAIN) if j else 0.0
                want += probs[i, j] * g
        assert got[k] == pytest.approx(want, abs=1e-9), (ALL_DIRECTIONS[k], got[k], want)
    assert got.max() > got.min() + 0.5  # the moves really differ


def test_the_potential_leads_round_a_fence_and_deepens_inside() -> None:
    """A fenced corral: cows east of the fence must go round its end; inside, depth
    grows from the open side and is capped."""
    w = h = 20
    corral = Corral(0, 14, 5, 19)  # south-west corner
    obstacles = np.zeros((w, h), dtype=np.bool_)
    obstacles[6, 14:20] = True  # fence on the corral's east side
    pot = CorralPotential(corral, w, h, depth_cap=3)
    v = pot.update(obstacles, 0)
    assert v[7, 18] > v[7, 13]  # behind the fence is farther than at its end
    assert v[3, 13] == 1.0 and v[3, 14] == -1.0  # the open (north) side
    assert v[3, 15] == -2.0 and v[3, 19] == -3.0  # deeper, capped at 3
    assert pot.depth[3, 19] == 6


def test_the_opponents_corral_costs_and_a_change_recomputes() -> None:
    w = h = 20
    pot = CorralPotential(Corral(0, 14, 5, 19), w, h)
    obstacles = np.zeros((w, h), dtype=np.bool_)
    plain = pot.update(obstacles, 0).copy()
    pot.set_enemy(Corral(14, 0, 19, 5))
    v = pot.update(obstacles, 1)  # within FIELD_REFRESH, yet the new enemy corral counts
    assert v[16, 2] == plain[16, 2] + ENEMY_PENALTY
    assert v[10, 10] == plain[10, 10] and v[2, 17] == plain[2, 17]
    pot.set_enemy(None)
    assert pot.update(obstacles, 2)[16, 2] == plain[16, 2]
