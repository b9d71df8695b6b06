"""The rule-based baseline: Strömbom points by hand, and it herds in a small world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from herdteam.baseline import R_A, BaselinePolicy, strombom_point
from herdteam.policy import RandomPolicy, TeamPolicy


def test_driving_point_is_behind_the_herd() -> None:
    cows = np.array([(10, 10), (11, 10), (10, 11), (11, 11)])
    point, driving = strombom_point(cows, (10.5, 10.5), (0.0, 10.5))
    assert driving
    # Behind = east of the GCM (the goal is west), r_a * sqrt(4) + 2 = 6 cells back.
    assert point == pytest.approx((10.5 + R_A * 2 + 2, 10.5))


def test_collecting_point_is_behind_the_stray() -> None:
    cows = np.array([(10, 10), (11, 10), (10, 11), (30, 10)])
    gcm = (float(cows[:, 0].mean()), float(cows[:, 1].mean()))
    point, driving = strombom_point(cows, gcm, (0.0, 10.0))
    assert not driving
    assert point[0] > 30  # beyond the stray cow, seen from the GCM
    assert math.dist(point, (30, 10)) == pytest.approx(R_A)


def test_baseline_is_a_team_policy_and_herds() -> None:
    pytest.importorskip("fake_massim.core")
    from herdteam.learning.selfplay import play, small_world

    assert isinstance(BaselinePolicy(), TeamPolicy)
    got = sum(play(small_world(s, steps=600), BaselinePolicy(), s).final_herded for s in (1, 3))
    rnd = sum(play(small_world(s, steps=600), RandomPolicy(), s).final_herded for s in (1, 3))
    assert got > rnd + 0.5
