"""The PettingZoo environment (herdteam.env): PettingZoo's own API and seed tests, what the
observations show, rewards under both scoring profiles, sides, the end, seeding, bad input."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pettingzoo", reason="the optional extra 'rl' (pettingzoo) is not installed")
from gymnasium.utils import seeding
from pettingzoo.test import parallel_api_test, parallel_seed_test

from fake_massim.config import ScoringProfile, WorldConfig
from fake_massim.configs import load_any_config
from herdteam.drivers.inprocess import InProcessGame
from herdteam.env import ACTIONS, CHANNELS, EnvError, HerdingEnv, parallel_env
from herdteam.errors import ConfigError
from herdteam.policies import make_policy
from herdteam.protocol.messages import Direction
from tests.massim_client import small_config


def _play(env: HerdingEnv, seed: int, rng_seed: int = 0) -> list[Any]:
    """One episode with random actions; everything it returned, step by step."""
    rng = np.random.default_rng(rng_seed)
    obs, infos = env.reset(seed=seed)
    trace: list[Any] = [obs, infos]
    while env.agents:
        actions = {a: int(rng.integers(0, 9)) for a in env.agents}
        trace.append(env.step(actions))
    return trace


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return bool(a == b)


@pytest.mark.parametrize(
    ("opponent", "side"), [(None, 0), ("random", 0), ("random", 1), ("baseline", 1)]
)
def test_pettingzoo_parallel_api_test(opponent: str | None, side: int) -> None:
    env = parallel_env("map2008", opponent=opponent, side=side, steps=25)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # PettingZoo reports soft failures as warnings
        parallel_api_test(env, num_cycles=40)
    assert env.agents == []  # the episode ran to its end inside the test


@pytest.mark.parametrize("opponent", [None, "baseline"])
def test_pettingzoo_parallel_seed_test(opponent: str | None) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_seed_test(lambda: parallel_env(opponent=opponent, steps=30), num_cycles=30)


def test_spaces_and_observations_fit_them() -> None:
    env = parallel_env("map2008", steps=5)
    obs, _ = env.reset(seed=1)
    assert env.possible_agents == [f"participant{i}" for i in range(1, 7)]
    for a in env.agents:
        space = env.observation_space(a)
        assert space.contains(obs[a])
        assert obs[a]["view"].shape == (len(CHANNELS), 17, 17)
        assert env.action_space(a).n == 9
    assert ACTIONS[0] is Direction.SKIP and len(set(ACTIONS)) == 9
    one, two = env.possible_agents[:2]
    assert env.action_space(one) is env.action_space(one)  # the same object: seedable
    assert env.action_space(one) is not env.action_space(two)  # each agent's own stream


def _expected_view(world: Any, i: int, radius: int) -> np.ndarray:
    """The view built cell by cell from the perception (the slow, obvious way)."""
    p = world.perception(i)
    side = 2 * radius + 1
    view = np.zeros((len(CHANNELS), side, side), dtype=np.uint8)
    view[0] = 1  # off the grid unless listed
    for x, y, c in zip(p.xs.tolist(), p.ys.tolist(), p.contents.tolist(), strict=True):
        lx, ly = x - p.posx + radius, y - p.posy + radius
        for k, (_, bit) in enumerate(CHANNELS):
            view[k, lx, ly] = 1 if c & bit else 0
    return view


@pytest.mark.parametrize("config", ["map2008", "small-foggy"])
def test_the_view_is_the_perception_cell_by_cell(config: str) -> None:
    if config == "small-foggy":  # agents at the border, fog: unknown cells
        cfg: WorldConfig | str = small_config(steps=40, team_size=3, p_distort=0.3, seed=2)
    else:
        cfg = config
    env = parallel_env(cfg, opponent="random")
    obs, _ = env.reset(seed=4)
    world = env._game.world  # type: ignore[union-attr]
    radius = env.config.line_of_sight // 2
    rng = np.random.default_rng(0)
    seen_unknown = seen_edge = False
    while env.agents:
        for a in env.agents:
            i = env._index[a]
            want = _expected_view(world, i, radius)
            assert np.array_equal(obs[a]["view"], want), (world.step_index, a)
            x, y = world.agent_positions[i]
            assert obs[a]["position"].tolist() == [x, y]
            seen_unknown |= bool(want[6].any())
            seen_edge |= len(world.perception(i).contents) < (2 * radius + 1) ** 2
        obs, *_ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
    if config == "small-foggy":
        assert seen_unknown and seen_edge  # both paths of the encoder were checked


def test_channels_show_what_they_say() -> None:
    base = small_config(steps=3, team_size=2, seed=1)
    red, blue = base.teams
    config = base.with_changes(  # everyone starts inside its own corral
        teams=(
            dataclasses.replace(red, starts=((2, 16), (3, 17))),
            dataclasses.replace(blue, starts=((16, 2), (17, 3))),
        ),
        cows=((4, 12), (9, 9)),
    )
    env = parallel_env(config, opponent="random")
    obs, _ = env.reset(seed=0)
    view, (x, y) = obs["red1"]["view"], obs["red1"]["position"]
    r = env.config.line_of_sight // 2
    assert (x, y) == (2, 16) and view[2, r, r] == 1  # itself: an ally, in the middle
    assert view[2, r + 1, r + 1] == 1 and int(view[2].sum()) == 2  # and red2
    cows = {(lx, ly) for lx, ly in zip(*np.nonzero(view[1]), strict=True)}
    assert cows == {(4 - x + r, 12 - y + r), (9 - x + r, 9 - y + r)}  # both cows are in sight
    own = np.zeros_like(view[4])
    blocked = np.zeros_like(view[0])
    for lx in range(2 * r + 1):
        for ly in range(2 * r + 1):
            cx, cy = x - r + lx, y - r + ly
            own[lx, ly] = (cx, cy) in config.corrals[0]
            blocked[lx, ly] = not (0 <= cx < 20 and 0 <= cy < 20)
            blocked[lx, ly] |= (cx, cy) in config.obstacles
    assert np.array_equal(view[4], own) and not view[5].any() and not view[3].any()
    assert np.array_equal(view[0], blocked)  # the border and the two obstacles
    blue_view = obs["blue1"]["view"] if "blue1" in obs else None
    assert blue_view is None  # the other side is no agent of the env


def _scoring_world(scoring: ScoringProfile) -> WorldConfig:
    # two cows deep inside the first corral (x 0-4, y 15-19): they count in the first step
    return small_config(steps=12, team_size=2, seed=5).with_changes(
        cows=((2, 17), (1, 18), (8, 8)), scoring=scoring
    )


@pytest.mark.parametrize("scoring", list(ScoringProfile))
@pytest.mark.parametrize("side", [0, 1])
def test_reward_is_our_score_change(scoring: ScoringProfile, side: int) -> None:
    env = parallel_env(_scoring_world(scoring), opponent="random", side=side)
    trace = _play(env, seed=3)
    steps = trace[2:]
    rewards = [next(iter(r.values())) for _, r, _, _, _ in steps]
    for _, r, *_ in steps:
        assert len(set(r.values())) == 1  # the team's reward, the same for every agent
    infos = steps[-1][4]
    world = env._game.world  # type: ignore[union-attr]
    ours = 0 if side == 0 else 1
    first = 2.0 if side == 0 else 0.0  # the cows stand in the first corral
    assert rewards[0] == first
    assert sum(rewards) == world.scores[ours] == infos[env.possible_agents[0]]["score"]
    if scoring is ScoringProfile.PROTOCOL2008:
        assert sum(rewards) == world.removed_total[ours]  # cows removed into our corral
        assert min(rewards) >= 0
    else:
        corral = env.config.corrals[ours]
        inside = sum(
            (x, y) in corral for (x, y), alive in zip(
                world.cow_positions.tolist(), world.cows_alive.tolist(), strict=True
            ) if alive
        )
        assert sum(rewards) == inside  # cows standing in our corral at the end


def test_scoring_option_overrides_the_config() -> None:
    env = parallel_env(_scoring_world(ScoringProfile.MASSIM2011), scoring="protocol2008")
    assert env.config.scoring is ScoringProfile.PROTOCOL2008


def test_the_end_truncates_every_agent_and_empties_agents() -> None:
    env = parallel_env("map2008", steps=7)
    env.reset(seed=0)
    for k in range(7):
        assert len(env.agents) == 6
        _, _, term, trunc, infos = env.step({})  # no actions: everyone skips
        assert set(trunc) == set(term) == set(env.possible_agents)
        assert all(trunc.values()) == (k == 6) and not any(term.values())
    assert env.agents == [] and infos["participant1"]["step"] == 7
    with pytest.raises(EnvError, match="call reset"):
        env.step({})


def test_sides_change_team_and_corral() -> None:
    map2008 = load_any_config("map2008")
    for opponent in ("random", None):
        env = parallel_env("map2008", side=1, opponent=opponent, steps=2)
        obs, _ = env.reset(seed=0)
        assert env.possible_agents == [f"botagent{i}" for i in range(1, 7)], opponent
        start = obs["botagent1"]["position"].tolist()
        assert tuple(start) == tuple(map2008.teams[1].starts[0])
        assert env.config.corrals[env._ours] == map2008.corrals[1]  # the north-east corral
        _, rewards, *_ = env.step({})
        assert set(rewards) == set(env.possible_agents)
    assert len(env.config.teams) == 1  # no other side: its agents are not on the map
    assert env.config.corrals == (map2008.corrals[1], map2008.corrals[0])  # the other stays
    env = parallel_env("map2008", side=0, opponent=None)
    assert env.config.corrals == map2008.corrals and env.possible_agents[0] == "participant1"


def test_seeding_is_gymnasiums() -> None:
    a = _play(parallel_env("map2008", opponent="baseline", steps=20), seed=11)
    b = _play(parallel_env("map2008", opponent="baseline", steps=20), seed=11)
    c = _play(parallel_env("map2008", opponent="baseline", steps=20), seed=12)
    assert _same(a, b) and not _same(a, c)
    # reset() without a seed continues the generator: episodes differ, yet repeat
    env1, env2 = parallel_env(steps=10), parallel_env(steps=10)
    one = [_play(env1, seed=5), _play(env1, seed=None)]  # type: ignore[arg-type]
    two = [_play(env2, seed=5), _play(env2, seed=None)]  # type: ignore[arg-type]
    assert _same(one, two) and not _same(one[0], one[1])


def test_the_opponent_plays_through_the_in_process_driver() -> None:
    """An env episode where our agents skip is the in-process game of a skipping team
    against the same opponent, with the seeds the env drew (the same machinery)."""
    env = parallel_env("map2008", opponent="baseline", side=1, steps=30)
    env.reset(seed=8)
    world = env._game.world  # type: ignore[union-attr]
    trace = []
    while env.agents:
        env.step({})
        trace.append((world.agent_positions.tolist(), world.scores))
    world_seed, team_seed = seeding.np_random(8)[0].integers(0, 2**31 - 1, 2).tolist()
    config = env.config.with_changes(seed=world_seed)
    game = InProcessGame(config, [make_policy("baseline"), None], seeds=[team_seed, team_seed])
    replayed = []
    while not game.finished:
        game.step()
        replayed.append((game.world.agent_positions.tolist(), game.world.scores))
    assert replayed == trace
    moved = {tuple(map(tuple, pos[:6])) for pos, _ in trace}
    assert len(moved) > 10  # the baseline team walked


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"side": 2}, ConfigError, "side: 0 or 1"),
        ({"opponent": "nope"}, ConfigError, "not a registered policy"),
        ({"opponent": "nope.module:Thing"}, ConfigError, "no module named 'nope'"),
        ({"opponent": 5}, ConfigError, "a policy name or a TeamPolicy"),
        ({"opponent": None, "opponent_options": {"x": 1}}, ConfigError, "without an opponent"),
        ({"steps": 0}, ConfigError, "steps: a positive number"),
        ({"scoring": "fifa"}, ConfigError, "scoring: 'fifa' is not one of"),
        ({"config": "one-team"}, ConfigError, "the config has one team"),
    ],
)
def test_bad_options_are_one_line_errors(
    kwargs: dict[str, Any], error: type[Exception], message: str
) -> None:
    config: Any = kwargs.pop("config", "map2008")
    if config == "one-team":
        config = small_config(teams=1)
    with pytest.raises(error, match=message) as info:
        parallel_env(config, **kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("action", [9, -1, 2.5, "north", None])
def test_a_bad_action_is_a_one_line_error(action: Any) -> None:
    env = parallel_env("map2008", steps=3)
    env.reset(seed=0)
    with pytest.raises(EnvError, match=r"not in Discrete\(9\)"):
        env.step({"participant1": action})
    with pytest.raises(EnvError, match="not playing"):
        env.step({"bot1": 0})
    with pytest.raises(EnvError, match="no agent 'bot1'"):
        env.action_space("bot1")
    env.step({"participant1": np.int64(3)})  # numpy integers, as spaces sample them
