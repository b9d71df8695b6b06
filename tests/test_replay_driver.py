"""Replay reproduces live play: a recorded team, re-run with its policy and seed through the
replay driver, sends exactly the recorded actions in every simulation of a match."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import pytest

from fake_massim.server import MatchServer, ServerOptions
from herdteam.cli import main
from herdteam.drivers.replay import diff_policy, team_order
from herdteam.policies import POLICIES, make_policy
from herdteam.policy import RandomPolicy
from herdteam.recording import load_folder
from herdteam.runtime.connection import LinkOptions
from herdteam.runtime.team import TeamRunner
from tests.massim_client import HOST, small_config

SEED = 5


def _record_match(policy_name: str, team_size: int, rec: Path) -> None:
    config = small_config(steps=30, team_size=team_size, simulations=2, p_fail=0.1, seed=3)

    async def main_() -> None:
        server = MatchServer(config, ServerOptions(host=HOST, port=0))
        port = await server.start()
        teams = [
            TeamRunner(
                [(a.username, a.password) for a in config.teams[0].accounts],
                make_policy(policy_name),
                LinkOptions(host=HOST, port=port),
                seed=SEED,
                record_dir=rec,
            ),
            TeamRunner(
                [(a.username, a.password) for a in config.teams[1].accounts],
                RandomPolicy(),
                LinkOptions(host=HOST, port=port),
                seed=SEED + 1,
            ),
        ]
        task = asyncio.create_task(server.run())
        stats = await asyncio.gather(*(t.run() for t in teams))
        await task
        assert [len(s.simulations) for s in stats] == [2, 2]

    asyncio.run(asyncio.wait_for(main_(), 120))


@pytest.mark.parametrize("team_size", [1, 3])
@pytest.mark.parametrize("policy_name", sorted(POLICIES))
def test_replay_reproduces_live_actions_in_every_simulation(
    policy_name: str, team_size: int, tmp_path: Path
) -> None:
    rec = tmp_path / "rec"
    _record_match(policy_name, team_size, rec)
    sessions = team_order(load_folder(rec))
    diff = diff_policy(sessions, make_policy(policy_name), seed=SEED)
    assert diff.simulations == 2
    assert diff.steps == diff.compared == 2 * 30 * team_size
    assert diff.differences == []
    assert diff.same == diff.compared
    # the same through the CLI, on one account's recording when the team has one agent
    path = rec / "red1.session.jsonl" if team_size == 1 else rec
    argv = ["replay", str(path), "--policy", policy_name, "--seed", str(SEED), "--json"]
    assert main(argv) == 0


def test_a_different_seed_is_visible_in_the_diff(tmp_path: Path) -> None:
    rec = tmp_path / "rec"
    _record_match("random", 3, rec)
    diff = diff_policy(team_order(load_folder(rec)), make_policy("random"), seed=SEED + 7)
    assert diff.compared == 180 and diff.same < diff.compared // 2


def test_replay_cli_json_counts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = tmp_path / "rec"
    _record_match("random", 1, rec)
    capsys.readouterr()
    argv = ["replay", str(rec / "red1.session.jsonl"), "--policy", "random", "--json"]
    assert main([*argv, "--seed", str(SEED)]) == 0
    got = json.loads(capsys.readouterr().out)
    assert (got["simulations"], got["compared"], got["different"]) == (2, 60, 0)


def test_on_a_real_servers_arrival_times_the_gathering_sends_no_fallback(
    transcripts: Path,
) -> None:
    """Our team's recordings of a 700-step game on a real MASSIM server, with the arrival
    time of every perception (spread up to 1.1 s), replayed through the team core on
    those times: waiting as long as the deadline allows, not one fallback; a 60 ms
    window (the old fixed one: 4 s timeout, 35 % reserve, thinking kept 2.54 s) sends
    many."""
    from herdteam.teamcore.team import TimingOptions

    folder = transcripts / "s700-baseline-vs-random"
    if not folder.is_dir():
        pytest.skip(f"{folder} is absent")
    sessions = team_order(load_folder(folder))
    now = diff_policy(sessions, make_policy("baseline"))
    assert now.steps == 6 * 700 and now.fallbacks == 0
    old = diff_policy(sessions, make_policy("baseline"), timing=TimingOptions(think_ms=2540.0))
    assert old.fallbacks >= 5
