"""Both scoring profiles, the herded fraction and sim_start_for."""

from __future__ import annotations

from typing import Any

import numpy as np

from fake_massim.config import Account, Cell, Rect, ScoringProfile, TeamConfig, WorldConfig
from fake_massim.core import World
from herdteam.cowmodel import CowWeights
from herdteam.protocol.messages import Direction

SKIP, E, W = Direction.SKIP, Direction.EAST, Direction.WEST
CORRALS = (Rect(0, 0, 2, 2), Rect(7, 7, 9, 9))


def world(scoring: ScoringProfile, agent: Cell, cows: tuple[Cell, ...], **kw: Any) -> World:
    cfg = WorldConfig(
        width=10,
        height=10,
        obstacles=(),
        corrals=CORRALS,
        teams=(TeamConfig("a", (Account("a1", "1"),), (agent,)),),
        cows=cows,
        weights=CowWeights(sight=3),
        p_fail=0.0,
        p_distort=0.0,
        cow_period=1,
        scoring=scoring,
        **kw,
    )
    return World(cfg, np.random.default_rng(0))


def test_massim2011_counts_cows_standing_in_the_corral_and_they_may_leave() -> None:
    # The cow starts inside on the corral's east edge; all its neighbours are empty (zero
    # vector), so it stays until the agent walks up west of it and scares it out.
    w = world(ScoringProfile.MASSIM2011, agent=(0, 1), cows=((2, 1),))
    assert w.step([SKIP]).scores == (1, 0)
    assert w.herded() == (1.0, 0.0)
    assert w.step([E]).scores == (0, 0)  # agent to (1, 1); the cow flees to (3, 1)
    assert tuple(w.cow_pos[0]) == (3, 1)
    assert bool(w.cow_alive[0])
    assert w.herded() == (0.0, 0.0)
    assert w.removed_total == (0, 0)


def test_protocol2008_scores_once_and_removes_the_cow() -> None:
    w = world(ScoringProfile.PROTOCOL2008, agent=(4, 1), cows=((3, 1), (5, 5)))
    rep = w.step([SKIP])  # the cow flees west into (2, 1): the corral
    assert rep.removed == (1, 0)
    assert rep.scores == (1, 0)
    assert not bool(w.cow_alive[0])
    assert w.inner_board()[2, 1] & 2 == 0  # the cow is gone from the board
    assert int(w.cow_at[2, 1]) == -1
    for _ in range(3):
        w.step([W])  # the agent can now walk through where the cow was
    assert w.scores == (1, 0)
    assert w.removed_total == (1, 0)
    assert w.herded() == (0.5, 0.0)
    # A removed cow is never perceived again.
    assert all(cid != "0" for cid, _, _ in w.perception(0).cows)


def test_a_cow_entering_the_other_corral_scores_for_the_other_team() -> None:
    w = world(ScoringProfile.PROTOCOL2008, agent=(6, 8), cows=((7, 8),))
    assert w.step([SKIP]).scores == (0, 1)  # team 1 is absent but its corral still counts
    w2 = world(ScoringProfile.MASSIM2011, agent=(6, 8), cows=((7, 8),))
    assert w2.step([SKIP]).scores == (0, 1)


def test_perceived_score_is_the_previous_steps() -> None:
    w = world(ScoringProfile.MASSIM2011, agent=(0, 1), cows=((2, 1),))
    assert w.perception(0).score == 0
    w.step([SKIP])
    assert w.perception(0).score == 1


def test_sim_start_for_gives_own_corral_and_opponent() -> None:
    cfg = WorldConfig(
        width=10,
        height=12,
        obstacles=(),
        corrals=CORRALS,
        teams=(
            TeamConfig("a", (Account("a1", "1"),), ((5, 5),)),
            TeamConfig("b", (Account("b1", "1"),), ((5, 6),)),
        ),
        cows=(),
        steps=77,
        line_of_sight=11,
    )
    w = World(cfg, np.random.default_rng(0))
    s = w.sim_start_for("b1", sim_id="3")
    assert (s.corralx0, s.corraly0, s.corralx1, s.corraly1) == (7, 7, 9, 9)
    assert (s.opponent, s.steps, s.gsizex, s.gsizey, s.line_of_sight) == ("a", 77, 10, 12, 11)
    assert s.sim_id == "3"
    a = w.sim_start_for(0)
    assert (a.corralx0, a.corralx1, a.opponent) == (0, 2, "b")
    single = world(ScoringProfile.MASSIM2011, agent=(5, 5), cows=())
    assert single.sim_start_for("a1").opponent == ""
