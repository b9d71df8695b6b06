"""For a seed, an in-process game and a game over loopback TCP act and score the same."""

from __future__ import annotations

import asyncio
from collections.abc import Mapping
from typing import Any

import pytest

from fake_massim.server import MatchServer, ServerOptions
from herdteam.drivers.inprocess import play_inprocess
from herdteam.policies import POLICIES, make_policy
from herdteam.policy import RandomPolicy
from herdteam.protocol.messages import Direction, Perception
from herdteam.runtime.connection import LinkOptions
from herdteam.runtime.team import TeamRunner
from herdteam.teamview import TeamView
from tests.massim_client import HOST, small_config


class Recording:
    """Wraps a policy and records its actions and the scores it perceives, per step."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.name = inner.name
        self.actions: list[dict[str, Direction]] = []
        self.scores: list[int] = []

    def start(self, sim: Any, agents: Any, rng: Any) -> None:
        self.inner.start(sim, agents, rng)

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        acts = self.inner.act(view, perceptions)
        self.actions.append(dict(acts))
        self.scores.append(max(p.score for p in perceptions.values()))
        return acts

    def end(self, score: int | None) -> None:
        self.inner.end(score)


def _over_tcp(config: Any, policies: list[Recording], seeds: list[int]) -> None:
    async def main() -> None:
        server = MatchServer(config, ServerOptions(host=HOST, port=0))
        port = await server.start()
        runners = [
            TeamRunner(
                [(a.username, a.password) for a in team.accounts],
                policy,
                LinkOptions(host=HOST, port=port),
                seed=seed,
            )
            for team, policy, seed in zip(config.teams, policies, seeds, strict=True)
        ]
        task = asyncio.create_task(server.run())
        await asyncio.gather(*(r.run() for r in runners))
        await task

    asyncio.run(asyncio.wait_for(main(), 120))


@pytest.mark.parametrize("policy_name", sorted(POLICIES))
def test_same_actions_and_scores_in_process_and_over_tcp(policy_name: str) -> None:
    config = small_config(steps=40, team_size=3, p_distort=0.1, p_fail=0.1, seed=7)
    seeds = [11, 12]
    tcp = [Recording(make_policy(policy_name)), Recording(RandomPolicy())]
    _over_tcp(config, tcp, seeds)
    local = [Recording(make_policy(policy_name)), Recording(RandomPolicy())]
    result = play_inprocess(config, local, seeds=seeds, keep_actions=True)
    for team in (0, 1):
        assert len(tcp[team].actions) == len(local[team].actions) == 40
        for step, (a, b) in enumerate(zip(tcp[team].actions, local[team].actions, strict=True)):
            assert a == b, f"team {team}: first different action at step {step}"
        assert tcp[team].scores == local[team].scores
    assert result.steps == 40
