"""The team runtime over real TCP on 127.0.0.1 against the fake server."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest

from fake_massim.launch import spawn_server
from fake_massim.server import MatchResult, MatchServer, ServerOptions
from herdteam.errors import AuthenticationFailed
from herdteam.policy import RandomPolicy
from herdteam.protocol.messages import Direction, Perception
from herdteam.recording import read_session
from herdteam.replay import summarise
from herdteam.runtime.connection import LinkOptions
from herdteam.runtime.team import TeamRunner, TeamStats, TimingOptions
from herdteam.teamview import TeamView
from tests.massim_client import HOST, small_config
from tests.sync import HANG, wait_until

ROOT = Path(__file__).resolve().parents[1]


class BlockingPolicy(RandomPolicy):
    """Overruns any budget on chosen steps: blocks until the test releases it (so it is
    late by construction, not by a sleep assumed longer than the budget)."""

    name = "blocking"

    def __init__(self, block_steps: set[int], release: threading.Event) -> None:
        super().__init__()
        self.block_steps = block_steps
        self.release = release

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        step = next(iter(perceptions.values())).step
        if step in self.block_steps:
            self.release.wait(HANG)
        return super().act(view, perceptions)


def runner_for(config: Any, team: int, port: int, policy: Any = None, **kw: Any) -> TeamRunner:
    accounts = [(a.username, a.password) for a in config.teams[team].accounts]
    return TeamRunner(
        accounts,
        policy or RandomPolicy(),
        LinkOptions(host=HOST, port=port, backoff_initial=0.05),
        **kw,
    )


async def play(
    config: Any, make_runners: Any, during: Any = None, **server_opts: Any
) -> tuple[MatchResult, list[TeamStats]]:
    server = MatchServer(config, ServerOptions(host=HOST, port=0, **server_opts))
    port = await server.start()
    runners = make_runners(port)
    task = asyncio.create_task(server.run())
    team_tasks = [asyncio.create_task(r.run()) for r in runners]
    if during is not None:
        await during(server)
    result = await asyncio.wait_for(task, 60)
    stats = await asyncio.wait_for(asyncio.gather(*team_tasks), 30)
    return result, list(stats)


def test_whole_match_of_two_teams_with_recordings(tmp_path: Path) -> None:
    config = small_config(steps=25, team_size=3)
    rec = tmp_path / "rec"

    result, (ours, theirs) = asyncio.run(
        play(
            config,
            lambda port: [
                runner_for(config, 0, port, record_dir=rec),
                runner_for(config, 1, port, seed=1),
            ],
        )
    )
    assert result.steps == 25 and result.missed_actions == 0
    assert ours.steps == 25 and ours.decisions == 25 and ours.fallbacks == 0
    assert [s.result for s in ours.simulations] in (["win"], ["lose"], ["draw"])
    files = sorted(rec.glob("*.session.jsonl"))
    assert [f.name for f in files] == [f"red{i}.session.jsonl" for i in (1, 2, 3)]
    summary = summarise(read_session(files[0]))
    assert summary.steps == 25 and summary.errors == 0 and summary.byes == 1
    assert all(line.action for line in summary.step_lines)


def test_dropped_connection_reconnects_and_keeps_playing() -> None:
    config = small_config(steps=400, team_size=2, teams=1, step_timeout_ms=500, grace_ms=50)

    async def during(server: MatchServer) -> None:
        while server.result.steps < 8:
            await asyncio.sleep(0.005)
        assert server.drop("red2")

    result, (stats,) = asyncio.run(play(config, lambda port: [runner_for(config, 0, port)], during))
    assert stats.reconnects >= 1
    assert result.logins == 3
    assert result.steps == 400
    # at most a couple of steps are lost around the drop; the agent acts again after
    assert result.missed_actions <= 3
    assert [s.result for s in stats.simulations] == ["win"]


def test_policy_overrun_sends_fallbacks_in_time() -> None:
    # The 2008 timeout; with safety 0.5 the budget (1.5 s) ends 2.5 s before the deadline,
    # so a loaded machine's late wake-up cannot make a fallback miss it. Grace 0: the
    # deadline is the real one.
    config = small_config(steps=12, team_size=2, teams=1, step_timeout_ms=4000, grace_ms=0)
    release = threading.Event()
    policy = BlockingPolicy({3, 4}, release)

    async def during(server: MatchServer) -> None:
        # the decision of step 3 stays busy until the server has played step 4 (ended by
        # the fallbacks, or by its timeout if none came)
        while server.result.steps < 5:
            await asyncio.sleep(0.005)
        release.set()

    try:
        result, (stats,) = asyncio.run(
            play(
                config,
                lambda port: [
                    runner_for(config, 0, port, policy, timing=TimingOptions(safety=0.5))
                ],
                during,
            )
        )
    finally:
        release.set()
    assert stats.fallbacks >= 2  # the overrun step and the one after, while it still thinks
    assert result.missed_actions == 0  # every fallback arrived before the deadline
    assert result.steps == 12


def test_wrong_password_is_a_clear_error() -> None:
    config = small_config(steps=3, team_size=1, teams=1)

    async def main() -> None:
        server = MatchServer(config, ServerOptions(host=HOST, port=0, start_wait=2.0))
        port = await server.start()
        runner = TeamRunner([("red1", "wrong")], RandomPolicy(), LinkOptions(host=HOST, port=port))
        try:
            await asyncio.wait_for(runner.run(), 20)
        finally:
            await server.close()

    with pytest.raises(AuthenticationFailed) as info:
        asyncio.run(main())
    assert "red1" in str(info.value)


def _team_file(tmp_path: Path, password: str) -> Path:
    path = tmp_path / "team.toml"
    accs = ",\n".join(f'  {{ username = "red{i}", password = "{password or i}" }}' for i in (1, 2))
    path.write_text(f'[team]\npolicy = "random"\naccounts = [\n{accs}\n]\n')
    return path


def _config_file(tmp_path: Path, steps: int) -> Path:
    path = tmp_path / "world.toml"
    path.write_text(
        f'name = "tiny"\nsteps = {steps}\np_distort = 0.0\n'
        '[map]\nkind = "random"\nwidth = 20\nheight = 20\ncows = 5\nobstacles = 4\n'
        "corral_width = 4\ncorral_height = 4\n"
        '[[teams]]\nname = "red"\nagents = 2\n'
    )
    return path


@pytest.mark.parametrize("password", ["", "wrong"])
def test_herdteam_run_against_a_separate_fake_massim(tmp_path: Path, password: str) -> None:
    server, port = spawn_server(
        str(_config_file(tmp_path, 15)),
        "--json",
        "--start-wait",
        "20",
    )
    try:
        team = subprocess.run(
            [
                sys.executable,
                "-m",
                "herdteam.cli",
                "run",
                "--team",
                str(_team_file(tmp_path, password)),
                "--port",
                str(port),
                "--json",
                "--record-dir",
                str(tmp_path / "runs"),
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        if password == "wrong":
            assert team.returncode == 1
            assert "red1" in team.stderr and "Traceback" not in team.stderr
            server.kill()
            return
        out, _ = server.communicate(timeout=30)
    finally:
        server.kill()
    assert team.returncode == 0, team.stderr
    stats = json.loads(team.stdout)
    assert stats["steps"] == 15 and stats["simulations"][0]["result"] == "win"
    assert json.loads(out)["steps"] == 15
    assert len(list((tmp_path / "runs").glob("*/*.session.jsonl"))) == 2


def test_herdteam_match_json() -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "herdteam.cli",
            "match",
            "--steps",
            "30",
            "--policy",
            "random",
            "--opponent",
            "random",
            "--json",
            "--no-record",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["steps"] == 30 and out["winner"] in ("ours", "theirs", "draw")
    assert set(out["score"]) == {"ours", "theirs"}
    for key in ("steps_per_second", "missed_deadlines", "reconnects"):
        assert key in out
    assert out["missed_deadlines"] == 0


def test_run_with_the_2008_team_file_against_the_real_config(transcripts: Path) -> None:
    xml = transcripts.parent / "reference" / "massim2008-conf" / "serverconfig.xml"
    server, port = spawn_server(
        str(xml),
        "--steps",
        "20",
        "--only-team",
        "participant",
        "--json",
    )
    try:
        team = subprocess.run(
            [
                sys.executable,
                "-m",
                "herdteam.cli",
                "run",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--team",
                str(ROOT / "configs" / "team-2008.toml"),
                "--no-record",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        out, _ = server.communicate(timeout=30)
    finally:
        server.kill()
    assert team.returncode == 0, team.stderr
    assert "simulation 0 vs (no opponent): win" in team.stdout
    summary = json.loads(out)
    assert summary["steps"] == 20 and summary["missed_by_team"]["participant"] == 0
    assert list(summary["scores"]) == ["participant"]


def test_run_against_nothing_is_a_clear_error(tmp_path: Path) -> None:
    import socket

    with socket.socket() as s:  # a free port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]

    async def main() -> None:
        runner = TeamRunner(
            [("red1", "1")],
            RandomPolicy(),
            LinkOptions(host=HOST, port=port, give_up_after=0.5, backoff_initial=0.05),
        )
        await asyncio.wait_for(runner.run(), 20)

    from herdteam.errors import ConnectError

    with pytest.raises(ConnectError) as info:
        asyncio.run(main())
    assert f"127.0.0.1:{port}" in str(info.value)


def test_ctrl_c_stops_cleanly_and_keeps_the_recordings(tmp_path: Path) -> None:
    import signal

    server, port = spawn_server(str(_config_file(tmp_path, 100000)), "--json")
    try:
        team = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "herdteam.cli",
                "run",
                "--team",
                str(_team_file(tmp_path, "")),
                "--port",
                str(port),
                "--record-dir",
                str(tmp_path / "runs"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        recordings: list[Path] = []

        def some_steps_recorded() -> bool:
            nonlocal recordings
            recordings = sorted((tmp_path / "runs").glob("*/*.session.jsonl"))
            return len(recordings) == 2 and all(p.stat().st_size > 20_000 for p in recordings)

        try:
            wait_until(some_steps_recorded, "both agents' recordings past 20 kB", proc=team)
            sent = time.monotonic()
            team.send_signal(signal.SIGINT)
            _, err = team.communicate(timeout=30)
            stopped_after = time.monotonic() - sent
        finally:
            team.kill()  # a team that ignored Ctrl-C must not outlive the test
    finally:
        server.kill()
        server.communicate()
    assert team.returncode == 130
    assert "Traceback" not in err and "interrupted" in err
    # about 0.15 s on a quiet machine; the bound leaves room for a loaded CI
    assert stopped_after < 5.0
    for path in recordings:
        summary = summarise(read_session(path))
        assert summary.steps > 0 and summary.errors == 0


_SELF_INTERRUPT = """
import asyncio, os, signal, sys
from fake_massim.server import MatchServer, ServerOptions
from herdteam.policy import RandomPolicy
from herdteam.runtime.connection import LinkOptions
from herdteam.cli.play import run_interruptible
from herdteam.runtime.team import TeamRunner
from tests.massim_client import small_config

