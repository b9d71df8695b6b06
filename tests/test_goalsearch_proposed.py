"""The proposed method: polar state, per-area tables, the Eq. 5 area merge."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from herdteam.experiments.goalsearch.config import (
    EnvConfig,
    GoalSearchConfig,
    ProposedConfig,
    QLearningConfig,
)
from herdteam.experiments.goalsearch.env import Action, GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.methods import Method, make_team
from herdteam.experiments.goalsearch.proposed import AreaQTeam, PolarState, initial_rows
from herdteam.experiments.goalsearch.trial import run_trial

GOAL = (150.0, 260.0)  # centre of the default goal region


def team(share: bool = True, full_merge: bool = False, seed: int = 0) -> AreaQTeam:
    env = GoalSearchEnv(EnvConfig())
    rs = RandomStream(np.random.default_rng(seed))
    pc = ProposedConfig().faithful()  # one-step Q-learning, flat initial values
    return AreaQTeam(env, QLearningConfig(), pc, rs, share, full_merge)


@pytest.mark.parametrize(
    ("pos", "bins"),
    [
        ((150.0, 200.0), (3, 9)),  # 60 below the goal: goal is at 90 degrees
        ((100.0, 260.0), (2, 0)),  # 50 left: 0 degrees
        ((170.0, 270.0), (1, 20)),  # up-right: goal at 180 + 26.6 degrees, distance 22.4
        ((150.0, 300.0), (2, 27)),  # 40 above: 270 degrees
        ((190.0, 259.999), (2, 17)),  # goal to the left, a hair above: 179.999 degrees
        ((190.0, 260.001), (2, 18)),  # a hair below: 180.001 degrees
        ((110.0, 260.001), (2, 35)),  # goal to the right, a hair below: 359.999, last bin
    ],
)
def test_polar_state_bins(pos: tuple[float, float], bins: tuple[int, int]) -> None:
    ps = PolarState(GOAL, 300.0, ProposedConfig(d=20.0, a=10.0))
    assert ps.bins(*pos) == bins


def test_polar_state_space_size() -> None:
    ps = PolarState(GOAL, 300.0, ProposedConfig(d=20.0, a=10.0))
    assert (ps.n_dist, ps.n_angle, ps.n_states) == (22, 36, 792)
    assert ps.index(300.0, 0.0) < ps.n_states


def test_learning_fills_the_table_of_the_agents_area() -> None:
    t = team(share=False)
    s = t.state.index(50.0, 50.0)  # area 1 (index 0)
    t.learn(0, 50.0, 50.0, int(Action.UP), -1.0, 50.0, 54.0, False)
    assert t.m[0][0][s][Action.UP] == 1
    assert t.q[0][0][s][Action.UP] == pytest.approx(-0.5)  # alpha 0.5 * (-1 + 0.99 * 0)
    assert all(sum(map(sum, t.m[0][k])) == 0 for k in (1, 2))
    assert sum(map(sum, t.m[1][0])) == 0  # other agents untouched


def test_next_value_comes_from_the_next_areas_table() -> None:
    t = team(share=False)
    s2 = t.state.index(101.0, 50.0)
    t.q[0][1][s2] = [10.0, 0.0, 0.0, 0.0]  # area 2 knows something
    s = t.state.index(99.0, 50.0)
    t.learn(0, 99.0, 50.0, int(Action.RIGHT), -1.0, 101.0, 50.0, False)
    assert t.q[0][0][s][Action.RIGHT] == pytest.approx(0.5 * (-1.0 + 0.99 * 10.0))


def test_area_merge_by_hand() -> None:
    t = team()
    s = t.state.index(150.0, 100.0)  # area 2
    up = int(Action.UP)
    # agent 1 has seen the pair 3 times before, agent 3 once; all tables agree on -2
    for j in range(3):
        t.q[j][1][s][up] = -2.0
    t.m[0][1][s][up], t.m[2][1][s][up] = 3, 1
    t.learn(0, 150.0, 100.0, up, -1.0, 150.0, 104.0, False)  # agent 1: -2 + .5(-1+0+2) = -1.5
    t.learn(1, 150.0, 100.0, up, -1.0, 150.0, 104.0, False)  # agent 2: -1.5 too, first visit
    t.end_step()
    # Eq. 5: (-1.5 * 4 + -1.5 * 1 + -2 * 1) / (4 + 1 + 1) = -9.5 / 6
    for j in range(3):
        assert t.q[j][1][s][up] == pytest.approx(-9.5 / 6)
    assert [t.m[j][1][s][up] for j in range(3)] == [4, 1, 1]  # counts stay per agent


@pytest.mark.slow
@pytest.mark.parametrize("faithful", [True, False])
def test_incremental_merge_equals_full_eq5_every_step(faithful: bool) -> None:
    cfg = GoalSearchConfig()  # default: with traces, so several entries change per step
    pc = cfg.proposed.faithful() if faithful else cfg.proposed
    env = GoalSearchEnv(dataclasses.replace(cfg.env, max_steps=150))
    results = []
    teams = []
    for full in (False, True):
        rs = RandomStream(np.random.default_rng(11))
        t = AreaQTeam(env, cfg.learning, pc, rs, share=True, full_merge=full)
        results.append(run_trial(env, t, cfg.learning, 3, rs))
        teams.append(t)
    assert results[0] == results[1]
    for area in range(env.n_areas):
        np.testing.assert_array_equal(teams[0].table_stack(area), teams[1].table_stack(area))
        stack = teams[0].table_stack(area)
        assert (stack == stack[0]).all()  # after each merge all agents hold the same table
    assert teams[0].count_stack(1).sum() > 0


def test_without_sharing_tables_stay_private() -> None:
    cfg = GoalSearchConfig()
    env = GoalSearchEnv(dataclasses.replace(cfg.env, max_steps=100))
    rs = RandomStream(np.random.default_rng(2))
    t = AreaQTeam(env, cfg.learning, cfg.proposed, rs, share=False)
    run_trial(env, t, cfg.learning, 2, rs)
    stack = t.table_stack(0)
    assert not (stack == stack[0]).all()


def test_heading_prior_prefers_the_action_towards_the_goal() -> None:
    pc = ProposedConfig(d=20.0, a=10.0, goal_bias=2.0, trace_lambda=0.0)
    ps = PolarState(GOAL, 300.0, pc)
    rows = initial_rows(ps, -1.0, pc.goal_bias)
    below = rows[ps.index(150.0, 200.0)]  # goal straight up (angle bin 90-100 degrees)
    assert max(range(4), key=below.__getitem__) == Action.UP
    assert below[Action.UP] == pytest.approx(-1.0 + 2.0 * math.cos(math.radians(5.0)))
    assert below[Action.DOWN] == pytest.approx(-1.0 - 2.0 * math.cos(math.radians(5.0)))
    flat = initial_rows(ps, -1.0, 0.0)
    assert all(v == -1.0 for row in flat for v in row)


def test_traces_carry_the_goal_reward_back_along_the_path() -> None:
    env = GoalSearchEnv(EnvConfig())
    rs = RandomStream(np.random.default_rng(0))
    pc = ProposedConfig(d=20.0, a=10.0, goal_bias=0.0, trace_lambda=0.9)
    t = AreaQTeam(env, QLearningConfig(), pc, rs, share=False)
    up = int(Action.UP)
    ys = [200.0, 220.0, 240.0]  # three states below the goal, then the goal
    for k, y in enumerate(ys):
        done = k == len(ys) - 1
        t.learn(0, 150.0, y, up, 100.0 if done else -1.0, 150.0, y + 20.0, done)
    first = t.q[0][1][t.state.index(150.0, 200.0)][up]
    assert first > 0.0  # one-step Q-learning would leave it at -0.5
    t1 = team(share=False)
    for k, y in enumerate(ys):
        done = k == len(ys) - 1
        t1.learn(0, 150.0, y, up, 100.0 if done else -1.0, 150.0, y + 20.0, done)
    assert t1.q[0][1][t1.state.index(150.0, 200.0)][up] == pytest.approx(-0.5)


def test_a_new_episode_or_an_exploratory_action_cuts_the_traces() -> None:
    env = GoalSearchEnv(EnvConfig())
    rs = RandomStream(np.random.default_rng(0))
    pc = ProposedConfig(d=20.0, a=10.0, goal_bias=0.0, trace_lambda=0.9)
    t = AreaQTeam(env, QLearningConfig(), pc, rs, share=False)
    up = int(Action.UP)
    t.learn(0, 150.0, 200.0, up, -1.0, 150.0, 220.0, False)
    assert len(t._traces[0]) == 1
    t.learn(0, 150.0, 20.0, up, -1.0, 150.0, 40.0, False)  # not where the agent was
    assert len(t._traces[0]) == 1  # the old trace was dropped
    t.q[0][1][t.state.index(150.0, 40.0)][up] = 5.0  # so DOWN is exploratory there
    t.learn(0, 150.0, 40.0, int(Action.DOWN), -1.0, 150.0, 35.0, False)
    assert len(t._traces[0]) == 1


def test_faithful_method_turns_every_option_off() -> None:
    cfg = GoalSearchConfig()
    assert cfg.proposed.goal_bias > 0 and cfg.proposed.trace_lambda > 0
    env = GoalSearchEnv(cfg.env)
    rs = RandomStream(np.random.default_rng(0))
    t = make_team(Method.PROPOSED_FAITHFUL, env, cfg, rs)
    assert isinstance(t, AreaQTeam)
    assert t.lam == 0.0
    assert all(v == cfg.learning.q_init for row in t.q[0][0] for v in row)
    assert cfg.proposed.faithful().d == cfg.proposed.d


def test_trace_episodes_limits_the_traces_to_the_first_episodes() -> None:
    env = GoalSearchEnv(EnvConfig())
    rs = RandomStream(np.random.default_rng(0))
    pc = ProposedConfig(d=20.0, a=10.0, goal_bias=0.0, trace_lambda=0.9, trace_episodes=1)
    t = AreaQTeam(env, QLearningConfig(), pc, rs, share=False)
    up = int(Action.UP)
    t.learn(0, 150.0, 200.0, up, -1.0, 150.0, 220.0, False)  # episode 1: traced
    assert len(t._traces[0]) == 1
    t._traces[0].clear()
    t.learn(0, 150.0, 20.0, up, -1.0, 150.0, 40.0, False)  # a new start: episode 2
    t.learn(0, 150.0, 40.0, up, -1.0, 150.0, 60.0, False)
    assert t._traces[0] == {}  # one-step Q-learning from now on
