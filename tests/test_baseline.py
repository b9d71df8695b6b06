"""The rule-based baseline: its geometry by hand, and that it herds (small world, 2008 map)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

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


@pytest.mark.slow
def test_baseline_herds_a_small_world_far_better_than_random() -> None:
    from fake_massim.maps import small_world
    from fake_massim.rules import RulesProfile
    from herdteam.drivers.inprocess import play_inprocess

    got, rnd = [], []
    for s in (1, 2, 3):
        cfg = small_world(s, size=40, cows=30, obstacles=15, corral=8, steps=1500)
        # The documents' rules: under the real server's, this south-west corral leaks
        # (see test_the_real_rules_make_a_south_west_corral_leak).
        cfg = cfg.with_changes(rules=RulesProfile.PROTOCOL2008)
        got.append(play_inprocess(cfg, [BaselinePolicy()], seeds=[s]).final_herded)
        rnd.append(play_inprocess(cfg, [RandomPolicy()], seeds=[s]).final_herded)
    # Measured: about 0.9 per seed for the baseline, about 0 for random.
    assert all(g > r + 0.3 for g, r in zip(got, rnd, strict=True)), (got, rnd)
    assert sum(got) / 3 > 0.5


def _mirrored(cfg: Any) -> Any:
    """The same world turned by 180 degrees: the corral moves to the north-east."""
    from fake_massim.config import Rect, TeamConfig

    w, h = cfg.width, cfg.height

    def cell(c: tuple[int, int]) -> tuple[int, int]:
        return (w - 1 - c[0], h - 1 - c[1])

    def rect(r: Rect) -> Rect:
        return Rect(w - 1 - r.x1, h - 1 - r.y1, w - 1 - r.x0, h - 1 - r.y0)

    teams = tuple(TeamConfig(t.name, t.accounts, tuple(map(cell, t.starts))) for t in cfg.teams)
    return cfg.with_changes(
        obstacles=tuple(map(cell, cfg.obstacles)),
        cows=tuple(map(cell, cfg.cows)),
        corrals=(rect(cfg.corrals[0]), rect(cfg.corrals[1])),
        teams=teams,
    )


@pytest.mark.slow
@pytest.mark.slow
def test_the_real_rules_make_a_south_west_corral_leak() -> None:
    """The real server's misspelt westward escapes: pressed into a south-west corner, a
    blocked cow can only escape east, north-east or north, out of the corral; pressed into
    a north-east corner, its escapes are the misspelt ones and it stays. The same world and
    team herd far more into the north-east corral (measured: about 0.8 against 0.0-0.1)."""
    from fake_massim.maps import small_world
    from herdteam.drivers.inprocess import play_inprocess

    sw, ne = [], []
    for s in (1, 2, 3):
        cfg = small_world(s, size=40, cows=30, obstacles=15, corral=8, steps=1500)
        sw.append(play_inprocess(cfg, [BaselinePolicy()], seeds=[s]).mean_herded)
        ne.append(play_inprocess(_mirrored(cfg), [BaselinePolicy()], seeds=[s]).mean_herded)
    assert sum(ne) / 3 > sum(sw) / 3 + 0.3, (sw, ne)
