"""The compared methods (and their ablations) and how one trial of each is built and run.

Each ablation is its parent method with exactly one thing changed, so a comparison of the
two measures that one thing: ``independent`` / ``independent-faithful`` are ``proposed`` /
``proposed-faithful`` without the coordinator's merge; ``ref2-no-replay`` and
``ref2-no-sharing`` are ``ref2`` without model-based replay (K = 0) or without knowledge
sharing and fusing. They read the same config sections as their parents, so a trial file
of a method is matched on the same settings as its parent's.
"""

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
    INDEPENDENT_FAITHFUL = "independent-faithful"  # proposed-faithful without any sharing
    REF2_NO_REPLAY = "ref2-no-replay"  # [2] without model-based replay (K = 0)
    REF2_NO_SHARING = "ref2-no-sharing"  # [2] without knowledge sharing and fusing

    @property
    def label(self) -> str:
        return _LABELS[self]

    @property
    def config_sections(self) -> tuple[str, ...]:
        """The config sections this method reads (trial files are matched on these)."""
        if self in _REF2_FAMILY:
            return ("env", "learning", "ref2")
        return ("env", "learning", "proposed")


_LABELS = {
    Method.PROPOSED: "proposed + traces + heading prior",
    Method.PROPOSED_FAITHFUL: "proposed (paper, as described)",
    Method.REF2: "incremental model learning [2]",
    Method.INDEPENDENT: "independent Q-learning",
    Method.INDEPENDENT_FAITHFUL: "independent Q-learning (paper's learner)",
    Method.REF2_NO_REPLAY: "[2] without replay",
    Method.REF2_NO_SHARING: "[2] without sharing",
}
_REF2_FAMILY = frozenset({Method.REF2, Method.REF2_NO_REPLAY, Method.REF2_NO_SHARING})


def make_team(method: Method, env: GoalSearchEnv, cfg: GoalSearchConfig, rs: RandomStream) -> Team:
    if method is Method.PROPOSED:
        return AreaQTeam(env, cfg.learning, cfg.proposed, rs, share=True)
    if method is Method.PROPOSED_FAITHFUL:
        return AreaQTeam(env, cfg.learning, cfg.proposed.faithful(), rs, share=True)
    if method is Method.REF2:
        return Ref2Team(env, cfg.learning, cfg.ref2, rs)
    if method is Method.REF2_NO_REPLAY:
        return Ref2Team(env, cfg.learning, cfg.ref2.without_replay(), rs)
    if method is Method.REF2_NO_SHARING:
        return Ref2Team(env, cfg.learning, cfg.ref2.without_sharing(), rs)
    if method is Method.INDEPENDENT_FAITHFUL:
        return independent_team(env, cfg.learning, cfg.proposed.faithful(), rs)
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
