"""Environment rules, config files and validation, trial loop, determinism."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from herdteam.errors import ConfigError
from herdteam.experiments.goalsearch.config import EnvConfig, EpisodeMode, GoalSearchConfig, Rect
from herdteam.experiments.goalsearch.configfile import load_config
from herdteam.experiments.goalsearch.env import Action, GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.methods import Method, run_method_trial
from herdteam.experiments.goalsearch.trial import run_trial

ROOT = Path(__file__).resolve().parents[1]


def exact_env(**changes: object) -> GoalSearchEnv:
    """The default layout without slips or noise."""
    return GoalSearchEnv(
        dataclasses.replace(EnvConfig(), slip_prob=0.0, noise_sigma=0.0, **changes)
    )


def rs(seed: int = 0) -> RandomStream:
    return RandomStream(np.random.default_rng(seed))


def test_a_free_move_goes_one_step_in_its_direction() -> None:
    env = exact_env()
    assert env.step(50.0, 50.0, Action.UP, rs()) == (50.0, 55.0, -1.0, False)
    assert env.step(50.0, 50.0, Action.DOWN, rs()) == (50.0, 45.0, -1.0, False)
    assert env.step(50.0, 50.0, Action.LEFT, rs()) == (45.0, 50.0, -1.0, False)
    assert env.step(50.0, 50.0, Action.RIGHT, rs()) == (55.0, 50.0, -1.0, False)


def test_outer_walls_cancel_the_move_and_charge_the_bump() -> None:
    env = exact_env(reward_bump=-0.5)
    assert env.step(1.0, 150.0, Action.LEFT, rs()) == (1.0, 150.0, -1.5, False)
    assert env.step(150.0, 298.0, Action.UP, rs()) == (150.0, 298.0, -1.5, False)


def test_obstacles_cancel_the_move() -> None:
    env = exact_env()  # obstacle [84, 100, 100, 300]
    assert env.step(80.0, 200.0, Action.RIGHT, rs())[:2] == (80.0, 200.0)
    assert env.step(80.0, 50.0, Action.RIGHT, rs())[:2] == (85.0, 50.0)  # below its end


def test_entering_the_goal_ends_with_the_goal_reward() -> None:
    env = exact_env()  # goal [140, 250, 160, 270]
    assert env.step(150.0, 246.0, Action.UP, rs()) == (150.0, 251.0, 100.0, True)


def test_slip_moves_perpendicular() -> None:
    env = GoalSearchEnv(dataclasses.replace(EnvConfig(), slip_prob=1.0, noise_sigma=0.0))
    r = rs(3)
    for _ in range(20):
        nx, ny, _, _ = env.step(50.0, 50.0, Action.UP, r)
        assert ny == 50.0 and abs(nx - 50.0) == 5.0


def test_start_positions_lie_in_the_agents_own_region() -> None:
    env = GoalSearchEnv(EnvConfig())
    r = rs(1)
    for agent, region in enumerate(EnvConfig().starts):
        for _ in range(50):
            assert region.contains(*env.start_position(agent, r))


def test_area_of_follows_the_strips() -> None:
    env = GoalSearchEnv(EnvConfig())
    assert [env.area_of(x, 10.0) for x in (5.0, 150.0, 290.0)] == [0, 1, 2]


class _Stubborn:
    """Always pushes left into the west wall: never reaches the goal."""

    def __init__(self) -> None:
        self.learned = 0

    def act(self, agent: int, x: float, y: float, epsilon: float) -> int:
        return int(Action.LEFT)

    def learn(self, *args: object) -> None:
        self.learned += 1

    def end_step(self) -> None:
        pass


@pytest.mark.parametrize("mode", list(EpisodeMode))
def test_episode_cap_and_count(mode: EpisodeMode) -> None:
    cfg = dataclasses.replace(EnvConfig(), max_steps=7, episode_mode=mode)
    env, team = GoalSearchEnv(cfg), _Stubborn()
    result = run_trial(env, team, GoalSearchConfig().learning, 4, rs())
    assert result == [[7] * 4] * 3
    assert team.learned == 3 * 4 * 7


def test_finished_agent_restarts_in_its_region() -> None:
    # goal right above R2: agent 2 (always up) finishes each episode in a few steps,
    # then starts again in R2, so every episode has the same short length
    cfg = dataclasses.replace(
        EnvConfig(),
        slip_prob=0.0,
        noise_sigma=0.0,
        goal=Rect(140.0, 40.0, 160.0, 60.0),
        episode_mode=EpisodeMode.RESTART,
        max_steps=30,
    )

    class Up(_Stubborn):
        def act(self, agent: int, x: float, y: float, epsilon: float) -> int:
            return int(Action.UP)

    result = run_trial(GoalSearchEnv(cfg), Up(), GoalSearchConfig().learning, 5, rs())
    assert all(2 <= s <= 4 for s in result[1])  # ceil((40 - y) / 5), y in [20, 30]
    assert result[0] == [30] * 5  # agent 1 (up into the top wall) hits the cap


def test_config_files_equal_the_defaults() -> None:
    cfg = load_config(ROOT / "configs/goalsearch-fig15.toml", ROOT / "configs/goalsearch-ref2.toml")
    assert cfg == GoalSearchConfig()


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[env]\nstepp = 3.0\n", "unknown key"),
        ("[nope]\n", "unknown section"),
        ("[env]\nepisode_mode = 'later'\n", "must be one of"),
        ("[env]\nobstacles = [[10, 10, 12, 200]]\n", "thinner"),
        ("[env]\ngoal = [95, 150, 105, 160]\n", "goal"),
        ("[env]\nareas = [[0, 0, 100, 300]]\n", "cover"),
        ("[learning]\nalpha = 0\n", "alpha"),
        ("[ref2]\nreplay_steps = 1.5\n", "integer"),
    ],
)
def test_bad_configs_are_config_errors(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=words):
        load_config(path)


def _tiny() -> GoalSearchConfig:
    # one area and three starts below a near goal: the agents share a table (so sharing
    # changes what they do) and episode lengths vary with the seed for every method
    cfg = GoalSearchConfig()
    env = dataclasses.replace(
        cfg.env,
        max_steps=150,
        goal=Rect(140.0, 60.0, 160.0, 80.0),
        areas=(Rect(0.0, 0.0, 300.0, 300.0),),
        starts=(
            Rect(120.0, 20.0, 130.0, 30.0),
            Rect(145.0, 20.0, 155.0, 30.0),
            Rect(170.0, 20.0, 180.0, 30.0),
        ),
    )
    return dataclasses.replace(cfg, env=env)


@pytest.mark.parametrize("method", list(Method))
def test_a_trial_is_a_pure_function_of_its_seed(method: Method) -> None:
    a = run_method_trial(method, _tiny(), 3, base_seed=5, trial=1)
    b = run_method_trial(method, _tiny(), 3, base_seed=5, trial=1)
    c = run_method_trial(method, _tiny(), 3, base_seed=5, trial=2)
    assert a == b
    assert a != c
    assert all(len(row) == 3 and all(1 <= s <= 150 for s in row) for row in a)