class Interrupting(RandomPolicy):
    def act(self, view, perceptions):
        step = next(iter(perceptions.values())).step
        if step == int(sys.argv[1]):
            os.kill(os.getpid(), signal.SIGINT)  # lands while the loop waits for this result
        return super().act(view, perceptions)

async def main():
    config = small_config(steps=100000, team_size=2, teams=1)
    server = MatchServer(config, ServerOptions(host="127.0.0.1", port=0))
    port = await server.start()
    runner = TeamRunner([("red1", "1"), ("red2", "2")], Interrupting(),
                        LinkOptions(host="127.0.0.1", port=port))
    asyncio.create_task(server.run())
    try:
        await run_interruptible(runner)
    finally:
        print("steps", runner.stats.steps, flush=True)

try:
    asyncio.run(main())
except KeyboardInterrupt:
    sys.exit(130)
"""


@pytest.mark.parametrize("step", [0, 3, 17])
def test_ctrl_c_while_the_policy_returns_stops_the_team_at_once(step: int) -> None:
    """SIGINT lands in the worker thread just as the policy's result comes back: on 3.11
    a task cancellation there can be swallowed by asyncio.wait_for, and the team played on
    (the flaky Ctrl-C test). The stop flag cannot be lost."""
    proc = subprocess.run(
        [sys.executable, "-c", _SELF_INTERRUPT, str(step)],
        capture_output=True,
        text=True,
        timeout=30,
        cwd=ROOT,
    )
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr
    played = int(proc.stdout.split("steps")[1])
    assert step + 1 <= played <= step + 3  # stopped right there, not 100,000 steps later


def test_the_heap_is_frozen_once_a_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """After each simulation's first decision the worker collects and freezes the heap
    (so a full collection never walks the world and the tables inside a decision); not
    after the others."""
    frozen: list[int] = []
    monkeypatch.setattr(
        "herdteam.runtime.team.freeze_heap", lambda: frozen.append(threading.get_ident())
    )
    config = small_config(steps=12, team_size=2, teams=1, simulations=2)
    result, (stats,) = asyncio.run(play(config, lambda port: [runner_for(config, 0, port)]))
    assert len(result.simulations) == 2 and stats.decisions == 24
    assert len(frozen) == 2
    assert threading.get_ident() not in frozen  # in the worker, not the event loop
