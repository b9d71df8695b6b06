"""The floor: the proposed learners (same state, same per-area tables) with no sharing."""

from __future__ import annotations

from herdteam.experiments.goalsearch.config import ProposedConfig, QLearningConfig
from herdteam.experiments.goalsearch.env import GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.proposed import AreaQTeam


def independent_team(
    env: GoalSearchEnv, learning: QLearningConfig, proposed: ProposedConfig, rs: RandomStream
) -> AreaQTeam:
    """Each agent learns only from its own steps; no coordinator, no merge."""
    return AreaQTeam(env, learning, proposed, rs, share=False)
