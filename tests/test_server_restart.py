"""A server that restarts in the middle of a match (issue 22, item 6), over real TCP.

The first server is stopped after some steps and a second one, with the same config,
starts on the same port while both herdteam teams keep running. The new server's
simulation has the same id ("0") and its steps start again at 0: the teams must take it
for a new simulation, not for stragglers of the old one.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from fake_massim.server import MatchResult, MatchServer, ServerOptions
from herdteam.policy import RandomPolicy
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.recording import read_session
from herdteam.replay import summarise
from herdteam.runtime.team import TeamStats
from herdteam.teamview import TeamView
from tests.massim_client import HOST, small_config
from tests.sync import HANG
from tests.test_runtime import runner_for

STEPS = 120
STOP_AFTER = 34  # steps 0..33 played, as in the report
TEAM_SIZE = 3


class Counting(RandomPolicy):
    """Random moves; counts the decisions of each simulation and remembers its ends."""

    def __init__(self) -> None:
        super().__init__()
        self.acts: list[int] = []  # decisions per simulation, in order
        self.ends: list[int | None] = []

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        super().start(sim, agents, rng)
        self.acts.append(0)

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        self.acts[-1] += 1
        return super().act(view, perceptions)

    def end(self, score: int | None) -> None:
        self.ends.append(score)


async def until(predicate: Callable[[], bool], every: float = 0.005) -> None:
    """Wait on this loop for progress (the caller's wait_for bounds it)."""
    while not predicate():
        await asyncio.sleep(every)


async def restarted_match(
    policies: list[Counting], record: Path | None = None
) -> tuple[int, MatchResult, list[TeamStats]]:
    config = small_config(steps=STEPS, team_size=TEAM_SIZE, teams=2)
    first = MatchServer(config, ServerOptions(host=HOST, port=0))
    port = await first.start()
    runners = [
        runner_for(config, t, port, policies[t], seed=t, record_dir=record if t == 0 else None)
        for t in (0, 1)
    ]
    teams = [asyncio.create_task(r.run()) for r in runners]
    played = asyncio.create_task(first.run())
    await asyncio.wait_for(until(lambda: first.result.steps >= STOP_AFTER), HANG)
    # stop it the hard way: the match task first (else it would race on without
    # clients), then every connection and the listening socket
    played.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await played
    await first.close()
    reached = first.result.steps
    second = MatchServer(config, ServerOptions(host=HOST, port=port))
    await second.start()
    result = await asyncio.wait_for(second.run(), HANG)
    stats = await asyncio.wait_for(asyncio.gather(*teams), 30)
    return reached, result, list(stats)


def test_a_restarted_server_is_a_new_simulation_and_costs_few_fallbacks(tmp_path: Path) -> None:
    policies = [Counting(), Counting()]
    reached, result, stats = asyncio.run(restarted_match(policies, tmp_path))
    assert reached >= STOP_AFTER
    assert result.steps == STEPS and len(result.simulations) == 1
    for team, policy in zip(stats, policies, strict=True):
        # both teams reconnected and saw two simulations, both with id "0"
        assert team.reconnects >= TEAM_SIZE
        assert [s.sim_id for s in team.simulations] == ["0", "0"]
        first, second = team.simulations
        assert first.result is None and first.score is None  # cut short: score unknown
        assert second.result in ("win", "lose", "draw")
        assert policy.ends == [None, second.score]
        # the new simulation's steps got real decisions, not the old one's stragglers'
        # fallbacks (before the fix: `reached` fallbacks per agent, all of steps 0..33)
        assert policy.acts[1] >= STEPS - 2
        assert team.fallbacks <= 2 * TEAM_SIZE, team
        assert team.late_perceptions <= 2 * TEAM_SIZE
    assert result.missed_actions <= 2 * 2 * TEAM_SIZE
    # the recording's summary tells the two simulations apart too
    summary = summarise(read_session(tmp_path / "red1.session.jsonl"))
    assert [(s.sim_id, s.result) for s in summary.sims] == [("0", None), ("0", second.result)]
    assert summary.connections == 2
    assert reached + STEPS <= summary.steps <= reached + 1 + STEPS  # + the cut-off step
