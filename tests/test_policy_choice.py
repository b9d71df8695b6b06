"""Choosing another policy on the command line than a team file's (issue 22, item 5): the
team file's ``[policy]`` table gives it the options it takes, and one line names those
left out; a flag the user typed that the policy does not take stays an error."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from herdteam.baseline import BaselinePolicy
from herdteam.cli import main
from herdteam.cli.play import team_policy
from herdteam.learning.team import LearningTeamPolicy
from herdteam.policies import fit_table, option_keys
from herdteam.runtime.teamfile import load_team_file
from herdteam.typedconfig import load_toml
from tests.sync import HANG

ROOT = Path(__file__).resolve().parents[1]
TEAM_2008 = ROOT / "configs" / "team-2008.toml"
NOTE = "herdteam: note: policy baseline takes no options; left out the team file's: "

PLUGIN = """
from herdteam.policy import RandomPolicy

class Fast(RandomPolicy):
    def __init__(self, speed: int = 1) -> None:
        super().__init__()
        self.speed = speed

class Anything(RandomPolicy):
    def __init__(self, **options: object) -> None:
        super().__init__()
        self.options = options
"""


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    (tmp_path / "choicepolicies.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "choicepolicies"


def test_a_policy_without_options_gets_none_of_the_table() -> None:
    table = {"transfer": True, "heuristics": True}
    keep, note = fit_table("baseline", table)
    assert keep == {}
    assert note == "policy baseline takes no options; left out the team file's: " + (
        "heuristics, transfer"
    )


def test_a_policy_gets_the_options_it_takes_and_the_rest_is_named(plugin: str) -> None:
    keep, note = fit_table(f"{plugin}:Fast", {"speed": 3, "transfer": True})
    assert keep == {"speed": 3}
    assert note.endswith("has other options; left out the team file's: transfer")
    # a policy taking **options takes the whole table, and says nothing
    assert fit_table(f"{plugin}:Anything", {"transfer": True}) == ({"transfer": True}, "")
    # the learning team's paper mode takes the contest team's table whole
    assert fit_table("learning-paper", {"transfer": True, "heuristics": False}) == (
        {"transfer": True, "heuristics": False},
        "",
    )


def test_a_policy_file_keeps_its_own_options() -> None:
    path = ROOT / "configs" / "policies" / "learning-notransfer.toml"
    keep, note = fit_table(str(path), {"heuristics": True})
    assert keep == {}
    assert note == (
        f"policy file {path} brings its own options; left out the team file's: heuristics"
    )


def test_the_learning_keys_cover_every_shipped_table() -> None:
    """Too narrow a key list would leave out options silently: every key the shipped
    policy files and team file give the learning team is one it takes."""
    keys = option_keys("learning")
    assert keys is not None and keys == option_keys("learning-paper")
    tables = [load_toml(TEAM_2008)["policy"]]
    tables += [load_toml(p).get("options", {}) for p in (ROOT / "configs" / "policies").glob("*")]
    assert tables[0] and all(set(t) <= keys for t in tables)
    assert {"gamma", "epsilon_start", "contest_lookahead", "qtables", "fresh"} <= keys


def test_team_policy_with_the_bundled_team_file(capsys: pytest.CaptureFixture[str]) -> None:
    team = load_team_file(TEAM_2008)
    assert isinstance(team_policy(team, "baseline", {}), BaselinePolicy)
    assert capsys.readouterr().err == NOTE + "heuristics, transfer\n"
    # the team file's own policy gets its table, silently
    own = team_policy(team, None, {})
    assert isinstance(own, LearningTeamPolicy) and own.config.transfer
    assert team_policy(team, "learning", {"gamma": 0.9}).config.gamma == 0.9  # type: ignore[attr-defined]
    assert capsys.readouterr().err == ""


def test_a_flag_the_chosen_policy_does_not_take_stays_an_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["run", "--team", str(TEAM_2008), "--policy", "baseline", "--gamma", "0.9"]
    assert main([*argv, "--port", "9", "--no-record"]) == 1  # fails before connecting
    err = capsys.readouterr().err
    assert err == "herdteam: error: policy: 'baseline' takes no options (got gamma)\n"


def test_herdteam_run_baseline_with_the_bundled_team_file_plays() -> None:
    from fake_massim.launch import server_result, spawn_server

    server, port = spawn_server("map2008", "--steps", "5", "--only-team", "participant", "--json")
    try:
        team = subprocess.run(
            [
                *(sys.executable, "-m", "herdteam.cli", "run", "--team", str(TEAM_2008)),
                *("--policy", "baseline", "--port", str(port), "--no-record"),
            ],
            capture_output=True,
            text=True,
            timeout=HANG,
        )
        result = server_result(server)
    finally:
        server.kill()
    assert team.returncode == 0, team.stderr
    assert team.stderr.startswith(NOTE + "heuristics, transfer\n")
    assert "Traceback" not in team.stderr
    assert "simulation 0 vs (no opponent): win" in team.stdout
    assert result["steps"] == 5 and result["missed_actions"] == 0
