"""Baseline [2]: clustering (Algorithm 2), fusing, sharing and replay on small cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from herdteam.experiments.goalsearch.config import EnvConfig, QLearningConfig, Ref2Config
from herdteam.experiments.goalsearch.env import Action, GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.ref2 import Ref2Team
from herdteam.experiments.goalsearch.ref2_model import (
    Cluster,
    ModelScale,
    fuse_cell,
    learn_transition,
    merge_into,
)

MS = ModelScale(step=4.0, reward_scale=1.0, threshold=0.3)


def test_first_observation_founds_a_cluster() -> None:
    cells: dict[int, list[Cluster]] = {}
    learn_transition(cells, 7, 4.0, 0.0, -1.0, False, MS)
    (c,) = cells[7]
    assert (c.n, c.mean, c.var, c.n_terminal) == (1.0, [4.0, 0.0, -1.0], [0.0] * 3, 0.0)


def test_close_observations_update_mean_and_variance() -> None:
    cells: dict[int, list[Cluster]] = {}
    for dx in (4.0, 4.4, 3.6, 4.4):  # within 0.3 * 4 = 1.2 units of the centre
        learn_transition(cells, 0, dx, 0.0, -1.0, False, MS)
    (c,) = cells[0]
    assert c.n == 4.0
    assert c.mean[0] == pytest.approx(4.1)
    assert c.var[0] == pytest.approx(np.var([4.0, 4.4, 3.6, 4.4]))  # population variance
    assert c.var[2] == pytest.approx(0.0)


def test_far_observations_found_new_clusters() -> None:
    cells: dict[int, list[Cluster]] = {}
    learn_transition(cells, 0, 4.0, 0.0, -1.0, False, MS)  # forward
    learn_transition(cells, 0, 0.0, 4.0, -1.0, False, MS)  # slip
    learn_transition(cells, 0, 0.0, 0.0, -1.0, False, MS)  # bump
    learn_transition(cells, 0, 4.0, 0.0, 100.0, True, MS)  # into the goal: reward differs
    learn_transition(cells, 0, 0.1, 3.9, -1.0, False, MS)  # another slip
    assert [c.n for c in cells[0]] == [1.0, 2.0, 1.0, 1.0]
    assert [c.n_terminal for c in cells[0]] == [0.0, 0.0, 0.0, 1.0]


def test_merge_into_is_count_weighted_with_parallel_axis_variance() -> None:
    a = Cluster(3.0, [4.0, 0.0, -1.0], [0.1, 0.0, 0.0], 0.0)
    b = Cluster(1.0, [3.6, 0.0, -1.0], [0.2, 0.0, 0.0], 0.0)
    merge_into(a, b)
    assert a.n == 4.0
    assert a.mean[0] == pytest.approx((3 * 4.0 + 3.6) / 4)  # 3.9
    # [3 (0.1 + 0.1^2) + 1 (0.2 + 0.3^2)] / 4 = (0.33 + 0.29) / 4
    assert a.var[0] == pytest.approx(0.62 / 4)


def test_fuse_cell_merges_close_and_appends_far_clusters() -> None:
    own = [Cluster(2.0, [4.0, 0.0, -1.0], [0.0] * 3, 0.0)]
    got = [
        Cluster(2.0, [4.2, 0.0, -1.0], [0.0] * 3, 0.0),  # 0.05 away: merged
        Cluster(1.0, [0.0, -4.0, -1.0], [0.0] * 3, 0.0),  # a slip outcome: appended
    ]
    fuse_cell(own, got, MS, weight=0.5)
    assert len(own) == 2
    assert own[0].n == 3.0 and own[0].mean[0] == pytest.approx((2 * 4.0 + 1 * 4.2) / 3)
    assert own[1].n == 0.5 and own[1].mean == [0.0, -4.0, -1.0]
    assert got[1].n == 1.0  # the sender's clusters are not modified


def make_team(**ref2: object) -> Ref2Team:
    env = GoalSearchEnv(dataclasses.replace(EnvConfig(), slip_prob=0.0, noise_sigma=0.0))
    cfg = dataclasses.replace(Ref2Config(), **ref2)
    return Ref2Team(env, QLearningConfig(), cfg, RandomStream(np.random.default_rng(0)))


def test_sharing_fuses_a_teammates_pair_once() -> None:
    t = make_team(replay_steps=0)
    up = int(Action.UP)
    t.learn(1, 55.0, 55.0, up, -1.0, 55.0, 59.0, False)  # agent 2 knows (cell, up)
    key = t.cell(55.0, 55.0) * 4 + up
    assert t.request(0, key)
    assert t.models[0][key][0].n == 1.0
    assert t.models[0][key] is not t.models[1][key]
    t.models[0][key][0].n = 0.0  # even if still weak, the same teammate pair is not refused
    assert not t.request(0, key)
    assert not t.request(2, 999)  # nobody knows this pair


def test_entering_a_cell_requests_its_pairs() -> None:
    t = make_team(replay_steps=0)
    t.learn(1, 55.0, 55.0, int(Action.LEFT), -1.0, 51.0, 55.0, False)
    t.act(0, 52.0, 58.0, 0.0)  # same 10 x 10 cell
    assert t.cell(52.0, 58.0) * 4 + int(Action.LEFT) in t.models[0]
    assert t.shared_pairs == 1


def test_replay_propagates_the_goal_value_through_the_model() -> None:
    t = make_team(replay_steps=50, rollout_depth=5, replay_epsilon=0.0, share=False)
    up = int(Action.UP)
    # one real step into the goal from the cell below it, then a step in the cell below
    t.learn(0, 150.0, 247.0, up, 100.0, 150.0, 251.0, True)
    goal_row = t.q[0][t.cell(150.0, 247.0)]
    # the real update alone gives 0.5 * 100 = 50; replay adds virtual updates towards 100
    assert goal_row[up] > 90.0
    t.learn(0, 150.0, 237.0, up, -1.0, 150.0, 241.0, False)
    below = t.q[0][t.cell(150.0, 237.0)][up]
    assert below > 0.0  # the goal value reached the cell below through virtual steps
