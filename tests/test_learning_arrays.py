"""The learning team as arrays against its reference, unit by unit, on random cases.

Each array function of herdteam.learning.{decide, herds, qstore, mapper} must give what
the one-agent-at-a-time reference (herdteam.learning.{state, behaviours, heuristics,
actionmap, transfer}, herdteam.tactics.herd) gives for the same inputs.
"""

from __future__ import annotations

import numpy as np
import pytest

from herdteam.cowmodel import CowWeights
from herdteam.learning import decide
from herdteam.learning.actionmap import CowBoard, MapRequest, frame_for, map_actions
from herdteam.learning.behaviours import BEHAVIOURS, decompose
from herdteam.learning.herds import choose_herds, cluster_team_cows, groups
from herdteam.learning.heuristics import rotational_motion
from herdteam.learning.mapper import map_moves
from herdteam.learning.qstore import Cells, QStore
from herdteam.learning.state import StateSpace, features
from herdteam.learning.teammap import StepBoard
from herdteam.learning.transfer import merge_count_weighted
from herdteam.protocol.messages import ALL_DIRECTIONS
from herdteam.tactics.corral import Zone
from herdteam.tactics.herd import Herd, TeamSightings

RNG = np.random.default_rng(21)
W = CowWeights()


def _points(n: int, lo: float = 0.0, hi: float = 60.0) -> np.ndarray:
    return RNG.uniform(lo, hi, size=(n, 2))


def test_features_states_and_behaviours_match_the_reference() -> None:
    space = StateSpace(20, 10, 100)
    agent = np.round(_points(300))
    gcm = _points(300)
    target = np.round(_points(300))
    agent[:10] = gcm[:10] = np.round(gcm[:10])  # degenerate: the agent on the GCM
    got = decide.features(agent, gcm, target)
    states = decide.state_index(
        got, np.ones(300, dtype=np.int64), 20, 10, space.n_dist, space.n_angle
    )
    prev = RNG.integers(-1, 6, size=300)
    zone_b = RNG.random(300) < 0.3
    group = RNG.random(300) < 0.4
    beh = decide.behaviours(zone_b, got[:, 2], group, prev, 120.0, 10.0)
    for i in range(300):
        f = features(tuple(agent[i]), tuple(gcm[i]), tuple(target[i]))
        assert got[i].tolist() == pytest.approx([f.d_target, f.d_herd, f.angle], abs=1e-9)
        assert states[i] == space.index(f)
        before = BEHAVIOURS[prev[i]] if prev[i] >= 0 else None
        want = decompose(Zone.B if zone_b[i] else Zone.A, f.angle, bool(group[i]), before)
        assert BEHAVIOURS[beh[i]] is want


def test_group_states_are_eq4_of_the_members() -> None:
    space = StateSpace(10, 5, 70)
    for _ in range(50):
        m = int(RNG.integers(2, 5))
        gcm, target = _points(1)[0], np.round(_points(1)[0])
        members = np.round(_points(m))
        feats = decide.features(members, np.repeat(gcm[None], m, 0), np.repeat(target[None], m, 0))
        got = decide.state_index(
            feats.sum(axis=0)[None], np.array([m]), 10, 5, space.n_dist, space.n_angle
        )
        want = space.group_index([features(tuple(p), tuple(gcm), tuple(target)) for p in members])
        assert int(got[0]) == want


def test_frames_headings_and_rotational_motion_match_the_reference() -> None:
    agent = np.round(_points(200))
    gcm = _points(200)
    target = np.round(_points(200))
    radius = RNG.uniform(0, 6, 200)
    forward, inward = decide.frames(agent, gcm, target)
    rel = RNG.integers(0, 9, 200)
    world = decide.world_heading(rel, forward, inward)
    turn = decide.rotational(agent, gcm, radius, forward, inward)
    for i in range(200):
        fr = frame_for(tuple(agent[i]), tuple(gcm[i]), tuple(target[i]))
        assert forward[i].tolist() == pytest.approx(fr.forward, abs=1e-12)
        assert inward[i].tolist() == pytest.approx(fr.inward, abs=1e-12)
        assert world[i].tolist() == pytest.approx(fr.world(int(rel[i])), abs=1e-12)
        want = rotational_motion(fr, tuple(agent[i]), tuple(gcm[i]), float(radius[i]))
        assert int(turn[i]) == want


