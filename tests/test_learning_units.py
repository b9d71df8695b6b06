"""Hand-computed cases for the pure units of the learning framework (Section 3)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from herdteam.errors import ConfigError
from herdteam.learning.actionmap import MapRequest
from herdteam.learning.behaviours import Behaviour, decompose
from herdteam.learning.config import CreditKind, EpsilonSchedule, LearningConfig, RewardKind
from herdteam.learning.context import StepContext
from herdteam.learning.player import PUSH_GAP, herd_progress, push_potential
from herdteam.learning.qlearning import QTables
from herdteam.learning.state import Features, StateSpace, angle_at, features, state_space_for
from herdteam.tactics.corral import (
    Corral,
    Entrance,
    Side,
    Zone,
    nearest_entrance,
    provisional_entrances,
    zone_of,
)
from herdteam.tactics.herd import Herd, aggregate_herds, cluster_labels, detect_herd

# --- state abstractor (Eq. 3, Eq. 4) ---------------------------------------------------


def test_state_space_sizes_match_the_paper() -> None:
    assert state_space_for(10, 5, 100, 100).size == 7056
    assert state_space_for(20, 10, 100, 100).size == 882
    s = StateSpace(10, 5, 100)
    assert (s.n_dist, s.n_angle) == (14, 36)
    # R is the longer side.
    assert state_space_for(20, 10, 70, 100).size == 882


def test_angle_at_vertex() -> None:
    assert angle_at((0, 0), (1, 0), (0, 1)) == pytest.approx(90.0)
    assert angle_at((0, 0), (-3, 0), (5, 0)) == pytest.approx(180.0)
    assert angle_at((0, 0), (0, 0), (5, 0)) == 0.0


def test_eq3_indices_for_constructed_geometry() -> None:
    # Agent 30 cells west of the GCM, target 40 cells east of it: right behind the herd.
    f = features((10.0, 50.0), (40.0, 50.0), (80.0, 50.0))
    assert (f.d_target, f.d_herd, f.angle) == (70.0, 30.0, pytest.approx(180.0))
    s = StateSpace(20, 10, 100)  # 7 distance bins, 18 angle bins
    # floor(70/20)=3, floor(30/20)=1, floor(180/10)=18 -> clipped to 17.
    assert s.bins(f) == (3, 1, 17)
    assert s.index(f) == (3 * 7 + 1) * 18 + 17
    assert s.unflat(s.index(f)) == (3, 1, 17)
    # Distances beyond the last bin are clipped too.
    assert s.bins(Features(500.0, 0.0, 0.0)) == (6, 0, 0)


def test_eq4_group_state_is_the_mean_over_members() -> None:
    s = StateSpace(20, 10, 100)
    members = [Features(30.0, 10.0, 100.0), Features(50.0, 30.0, 160.0)]
    # sum D_at = 80 -> 80/(2*20) = 2; sum D_ac = 40 -> 1; sum alpha = 260 -> 260/20 = 13.
    assert s.unflat(s.group_index(members)) == (2, 1, 13)
    # One member is Eq. 3.
    assert s.group_index(members[:1]) == s.index(members[0])


# --- behavioural decomposer ----------------------------------------------------------


@pytest.mark.parametrize(
    ("angle", "previous", "expected"),
    [
        (121.0, None, Behaviour.SOLO_HERDING),
        (120.0, None, Behaviour.SOLO_FOLLOWING),
        (119.0, None, Behaviour.SOLO_FOLLOWING),
        # Hysteresis: herding holds down to 110, following needs more than 130.
        (111.0, Behaviour.SOLO_HERDING, Behaviour.SOLO_HERDING),
        (110.0, Behaviour.SOLO_HERDING, Behaviour.SOLO_FOLLOWING),
        (129.0, Behaviour.SOLO_FOLLOWING, Behaviour.SOLO_FOLLOWING),
        (131.0, Behaviour.SOLO_FOLLOWING, Behaviour.SOLO_HERDING),
        (125.0, Behaviour.SOLO_TRANSFERRING, Behaviour.SOLO_HERDING),
    ],
)
def test_behaviour_thresholds(
    angle: float, previous: Behaviour | None, expected: Behaviour
) -> None:
    assert decompose(Zone.A, angle, False, previous) is expected


def test_group_and_transferring() -> None:
    assert decompose(Zone.A, 170.0, True) is Behaviour.GROUP_HERDING
    assert decompose(Zone.A, 10.0, True) is Behaviour.GROUP_FOLLOWING
    assert decompose(Zone.B, 170.0, False) is Behaviour.SOLO_TRANSFERRING
    assert decompose(Zone.B, 10.0, True) is Behaviour.GROUP_TRANSFERRING
    assert len({b.index for b in Behaviour}) == 6


# --- zones and target ------------------------------------------------------------------


def test_zones_relative_to_the_target_side() -> None:
    c = Corral(10, 10, 19, 19)
    east = Entrance(19, 15, (Side.EAST,))
    assert zone_of(c, east, (25.0, 15.0)) is Zone.A
    assert zone_of(c, east, (25.0, 2.0)) is Zone.A  # north-east: still in front of east
    assert zone_of(c, east, (15.0, 2.0)) is Zone.B  # north of the corral
    assert zone_of(c, east, (5.0, 15.0)) is Zone.B  # behind the corral
    north = Entrance(15, 10, (Side.NORTH,))
    assert zone_of(c, north, (15.0, 2.0)) is Zone.A
    corner = Entrance(19, 10, (Side.NORTH, Side.EAST))
    assert zone_of(c, corner, (15.0, 2.0)) is Zone.A
    assert zone_of(c, corner, (25.0, 15.0)) is Zone.A


def test_nearest_entrance_is_the_target() -> None:
    c = Corral(10, 10, 19, 19)
    ents = provisional_entrances(c)
    assert nearest_entrance(ents, (40.0, 14.0)).sides == (Side.EAST,)
    assert nearest_entrance(ents, (14.0, 0.0)).sides == (Side.NORTH,)


# --- herd detector / aggregator --------------------------------------------------------


def test_clusters_by_chebyshev_threshold() -> None:
    pos = [(0, 0), (3, 3), (6, 0), (20, 20), (22, 22), (40, 0)]
    labels = cluster_labels(pos, 3)
    # (0,0)-(3,3)-(6,0) chain; (20,20)-(22,22); (40,0) alone.
    assert labels.tolist() == [0, 0, 0, 3, 3, 5]
    assert cluster_labels(pos, 2).tolist() == [0, 1, 2, 3, 3, 5]


@pytest.mark.parametrize("seed", range(5))
def test_cluster_labels_match_brute_force_components(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pos = rng.integers(0, 40, size=(150, 2))  # with shared cells
    adj = np.abs(pos[:, None, :] - pos[None, :, :]).max(axis=2) <= 3
    want = np.arange(len(pos))
    for _ in range(len(pos)):
        want = np.where(adj, want[None, :], len(pos)).min(axis=1)
    assert cluster_labels(pos, 3).tolist() == want.tolist()


def test_most_populous_cluster_is_the_herd() -> None:
    cows = [("a", 0, 0), ("b", 1, 1), ("c", 30, 30), ("d", 31, 30), ("e", 32, 31)]
    herd = detect_herd(cows, 3, (0, 0))
    assert herd is not None and herd.ids == ("c", "d", "e")
    assert herd.gcm == pytest.approx((31.0, 91 / 3))
    assert detect_herd([], 3, (0, 0)) is None


def test_aggregate_merges_by_id() -> None:
    h1 = Herd.of(["a", "b"], [(0, 0), (2, 0)])
    h2 = Herd.of(["b", "c"], [(2, 0), (4, 0)])
    merged = aggregate_herds([h1, h2])
    assert merged.ids == ("a", "b", "c") and merged.gcm == (2.0, 0.0)
    k1 = Herd.of(h1.ids, h1.positions, np.array([5, 1]))
    k2 = Herd.of(h2.ids, h2.positions, np.array([1, 9]))
    keyed = aggregate_herds([k1, k2])  # the array path: same union, keys carried along
    assert keyed.ids == merged.ids and keyed.gcm == merged.gcm
    assert keyed.keys is not None and keyed.keys.tolist() == [5, 1, 9]


# --- Q-learning --------------------------------------------------------------------------


def test_q_update_arithmetic() -> None:
    q = QTables(6, 4, 9)
    q.q[2, 1] = [0, 1, 2, 3, 4, 5, 6, 7, 8]  # V(s'=1) in behaviour 2 is 8
    assert q.value(2, 1) == 8.0
    cell = q.update(0, 3, 4, reward=1.0, next_value=q.value(2, 1), alpha=0.5, gamma=0.9)
    # 0 + 0.5 * (1 + 0.9 * 8 - 0) = 4.1
    assert cell.q == pytest.approx(4.1) and cell.m == 1
    cell = q.update(0, 3, 4, reward=0.0, next_value=0.0, alpha=0.5, gamma=0.9)
    assert cell.q == pytest.approx(2.05) and cell.m == 2
    assert q.m.sum() == 2


def test_greedy_breaks_ties_randomly() -> None:
    q = QTables(1, 1, 9)
    rng = np.random.default_rng(0)
    picks = {q.greedy(0, 0, rng) for _ in range(200)}
    assert picks == set(range(9))
    q.q[0, 0, 7] = 0.5
    assert q.greedy(0, 0, rng) == 7


# --- configuration -------------------------------------------------------------------------


def test_epsilon_schedule() -> None:
    e = EpsilonSchedule(0.5, 0.1, 100)
    assert e.at(0) == 0.5 and e.at(50) == pytest.approx(0.3) and e.at(1000) == 0.1


def test_config_from_mapping_and_errors() -> None:
    cfg = LearningConfig.from_mapping(
        {"d": 10, "a": 5, "transfer": False, "reward": "level", "epsilon_start": 0.2}
    )
    assert (cfg.d, cfg.a, cfg.transfer, cfg.reward) == (10, 5, False, RewardKind.LEVEL)
    assert cfg.epsilon.start == 0.2
    with pytest.raises(ConfigError, match=r"policy\.alpha"):
        LearningConfig(alpha=0.0)
    with pytest.raises(ConfigError, match="unknown"):
        LearningConfig.from_mapping({"dd": 3})
    with pytest.raises(ConfigError, match=r"policy\.transfer"):
        LearningConfig.from_mapping({"transfer": "yes"})
    default = LearningConfig()
    assert math.isclose(default.gamma, 0.95) and default.credit is CreditKind.OWN
    assert default.shaping and default.haql == 0.0
    paper = LearningConfig.from_mapping(
        {"gamma": 0.9, "credit": "team", "shaping": False, "haql": 2}
    )
    assert (paper.gamma, paper.credit, paper.shaping, paper.haql) == (
        0.9,
        CreditKind.TEAM,
        False,
        2.0,
    )
    with pytest.raises(ConfigError, match=r"policy\.credit"):
        LearningConfig.from_mapping({"credit": "mine"})
    with pytest.raises(ConfigError, match=r"policy\.haql"):
        LearningConfig(haql=-1.0)


def test_greedy_with_heuristic_bonus() -> None:
    q = QTables(1, 1, 9)
    rng = np.random.default_rng(0)
    assert q.greedy_with(0, 0, 4, 1.0, rng) == 4  # empty row: the heuristic's action
    q.q[0, 0, 2] = 0.5
    assert q.greedy_with(0, 0, 4, 1.0, rng) == 4
    q.q[0, 0, 2] = 1.5  # learned value beats the bonus
    assert q.greedy_with(0, 0, 4, 1.0, rng) == 2
    assert q.q[0, 0, 4] == 0.0  # the bonus never enters the table


# --- reward: own-herd credit and shaping ------------------------------------------------


def test_herd_progress_counts_own_cows() -> None:
    corral = Corral(0, 0, 4, 4)
    herd = Herd.of(["a", "b", "c", "d"], [(10, 2), (12, 2), (5, 3), (20, 20)])
    target = (4.0, 2.0)
    now = {"a": (9, 2), "b": (13, 2)}  # a one closer, b one farther; c gone next to
    captured, progress = herd_progress(herd, target, now, corral)  # the corral, d unseen
    assert captured == 1
    assert progress == pytest.approx(1.0 - 1.0 + math.hypot(1.0, 1.0))


def test_push_potential_peaks_behind_the_herd() -> None:
    gcm, radius = (11.0, 10.0), 1.0
    target = (0.0, 10.0)
    behind = (11 + 1 + int(PUSH_GAP), 10)
    assert push_potential(behind, gcm, radius, target) == pytest.approx(0.0)
    assert push_potential((5, 10), gcm, radius, target) == pytest.approx(-9.0)


def test_feasible_moves_agree_with_is_blocked(monkeypatch: pytest.MonkeyPatch) -> None:
    from fake_massim.maps import small_world
    from herdteam.drivers.inprocess import play_inprocess
    from herdteam.learning.reference import ReferenceTeamPolicy
    from herdteam.protocol.messages import ALL_DIRECTIONS

    calls = []
    mapper = ReferenceTeamPolicy._map

    def checked(self: ReferenceTeamPolicy, decisions: Any, ctx: StepContext) -> Any:
        for d in decisions.values():
            if isinstance(d, MapRequest):
                x, y = d.agent
                got = tuple(ctx.cow_board().free_moves(np.array([[x, y]]))[0].tolist())
                want = tuple(
                    o.offset == (0, 0) or not ctx.is_blocked(x + o.offset[0], y + o.offset[1])
                    for o in ALL_DIRECTIONS
                )
                assert got == want
                calls.append(got)
        return mapper(self, decisions, ctx)

    monkeypatch.setattr(ReferenceTeamPolicy, "_map", checked)
    play_inprocess(small_world(3, steps=200), [ReferenceTeamPolicy()], seeds=[3])
    assert len(calls) > 100 and not all(all(c) for c in calls)


def test_paper_reward_and_haql_variants_run_and_parse_from_cli() -> None:
    import argparse

    from fake_massim.maps import small_world
    from herdteam.drivers.inprocess import play_inprocess
    from herdteam.learning.config import add_cli_arguments, cli_table
    from herdteam.learning.team import LearningTeamPolicy

    ap = argparse.ArgumentParser()
    add_cli_arguments(ap)
    args = ap.parse_args(["--credit", "team", "--no-shaping", "--gamma", "0.9", "--haql", "0.5"])
    cfg = LearningConfig.from_mapping(cli_table(args))
    assert (cfg.credit, cfg.shaping, cfg.gamma, cfg.haql) == (CreditKind.TEAM, False, 0.9, 0.5)
    for variant in (cfg, LearningConfig(credit=CreditKind.TEAM, shaping=False, gamma=0.9)):
        pol = LearningTeamPolicy(variant)
        play_inprocess(small_world(1, steps=150), [pol], seeds=[1])
        assert pol.tables()[1][0].sum() > 0
