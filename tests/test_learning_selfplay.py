"""Learning works end to end on a small seeded world (fake_massim core, in process).

The same team (default config: own-herd capture credit, herd-progress and push-point
shaping, gamma 0.95) trains for TRAIN games of STEPS steps on a 30 x 30 world with 20 cows
while epsilon decays 0.5 -> 0.05, then plays EVAL games at epsilon 0.05. The control is the
same team with the Q-tables frozen (``learn=False``: identical exploration schedule and
heuristics, greedy steps on all-zero tables = random actions), and a random team. Scores
are the captured share at the end of each evaluation game, averaged. Measured margins are
in docs/learning.md; the thresholds below are well under them.

The world runs the documents' rules (``protocol2008``): under the real server's
(``massim2011``) a south-west corral leaks, because a blocked cow's westward escapes are
misspelt on that server and it escapes east or north out of the corner instead (see
docs/fidelity.md); herding against that is the contest team's job, measured in the league.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from herdteam.learning.config import EpsilonSchedule, LearningConfig
from herdteam.learning.team import LearningTeamPolicy
from herdteam.policy import RandomPolicy, TeamPolicy

pytest.importorskip("fake_massim.core")
from fake_massim.maps import small_world
from fake_massim.rules import RulesProfile
from herdteam.drivers.inprocess import play_inprocess


def _world(seed: int) -> object:
    return small_world(seed, steps=STEPS).with_changes(rules=RulesProfile.PROTOCOL2008)


SEEDS = (1, 2, 3, 4)
STEPS = 600
TRAIN = 4
EVAL = (100, 101)
EPS = EpsilonSchedule(0.5, 0.05, TRAIN * STEPS)


@functools.cache
def _trained(seed: int, learn: bool) -> float:
    cfg = _world(seed)
    pol = LearningTeamPolicy(LearningConfig(epsilon=EPS, learn=learn))
    if learn:
        for k in range(TRAIN):
            play_inprocess(cfg, [pol], seeds=[seed], simulation=k)
    else:
        # Frozen tables stay all-zero through training; only the epsilon clock would move.
        pol.trained_steps = TRAIN * STEPS
    return float(
        np.mean([play_inprocess(cfg, [pol], seeds=[seed], simulation=k).final_herded for k in EVAL])
    )


@functools.cache
def _random(seed: int) -> float:
    cfg = _world(seed)
    return float(
        np.mean(
            [
                play_inprocess(cfg, [RandomPolicy()], seeds=[seed], simulation=k).final_herded
                for k in EVAL
            ]
        )
    )


def test_learning_policy_is_a_team_policy() -> None:
    assert isinstance(LearningTeamPolicy(), TeamPolicy)


@pytest.mark.slow
@pytest.mark.slow
def test_trained_team_beats_a_random_team() -> None:
    learned = [_trained(s, True) for s in SEEDS]
    random = [_random(s) for s in SEEDS]
    print("learned", learned, "random", random)
    assert np.mean(learned) > np.mean(random) + 0.2
    assert sum(a > b for a, b in zip(learned, random, strict=True)) >= len(SEEDS) - 1


@pytest.mark.slow
@pytest.mark.slow
def test_trained_team_beats_the_same_team_with_learning_off() -> None:
    learned = [_trained(s, True) for s in SEEDS]
    frozen = [_trained(s, False) for s in SEEDS]
    print("learned", learned, "frozen", frozen)
    assert np.mean(learned) > np.mean(frozen) + 0.15
    assert sum(a > b for a, b in zip(learned, frozen, strict=True)) >= len(SEEDS) - 1