def test_greedy_picks_a_best_action_and_draws_among_ties() -> None:
    rows = np.array([[0.0, 1.0, 1.0 + 1e-12, 0.5], [2.0, 0.0, 0.0, 0.0], [0.0] * 4])
    picks = {tuple(decide.greedy(rows, np.full(3, u)).tolist()) for u in np.linspace(0, 0.99, 40)}
    # row 0: 1.0 and 1.0 + 1e-12 tie in fixed point; row 1: action 0; row 2: any of four
    assert {p[0] for p in picks} == {1, 2}
    assert {p[1] for p in picks} == {0}
    assert {p[2] for p in picks} == {0, 1, 2, 3}


def test_the_shared_store_is_eq5_after_every_step() -> None:
    """One shared table and per-agent counts give exactly what per-agent tables merged
    with Eq. 5 after every step give (the reference's coordinator)."""
    shape = (2, 5, 3)
    store = QStore(1, 4, shape, shared=True)
    tables = np.zeros((4, *shape))
    counts = np.zeros((4, *shape), dtype=np.int64)
    for _ in range(60):
        agents = np.flatnonzero(RNG.random(4) < 0.7)
        b = RNG.integers(0, 2, len(agents))
        s = RNG.integers(0, 2, len(agents))  # few states: agents share cells
        a = RNG.integers(0, 3, len(agents))
        target = RNG.normal(size=len(agents))
        store.learn(Cells(np.zeros(len(agents), np.int64), agents, b, s, a), target, 0.3, True)
        for j, i in enumerate(agents):
            old = tables[i, b[j], s[j], a[j]]
            tables[i, b[j], s[j], a[j]] = old + 0.3 * (target[j] - old)
            counts[i, b[j], s[j], a[j]] += 1
        merged = merge_count_weighted(tables, counts)
        tables[:] = merged
        np.testing.assert_allclose(store.q[0], merged, rtol=1e-12, atol=1e-12)
    assert (store.m[0] == counts).all()


def test_the_herd_detector_matches_the_team_sightings() -> None:
    for _ in range(30):
        n_cows, n_agents = 40, 6
        xy = RNG.integers(0, 40, size=(1, n_cows, 2))
        agents = RNG.integers(0, 40, size=(1, n_agents, 2))
        seen = RNG.random((1, n_agents, n_cows)) < 0.35
        able = np.ones((1, n_agents), dtype=bool)
        labels = cluster_team_cows(xy, seen.any(axis=1), 3, 40)
        chosen, member = choose_herds(seen, labels, xy, agents, able)
        team = np.flatnonzero(seen.any(axis=1)[0])
        cows = {str(c): (int(xy[0, c, 0]), int(xy[0, c, 1])) for c in team}
        sightings = TeamSightings(cows, 3)
        row = {int(c): r for r, c in enumerate(team)}
        visible = [[row[int(c)] for c in np.flatnonzero(seen[0, i])] for i in range(n_agents)]
        want = sightings.herds_of(visible, [tuple(a) for a in agents[0]])
        for i in range(n_agents):
            got = {str(c) for c in np.flatnonzero(member[i])}
            assert got == (set(want[i].ids) if want[i] is not None else set())


def test_groups_are_linked_components_led_by_the_lowest_index() -> None:
    chosen = np.array([5, 5, -1, 7, 5, 7])
    agents = np.array([[[0, 0], [6, 0], [3, 3], [40, 40], [14, 0], [44, 40]]])
    leader = groups(chosen, agents, 8)
    assert leader.tolist() == [[0, 0, 2, 3, 0, 3]]  # 0-1-4 linked through 1; 3-5


