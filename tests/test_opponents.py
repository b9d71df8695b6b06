"""The rule-based opponents (herdteam/opponents): registered, legal, deterministic, robust
on degenerate worlds and from either corral, and clearly better herders than random movers
on the 2008 contest map."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from fake_massim.config import Rect, TeamConfig, WorldConfig, default_accounts
from fake_massim.core import World, simulation_rng
from fake_massim.maps import CorralPlacement, RandomMapSpec, generate_map
from fake_massim.tomlconfig import load_config
from herdteam.drivers.inprocess import play_inprocess
from herdteam.errors import ConfigError
from herdteam.opponents.registry import OPPONENTS
from herdteam.policies import OPPONENT_NAMES, POLICIES, make_policy
from herdteam.policy import TeamPolicy
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction
from herdteam.teamview import TeamView

MAP2008 = Path(__file__).resolve().parents[1] / "configs" / "map2008.toml"
NAMES = sorted(OPPONENTS)


def test_every_opponent_is_registered_and_takes_no_options() -> None:
    assert set(NAMES) == {"formation", "strombom", "brainbug", "raider", "jason", "contester"}
    assert set(OPPONENT_NAMES) == set(NAMES)  # the registry and policies.py agree
    for name in NAMES:
        assert name in POLICIES
        policy = make_policy(name)
        assert isinstance(policy, TeamPolicy)
        assert policy.name == name
        with pytest.raises(ConfigError, match="takes no options"):
            make_policy(name, {"epsilon": 0.1})


def _play(cfg: WorldConfig, policies: list[TeamPolicy], seeds: list[int]) -> list[dict]:
    return play_inprocess(cfg, policies, seeds=seeds, keep_actions=True).actions


@pytest.mark.parametrize("name", NAMES)
def test_legal_actions_and_determinism_on_the_2008_map(name: str) -> None:
    cfg = load_config(MAP2008).with_changes(steps=150, seed=3)
    team0 = [a.username for a in cfg.teams[0].accounts]
    runs = [_play(cfg, [make_policy(name), make_policy("random")], [7, 8]) for _ in range(2)]
    assert runs[0] == runs[1]
    assert len(runs[0]) == 150
    for chosen in runs[0]:
        mine = {a: d for a, d in chosen.items() if a in team0}
        assert set(mine) == set(team0)
        assert all(isinstance(d, Direction) and d in ALL_DIRECTIONS for d in mine.values())
    moved = sum(d is not Direction.SKIP for step in runs[0] for a, d in step.items() if a in team0)
    assert moved > 150 * len(team0) // 3  # it does something, not skip for ever
    # From the other corral too (the team is second, its corral the north-east one).
    other = _play(cfg, [make_policy("random"), make_policy(name)], [8, 7])
    assert other == _play(cfg, [make_policy("random"), make_policy(name)], [8, 7])


# --- degenerate worlds ------------------------------------------------------------------


def _two_teams(
    width: int,
    height: int,
    corrals: tuple[Rect, Rect],
    starts: tuple[tuple[tuple[int, int], ...], tuple[tuple[int, int], ...]],
    cows: tuple[tuple[int, int], ...] = (),
    obstacles: tuple[tuple[int, int], ...] = (),
    steps: int = 60,
    **extra: object,
) -> WorldConfig:
    teams = tuple(
        TeamConfig(name, default_accounts(name, len(s)), s)
        for name, s in zip(("a", "b"), starts, strict=True)
    )
    return WorldConfig(
        width=width,
        height=height,
        obstacles=obstacles,
        corrals=corrals,
        teams=teams,
        cows=cows,
        steps=steps,
        **extra,  # type: ignore[arg-type]
    )


def _generated(seed: int, placement: CorralPlacement) -> WorldConfig:
    spec = RandomMapSpec(40, 40, 25, 60, (6, 6), 8, 8, placement)
    gen = generate_map(spec, np.random.default_rng(seed))
    starts = (gen.starts[0], gen.starts[1])
    return _two_teams(40, 40, gen.corrals, starts, gen.cows, gen.obstacles, 120, seed=seed)


DEGENERATE: dict[str, Callable[[], WorldConfig]] = {
    "no cows": lambda: load_config(MAP2008).with_changes(steps=60, cows=()),
    "one agent each": lambda: _two_teams(
        20,
        20,
        (Rect(0, 15, 4, 19), Rect(15, 0, 19, 4)),
        (((10, 10),), ((12, 12),)),
        cows=((8, 8), (9, 9), (14, 6)),
    ),
    "a 5x5 map": lambda: _two_teams(
        5,
        5,
        (Rect(0, 4, 0, 4), Rect(4, 0, 4, 0)),
        (((1, 1), (2, 1)), ((3, 3), (2, 3))),
        cows=((2, 2),),
        obstacles=((1, 3),),
    ),
    "a 1x3 map, one team": lambda: WorldConfig(
        width=1,
        height=3,
        obstacles=(),
        corrals=(Rect(0, 0, 0, 0), Rect(0, 2, 0, 2)),
        teams=(TeamConfig("a", default_accounts("a", 1), ((0, 1),)),),
        cows=(),
        steps=20,
    ),
    "fog everywhere": lambda: load_config(MAP2008).with_changes(steps=60, p_distort=1.0),
    "no sight": lambda: load_config(MAP2008).with_changes(steps=60, line_of_sight=1),
    "random corrals": lambda: _generated(4, CorralPlacement.RANDOM),
    "opposite corners": lambda: _generated(5, CorralPlacement.OPPOSITE_CORNERS),
}


@pytest.mark.parametrize("world", sorted(DEGENERATE))
@pytest.mark.parametrize("name", NAMES)
def test_degenerate_worlds_do_not_crash(name: str, world: str) -> None:
    cfg = DEGENERATE[world]()
    policies = [make_policy(name)] + [make_policy("random")] * (len(cfg.teams) - 1)
    actions = _play(cfg, policies, list(range(len(cfg.teams))))
    team0 = {a.username for a in cfg.teams[0].accounts}
    assert len(actions) == cfg.steps
    assert all(team0 <= set(step) for step in actions)


@pytest.mark.parametrize("name", NAMES)
def test_disconnected_agents_are_left_out_and_the_rest_still_act(name: str) -> None:
    """The team core calls ``act`` with the perceptions of the connected agents only."""
    cfg = load_config(MAP2008).with_changes(steps=200, seed=2)
    world = World(cfg, simulation_rng(cfg))
    members = [(a.username, a.index) for a in world.agents if a.team == 0]
    policy = make_policy(name)
    sim = world.sim_start_for(members[0][1])
    view = TeamView(sim)
    policy.start(sim, [n for n, _ in members], np.random.default_rng(1))

    def present(step: int) -> list[tuple[str, int]]:
        if step < 40:
            return members
        if step < 120:
            return members[::2]  # half the team gone
        if step < 160:
            return members[-1:]  # one left
        return []  # nobody (no call with an empty step would happen; still fine)

    for step in range(cfg.steps):
        here = present(step)
        perceptions = {n: world.perception(i) for n, i in here}
        if perceptions:
            view.update(perceptions)
        chosen = policy.act(view, perceptions)
        assert set(chosen) == set(perceptions)
        world.step({i: chosen[n] for n, i in here})


# --- herding ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def random_cows() -> dict[str, float]:
    """Mean cows random movers herd against random movers, per corral (seeds 1, 2)."""
    return {side: _mean_cows("random", side) for side in ("SW", "NE")}


def _mean_cows(name: str, side: str) -> float:
    got = []
    for seed in (1, 2):
        cfg = load_config(MAP2008).with_changes(steps=700, seed=seed)
        teams = [make_policy(name), make_policy("random")]
        if side == "NE":
            teams.reverse()
        result = play_inprocess(cfg, teams, seeds=[seed, seed], keep_actions=True)
        scores = result.scores[-1]
        got.append(scores[0] if side == "SW" else scores[1])
    return sum(got) / len(got)


#: Measured (the league's games of seeds 1-2, docs/opponents.md), mean cows per corral:
#: south-west formation 25, strombom 25.5, brainbug 28.5, raider 22.5; north-east 32.5,
#: 25, 28, 25; random movers 0 and 9. The bar is well below: at least 12 cows, and 8 more
#: than random movers from the same corral.
MIN_COWS = 12.0
MARGIN = 8.0


@pytest.mark.slow
@pytest.mark.parametrize("side", ["SW", "NE"])
@pytest.mark.parametrize("name", NAMES)
def test_herds_clearly_more_than_random_movers(
    name: str, side: str, random_cows: dict[str, float]
) -> None:
    got = _mean_cows(name, side)
    assert got >= MIN_COWS, (name, side, got)
    assert got >= random_cows[side] + MARGIN, (name, side, got, random_cows[side])


def test_match_takes_opponents_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    """``--policy`` / ``--opponent`` reach the registry (a short match over loopback)."""
    import json

    from herdteam.cli import main

    argv = ["match", "--steps", "15", "--json", "--no-record"]
    assert main([*argv, "--policy", "formation", "--opponent", "raider"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["steps"] == 15 and len(out["score"]) == 2
    assert main([*argv, "--policy", "formation", "--opponent", "nobody"]) == 1
    err = capsys.readouterr().err
    assert "unknown policy 'nobody'" in err and "strombom" in err  # the registry's names


@pytest.mark.parametrize("name", NAMES)
def test_the_policy_check_passes_over_longer_games(name: str) -> None:
    """``check_policy`` (legal actions, determinism, several simulations with one policy
    object, slow decisions answered by the core) over 120 steps, long enough for herds to
    be worked and the corral field to be refreshed."""
    from herdteam.testing import check_policy

    done = check_policy(name, steps=120, simulations=2)
    assert done.policy == name and done.actions >= 2 * 2 * 120 * 6
