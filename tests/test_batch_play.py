"""The batch runner: a game plays the same alone, in a batch of 16, and through the
in-process driver's team core (perceptions in, the same arrays out)."""

from __future__ import annotations

import numpy as np
import pytest

from herdteam.drivers.inprocess import play_inprocess
from herdteam.experiments.batchplay import play_learning_batch
from herdteam.experiments.herding import VARIANTS, scenario_config
from herdteam.learning.config import LearningConfig, PlayMode
from herdteam.learning.team import LearningTeamPolicy


def _learning(variant: str, cows: int, **extra: object) -> LearningConfig:
    return LearningConfig.from_mapping({**VARIANTS[variant], "total_cows": cows, **extra})


@pytest.mark.slow
def test_a_game_plays_the_same_alone_and_in_a_batch_of_16() -> None:
    configs = [scenario_config(2, seed, 300) for seed in range(16)]
    learning = _learning("paper", len(configs[0].cows))
    batch = play_learning_batch(configs, learning, list(range(16)))
    for g in (0, 7, 15):
        alone = play_learning_batch(configs[g : g + 1], learning, [g])
        assert np.array_equal(alone.herded[:, 0], batch.herded[:, g])
        assert np.array_equal(alone.team.q.q[0], batch.team.q.q[g])
        assert np.array_equal(alone.team.q.m[0], batch.team.q.m[g])
    assert len({batch.herded[:, g, 0].tobytes() for g in range(16)}) > 8  # not one game


@pytest.mark.parametrize(
    ("scenario", "variant", "extra"),
    [
        (1, "paper", {}),
        (3, "tuned", {}),
        (1, "paper", {"transfer": False, "heuristics": False, "d": 10, "a": 5}),
        (2, "tuned", {"transfer_gate": 3}),
    ],
)
def test_the_batch_runner_plays_as_the_team_core_does(
    scenario: int, variant: str, extra: dict[str, object]
) -> None:
    config = scenario_config(scenario, 4, 250)
    learning = _learning(variant, len(config.cows), **extra)
    batch = play_learning_batch([config], learning, [4])
    policy = LearningTeamPolicy(learning, config.weights)
    driven = play_inprocess(config, [policy], seeds=[4])
    assert np.array_equal(driven.herded[:, 0], batch.herded[:, 0, 0])
    q, m = policy.tables()
    want_q, want_m = batch.team.q.agent_tables(0)
    assert np.array_equal(q, want_q) and np.array_equal(m, want_m)
    assert m.sum() > 0  # the team learned


def test_the_batch_runner_refuses_what_it_cannot_play() -> None:
    configs = [scenario_config(1, s, 20) for s in range(2)]
    learning = _learning("paper", len(configs[0].cows))
    with pytest.raises(ValueError, match="seeds for"):
        play_learning_batch(configs, learning, [0])
    contest = LearningConfig(mode=PlayMode.CONTEST)
    with pytest.raises(ValueError, match="paper's mode"):
        play_learning_batch(configs, contest, [0, 1])