def test_the_mapper_matches_the_reference_on_random_scenes() -> None:
    width = height = 40
    for trial in range(40):
        obstacles = RNG.random((width, height)) < 0.08
        cows = np.unique(RNG.integers(5, 35, size=(12, 2)), axis=0)
        agent = tuple(int(v) for v in RNG.integers(5, 35, size=2))
        keep = (cows != agent).any(axis=1)
        cows = cows[keep]
        obstacles[cows[:, 0], cows[:, 1]] = False
        obstacles[agent] = False
        herd = Herd.of([str(i) for i in range(len(cows))], cows)
        target = (float(RNG.integers(0, 40)), float(RNG.integers(0, 40)))
        rel = int(RNG.integers(1, 9))
        fr = frame_for(agent, herd.gcm, target)
        board = CowBoard.of(W, obstacles, [tuple(c) for c in cows.tolist()], [agent])
        want = map_actions([MapRequest(rel, fr, agent, herd.gcm, herd.positions, target)], board, W)
        step = StepBoard(1, width, height, W)
        zeros = np.zeros(len(cows), np.int64)
        step.update(
            obstacles[None],
            (zeros, cows[:, 0], cows[:, 1]),
            (np.zeros(1, np.int64), np.array([agent[0]]), np.array([agent[1]])),
        )
        ideal = np.array([fr.world(rel)])
        got = map_moves(
            step, W, np.zeros(1, np.int64), np.array([agent]), np.array([herd.gcm]),
            np.array([target]), np.ones((1, len(cows)), dtype=bool), cows[None], ideal,
        )  # fmt: skip
        assert ALL_DIRECTIONS[int(got[0])] == want[0], trial


def test_herd_progress_matches_the_reference() -> None:
    """The arrays' herd progress (own-herd credit and shaping) against the reference's."""
    from herdteam.learning.config import LearningConfig
    from herdteam.learning.core import StepFacts, herd_progress
    from herdteam.learning.player import herd_progress as reference_progress
    from herdteam.learning.teamobs import TeamObservation
    from herdteam.learning.teamstate import new_team, team_settings
    from herdteam.tactics.corral import Corral

    corral = Corral(0, 30, 6, 39)
    settings = team_settings(LearningConfig(), [corral], 40, 40, 100, W)
    state = new_team(settings, 3, [np.random.default_rng(0)], cows=20)
    for trial in range(40):
        old = RNG.integers(0, 40, size=(20, 2))
        old[:5] = RNG.integers([0, 29], [8, 40], size=(5, 2))  # some next to the corral
        now = np.clip(old + RNG.integers(-1, 2, size=(20, 2)), 0, 39)
        seen = RNG.random(20) < 0.6
        state.prev_cow_xy[0] = old
        member = RNG.random((3, 20)) < 0.4
        state.pend_member[:] = member
        state.pend_target[:] = RNG.uniform(0, 40, size=(3, 2))
        obs = TeamObservation(
            step=1, pos=np.zeros((1, 3, 2), np.int64), present=np.ones((1, 3), bool),
            cow_xy=now[None], cow_seen=np.zeros((1, 3, 20), bool),
            seen=np.zeros((1, 3, 17, 17), bool), obstacles=np.zeros((1, 3, 17, 17), bool),
            enemy_xy=np.zeros((1, 0, 2), np.int64), enemy_seen=np.zeros((1, 0), bool),
            score=np.zeros(1, np.int64),
        )  # fmt: skip
        f = StepFacts(obs, np.zeros(3, np.int64), obs.pos[0], obs.present[0],
                      obs.cow_seen, seen[None], np.zeros(1), np.ones(1), np.zeros(1),
                      np.zeros((3, 3)))  # fmt: skip
        caught, gain = herd_progress(state, f, np.arange(3))
        now_out = {str(c): (int(now[c, 0]), int(now[c, 1])) for c in np.flatnonzero(seen)}
        for i in range(3):
            cows = np.flatnonzero(member[i])
            if not len(cows):
                continue
            herd = Herd.of([str(c) for c in cows], old[cows])
            want = reference_progress(herd, tuple(state.pend_target[i]), now_out, corral)
            assert caught[i] == want[0], trial
            assert gain[i] == pytest.approx(want[1], abs=1e-9), trial
