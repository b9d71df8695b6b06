"""The open policy registry: import paths, the herdteam.policies entry points of an
installed distribution, policy files, where each command takes them, and bad input."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from herdteam.cli import main
from herdteam.errors import ConfigError
from herdteam.policies import (
    POLICIES,
    choose_policy,
    make_policy,
    policy_names,
    policy_spec,
)
from herdteam.policy import RandomPolicy

MODULE = '''
from herdteam.policy import RandomPolicy

class Mine(RandomPolicy):
    """Random moves, with an option."""

    def __init__(self, speed: int = 1) -> None:
        super().__init__()
        self.speed = speed
        self.name = f"mine{speed}"

def make_mine(speed: int = 5) -> Mine:
    return Mine(speed)

class NotAPolicy:
    def act(self, view, perceptions):
        return {}

class NoName(RandomPolicy):
    name = 7

INSTANCE = Mine()
CONST = 3
'''


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A module of policies on sys.path, plus an installed distribution (a dist-info
    folder beside it, which importlib.metadata finds) registering entry points."""
    (tmp_path / "tinypolicies.py").write_text(MODULE)
    (tmp_path / "explodes.py").write_text("raise RuntimeError('boom at import')\n")
    dist = tmp_path / "tinypolicies-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: tinypolicies\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        textwrap.dedent(
            """
            [herdteam.policies]
            tiny = tinypolicies:Mine
            tinyfast = tinypolicies:make_mine
            broken = tinypolicies_gone:Mine
            random = tinypolicies:Mine
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_an_import_path_with_options(plugin: Path) -> None:
    policy = make_policy("tinypolicies:Mine", {"speed": 3})
    assert policy.name == "mine3" and policy.speed == 3  # type: ignore[attr-defined]
    assert make_policy("tinypolicies:make_mine").name == "mine5"  # a function that makes one
    spec = policy_spec("tinypolicies:Mine")
    assert spec.name == "Mine" and spec.policy == "tinypolicies:Mine" and not spec.source


def test_installed_names_from_entry_points(plugin: Path) -> None:
    names = policy_names()
    assert names[: len(POLICIES)] == list(POLICIES)
    assert {"tiny", "tinyfast", "broken"} <= set(names)
    assert make_policy("tiny", {"speed": 2}).name == "mine2"
    assert make_policy("tinyfast").name == "mine5"
    # a shipped name is not taken over by a package
    assert isinstance(make_policy("random"), RandomPolicy)
    assert type(make_policy("random")) is RandomPolicy


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("broken", "entry point tinypolicies_gone:Mine (herdteam.policies, from tinypolicies) "
         "failed to load: ModuleNotFoundError"),
        ("nosuchmodule:Thing", "no module named 'nosuchmodule'"),
        ("tinypolicies:Missing", "tinypolicies has no 'Missing'"),
        ("tinypolicies:NotAPolicy", "class NotAPolicy is not a policy (it has no start, end"),
        ("tinypolicies:NoName", "not a policy (it has no name string"),
        ("tinypolicies:INSTANCE", "is a policy object, not a class"),
        ("tinypolicies:CONST", "a int, not a policy class"),
        ("explodes:Policy", "importing explodes failed: RuntimeError: boom at import"),
        ("nope", "unknown policy 'nope' (known: random, baseline, learning"),
    ],
)
def test_bad_policies_are_one_line_errors(plugin: Path, name: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        make_policy(name)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_bad_options_for_an_imported_class(plugin: Path) -> None:
    with pytest.raises(ConfigError, match=r"making it \(colour\) failed: TypeError: .*colour"):
        make_policy("tinypolicies:Mine", {"colour": "red"})


def test_policy_files_name_any_policy(plugin: Path, tmp_path: Path) -> None:
    path = tmp_path / "fast.toml"
    path.write_text('policy = "tinypolicies:Mine"\n[options]\nspeed = 4\n')
    spec = policy_spec(str(path))
    assert (spec.name, spec.policy, spec.options, spec.source) == (
        "fast", "tinypolicies:Mine", {"speed": 4}, str(path)
    )
    assert spec.build().name == "mine4"
    # a team file's [policy] table goes to a policy named in it, a file brings its own
    assert choose_policy("tinypolicies:Mine", {"speed": 6}).name == "mine6"
    assert choose_policy(str(path), {"speed": 6}).name == "mine4"
    assert choose_policy(str(path), {"speed": 6}, {"speed": 9}).name == "mine9"  # flags win
    path.write_text('policy = "tinypolicies:Mine"\n[options]\ncolour = 4\n')
    with pytest.raises(ConfigError, match=r"^.*fast\.toml: policy 'tinypolicies:Mine': making"):
        policy_spec(str(path))


def _json_line(out: str) -> dict[str, object]:
    return json.loads(out.strip().splitlines()[-1])  # type: ignore[no-any-return]


@pytest.mark.slow
def test_match_and_replay_take_import_paths_and_entry_points(
    plugin: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    runs = tmp_path / "runs"
    argv = ["match", "--policy", "tinypolicies:Mine", "--opponent", "tiny", "--steps", "8",
            "--json", "--record-dir", str(runs)]
    assert main(argv) == 0
    out = _json_line(capsys.readouterr().out)
    assert out["steps"] == 8 and out["policy"] == "tinypolicies:Mine"
    assert out["opponent"] == "tiny"
    folder = next(p for p in runs.iterdir() if p.name.endswith("participant"))
    assert main(["replay", str(folder), "--policy", "tinypolicies:Mine", "--json"]) == 0
    diff = _json_line(capsys.readouterr().out)
    # the same class and seed replays to the live actions
    assert diff["policy"] == "mine1" and diff["compared"] == diff["same"] == 8 * 6


def test_tournament_takes_import_paths(
    plugin: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["tournament", "--policy", "tinypolicies:Mine", "--policy", "tiny", "--seeds", "1",
            "--steps", "5", "--jobs", "1", "--out", str(tmp_path / "out"), "--json"]
    assert main(argv) == 0
    league = json.loads(capsys.readouterr().out)
    text = json.dumps(league)
    assert '"Mine"' in text and '"tiny"' in text


@pytest.mark.parametrize(
    "argv",
    [
        ["match", "--policy", "nosuchmodule:Thing", "--steps", "3", "--no-record"],
        ["match", "--opponent", "tinypolicies:NotAPolicy", "--steps", "3", "--no-record"],
        ["replay", "anything.jsonl", "--policy", "broken"],
        ["tournament", "--policy", "tinypolicies:CONST", "--policy", "random", "--seeds", "1"],
        ["check-policy", "tinypolicies:Missing"],
        ["run", "--team", "team-2008", "--policy", "explodes:P", "--no-record"],
    ],
)
def test_commands_say_one_line_for_a_bad_policy(
    plugin: Path, argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.startswith("herdteam: error: policy") or "policy '" in err
    assert err.count("\n") == 1, err
