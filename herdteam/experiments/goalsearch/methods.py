"""The three compared methods and how one trial of each is built and run."""

from __future__ import annotations

from enum import Enum

import numpy as np

from herdteam.experiments.goalsearch.config import GoalSearchConfig
from herdteam.experiments.goalsearch.env import GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.independent import independent_team
from herdteam.experiments.goalsearch.proposed import AreaQTeam
from herdteam.experiments.goalsearch.ref2 import Ref2Team
from herdteam.experiments.goalsearch.trial import Team, run_trial


class Method(Enum):
    PROPOSED = "proposed"  # the paper's method plus its documented options (default)
    PROPOSED_FAITHFUL = "proposed-faithful"  # the paper's method alone: options off
    REF2 = "ref2"  # reference [2]: model learning, replay, sharing and fusing
    INDEPENDENT = "independent"  # the proposed learners without any sharing

    @property
    def label(self) -> str:
        return _LABELS[self]

    @property
    def config_sections(self) -> tuple[str, ...]:
        """The config sections this method reads (trial files are matched on these)."""
        if self is Method.REF2:
            return ("env", "learning", "ref2")
        return ("env", "learning", "proposed")


_LABELS = {
    Method.PROPOSED: "proposed + traces + heading prior",
    Method.PROPOSED_FAITHFUL: "proposed (paper, as described)",
    Method.REF2: "incremental model learning [2]",
    Method.INDEPENDENT: "independent Q-learning",
}


def make_team(method: Method, env: GoalSearchEnv, cfg: GoalSearchConfig, rs: RandomStream) -> Team:
    if method is Method.PROPOSED:
        return AreaQTeam(env, cfg.learning, cfg.proposed, rs, share=True)
    if method is Method.PROPOSED_FAITHFUL:
        return AreaQTeam(env, cfg.learning, cfg.proposed.faithful(), rs, share=True)
    if method is Method.REF2:
        return Ref2Team(env, cfg.learning, cfg.ref2, rs)
    return independent_team(env, cfg.learning, cfg.proposed, rs)


def trial_seed(base_seed: int, trial: int) -> np.random.SeedSequence:
    """Trial k's seed depends only on (base seed, k): results do not depend on --jobs."""
    return np.random.SeedSequence([base_seed, trial])


def run_method_trial(
    method: Method, cfg: GoalSearchConfig, episodes: int, base_seed: int, trial: int
) -> list[list[int]]:
    """Steps per (agent, episode) of one trial; a pure function of its arguments."""
    rs = RandomStream(np.random.default_rng(trial_seed(base_seed, trial)))
    env = GoalSearchEnv(cfg.env)
    team = make_team(method, env, cfg, rs)
    return run_trial(env, team, cfg.learning, episodes, rs)
