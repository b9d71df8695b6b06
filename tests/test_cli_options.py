"""Every learning-policy option is settable from ``run``, ``match`` and the team file."""

from __future__ import annotations

from pathlib import Path

import pytest

from herdteam.cli import main


def _team_file(tmp_path: Path, policy_table: str) -> Path:
    path = tmp_path / "team.toml"
    path.write_text(
        '[team]\npolicy = "learning"\naccounts = [{ username = "a1", password = "1" }]\n'
        f"[policy]\n{policy_table}\n"
    )
    return path


@pytest.mark.parametrize(
    "flags",
    [
        ["--gamma", "0.9"],
        ["--credit", "team"],
        ["--no-shaping"],
        ["--shaping-weight", "2"],
        ["--haql", "0.5"],
        ["--epsilon-start", "0.3"],
    ],
)
def test_documented_flags_are_accepted_by_match(flags: list[str], tmp_path: Path) -> None:
    qtables = tmp_path / "q.npz"
    argv = ["match", "--steps", "3", "--json", "--no-record", "--save-qtables", str(qtables)]
    assert main([*argv, *flags]) == 0
    assert qtables.exists()  # the flag reached the learning policy: it saved its tables


def test_a_bad_flag_value_reaches_the_policy_and_is_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["match", "--steps", "3", "--no-record", "--gamma", "2"]) == 1
    assert "policy.gamma" in capsys.readouterr().err


def test_options_for_a_policy_without_options_are_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["match", "--steps", "3", "--no-record", "--policy", "random", "--gamma", "0.9"]
    assert main(argv) == 1
    assert "'random' takes no options" in capsys.readouterr().err


def test_run_takes_the_team_file_policy_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    team = _team_file(tmp_path, "gamma = 2.0")
    assert main(["run", "--team", str(team), "--port", "1", "--no-record"]) == 1
    assert "policy.gamma: must be in [0, 1), got 2.0" in capsys.readouterr().err


def test_run_flags_override_the_team_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    team = _team_file(tmp_path, "gamma = 0.5")
    assert main(["run", "--team", str(team), "--port", "1", "--no-record", "--gamma", "3"]) == 1
    assert "got 3.0" in capsys.readouterr().err
