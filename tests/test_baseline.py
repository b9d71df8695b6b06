"""The rule-based baseline: its geometry by hand, and that it herds (small world, 2008 map)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from herdteam.baseline import (
    STANDOFF,
    BaselinePolicy,
    descend,
    detour,
    formation_slots,
    multi_source_field,
)
from herdteam.policy import RandomPolicy, TeamPolicy

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def test_formation_slots_are_behind_the_herd() -> None:
    cows = np.array([(10, 10), (11, 10), (10, 11), (11, 11)], dtype=np.int64)
    gcm = (10.5, 10.5)
    (one,) = formation_slots(cows, gcm, (0.0, 10.5), 1)
    # Goal west: the slot is east of the easternmost cow, STANDOFF beyond it.
    assert one == pytest.approx((11 + STANDOFF, 10.5))
    three = formation_slots(cows, gcm, (0.0, 10.5), 3)
    assert all(x > 11 for x, _ in three)
    ys = sorted(y for _, y in three)
    assert ys[0] < 10.5 - 1 and ys[2] > 10.5 + 1  # spread on an arc


def test_detour_goes_round_not_through_the_herd() -> None:
    gcm, slot = (10.0, 10.0), (16.0, 10.0)  # slot east of the herd
    assert detour((20, 10), gcm, 2.0, slot) == slot  # already on the slot's side
    way = detour((4, 10), gcm, 2.0, slot)  # west of the herd: circle round it
    assert math.dist(way, gcm) >= 5.0 - 1e-9
    assert abs(way[1] - 10.0) > 2.0


def test_corral_field_leads_round_a_fence() -> None:
    passable = np.ones((20, 20), dtype=np.bool_)
    corral = np.zeros_like(passable)
    corral[0:5, 15:20] = True  # south-west corral
    passable[5, 12:20] = False  # fence along its east side (and a bit beyond)
    field = multi_source_field(passable, corral)
    assert field[2, 10] < field[8, 17]
    # From east of the fence the way in goes north, round the fence's end.
    x, y = descend(field, (8, 17), 4)
    assert y < 17 and x >= 6


def test_baseline_is_a_team_policy_and_deterministic() -> None:
    from fake_massim.maps import small_world
    from herdteam.drivers.inprocess import play_inprocess

    assert isinstance(BaselinePolicy(), TeamPolicy)
    cfg = small_world(2, size=30, cows=15, steps=120)
    a = play_inprocess(cfg, [BaselinePolicy()], seeds=[5], keep_actions=True)
    b = play_inprocess(cfg, [BaselinePolicy()], seeds=[5], keep_actions=True)
    assert a.actions == b.actions


def test_baseline_herds_a_small_world_far_better_than_random() -> None:
    from fake_massim.maps import small_world
    from herdteam.drivers.inprocess import play_inprocess

    got, rnd = [], []
    for s in (1, 2, 3):
        cfg = small_world(s, size=40, cows=30, obstacles=15, corral=8, steps=1500)
        got.append(play_inprocess(cfg, [BaselinePolicy()], seeds=[s]).final_herded)
        rnd.append(play_inprocess(cfg, [RandomPolicy()], seeds=[s]).final_herded)
    # Measured: about 0.9 per seed for the baseline, about 0 for random.
    assert all(g > r + 0.3 for g, r in zip(got, rnd, strict=True)), (got, rnd)
    assert sum(got) / 3 > 0.5


def test_baseline_beats_random_on_the_2008_map() -> None:
    from fake_massim.tomlconfig import load_config
    from herdteam.drivers.inprocess import play_inprocess

    cfg = load_config(CONFIGS / "map2008.toml").with_changes(steps=600)
    wins = 0
    for s in (0, 1, 2):
        # Play both sides: the baseline as team 0 (south-west corral) and as team 1.
        first = play_inprocess(cfg.with_changes(seed=s), [BaselinePolicy(), RandomPolicy()])
        second = play_inprocess(cfg.with_changes(seed=s), [RandomPolicy(), BaselinePolicy()])
        wins += int(first.herded[-1, 0] > first.herded[-1, 1] + 0.05)
        wins += int(second.herded[-1, 1] > second.herded[-1, 0] + 0.05)
    # Measured: about 0.25-0.35 of the cows for the baseline, 0-0.03 for random, all six.
    assert wins >= 5


def test_act_is_cheap() -> None:
    from fake_massim.core import World, simulation_rng
    from fake_massim.tomlconfig import load_config
    from herdteam.teamview import TeamView

    cfg = load_config(CONFIGS / "map2008.toml")
    world = World(cfg, simulation_rng(cfg, 0))
    members = [a for a in world.agents if a.team == 0]
    sim = world.sim_start_for(members[0].index)
    view, policy = TeamView(sim), BaselinePolicy()
    policy.start(sim, [a.username for a in members], np.random.default_rng(0))
    times = []
    for _ in range(150):
        perceptions = {a.username: world.perception(a.index) for a in members}
        view.update(perceptions)
        t0 = time.perf_counter()
        acts = policy.act(view, perceptions)
        times.append(time.perf_counter() - t0)
        world.step({a.index: acts[a.username] for a in members})
    assert float(np.median(times)) < 0.005  # target ~1 ms; generous for loaded CI machines
