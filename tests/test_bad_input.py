"""Bad input on the command lines: one line, a non-zero exit, nothing lost, and the
outputs checked before the long work (the game) rather than after it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fake_massim.cli import main as fake_massim_main
from herdteam.cli import main
from herdteam.errors import ConfigError, QTableFileError, ResultsError
from herdteam.learning import knowledge as knowledge_io
from herdteam.policy import RandomPolicy
from herdteam.protocol.messages import SimStart
from herdteam.runtime.teamfile import load_team_file
from herdteam.teamcore.team import TeamCore

ROOT = Path(__file__).resolve().parents[1]
TEAM_2008 = ROOT / "configs" / "team-2008.toml"


def _one_error(err: str, *parts: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("herdteam: error: "), err
    for part in parts:
        assert part in lines[0], lines[0]


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    """A regular file: nothing can be written under it."""
    path = tmp_path / "a-file"
    path.write_text("x")
    return path


# --- outputs checked before the game --------------------------------------------------------


def test_check_writable(tmp_path: Path, a_file: Path) -> None:
    from herdteam.files import check_writable

    check_writable(tmp_path / "new" / "deeper" / "q.npz", "the file")  # folders to be made
    check_writable(tmp_path / "folder", "the folder", folder=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]  # nothing left behind
    with pytest.raises(ResultsError, match="it is a folder"):
        check_writable(tmp_path, "the file")
    with pytest.raises(ResultsError, match="is not a folder"):
        check_writable(a_file / "q.npz", "the file")
    with pytest.raises(ResultsError, match="is not a folder"):
        check_writable(a_file, "the folder", folder=True)


@pytest.mark.parametrize("where", ["under-a-file", "a-folder"])
def test_an_unwritable_save_qtables_fails_before_the_game(
    tmp_path: Path, a_file: Path, where: str, capsys: pytest.CaptureFixture[str]
) -> None:
    target = a_file / "q.npz" if where == "under-a-file" else tmp_path
    argv = ["match", "--steps", "3", "--no-record", "--save-qtables", str(target)]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    assert out == ""  # no game was played
    _one_error(err, "cannot write the Q-table file", str(target))


def test_run_checks_save_qtables_before_connecting(
    a_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--team", str(TEAM_2008), "--port", "1", "--no-record"]
    assert main([*argv, "--save-qtables", str(a_file / "q.npz")]) == 1
    _one_error(capsys.readouterr().err, "cannot write the Q-table file")


def test_a_failed_save_after_the_game_is_one_line(tmp_path: Path, a_file: Path) -> None:
    from herdteam.learning.team import LearningTeamPolicy

    policy = LearningTeamPolicy()
    sim = SimStart("0", "bot", 10, 70, 70, 0, 5, 0, 5)
    policy.start(sim, [f"a{i}" for i in range(6)], np.random.default_rng(0))
    with pytest.raises(QTableFileError, match="cannot write Q-table file"):
        policy.save(a_file / "q.npz")


def test_an_unwritable_record_dir_is_one_line(
    a_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["match", "--steps", "3", "--record-dir", str(a_file)]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    _one_error(err, f"--record-dir {a_file}: cannot make")


def test_an_unwritable_match_view_fails_before_the_game(
    a_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["match", "--steps", "3", "--no-record", "--view", str(a_file / "p.html")]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    _one_error(err, "cannot write the page")


def test_an_unwritable_tournament_view_fails_before_the_games(
    tmp_path: Path, a_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_dir = tmp_path / "league"
    argv = ["tournament", "--policy", "random", "--policy", "baseline", "--seeds", "1"]
    argv += ["--steps", "3", "--jobs", "1", "--out", str(out_dir), "--view", str(a_file)]
    assert main(argv) == 1
    _one_error(capsys.readouterr().err, "cannot write the --view folder")
    assert not out_dir.exists()


# --- seeds, ports, names -----------------------------------------------------------------------


def test_replay_refuses_a_negative_seed(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", "no-such.session.jsonl", "--policy", "learning", "--seed", "-1"]) == 1
    _one_error(capsys.readouterr().err, "--seed -1: seeds are >= 0")


def test_run_refuses_a_negative_seed(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--team", str(TEAM_2008), "--port", "1", "--seed", "-1"]) == 1
    _one_error(capsys.readouterr().err, "--seed -1: seeds are >= 0")


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--seed", "-1"], "--seed -1: seeds are >= 0"),
        (["--episodes", "0"], "--episodes, --trials and --jobs must be >= 1"),
    ],
)
def test_goal_search_refuses_bad_numbers_in_one_line(
    tmp_path: Path, flags: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["experiment", "goal-search", "--episodes", "2", "--trials", "1", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "gs"), *flags]) == 1
    _one_error(capsys.readouterr().err, message)
    assert not (tmp_path / "gs").exists()


@pytest.mark.parametrize("port", ["0", "70000", "-1"])
def test_run_refuses_a_port_out_of_range(port: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--team", str(TEAM_2008), "--port", port, "--no-record"]) == 1
    _one_error(capsys.readouterr().err, f"--port {port}: a server's port is 1-65535")


@pytest.mark.parametrize("name", ["teäm/../x", "../x", "a b", ""])
def test_a_team_name_must_be_a_safe_folder_name(tmp_path: Path, name: str) -> None:
    team = tmp_path / "team.toml"
    team.write_text(
        f'[team]\nname = "{name}"\naccounts = [{{ username = "a1", password = "1" }}]\n',
        encoding="utf-8",
    )
    if not name:  # not given: the account's name without its digits
        assert load_team_file(team).name == "a"
        return
    with pytest.raises(ConfigError, match=r"team\.name: the name"):
        load_team_file(team)
    assert main(["run", "--team", str(team), "--port", "1", "--record-dir", str(tmp_path)]) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["team.toml"]


# --- Q-table files ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_tables(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tables") / "good.npz"
    argv = ["match", "--steps", "3", "--no-record", "--json", "--fresh", "--save-qtables"]
    assert main([*argv, str(path)]) == 0
    return path


def _damaged(good: Path, out: Path, **changes: np.ndarray) -> Path:
    header, arrays = knowledge_io.read_npz(good)
    arrays.update(changes)
    with out.open("wb") as fh:
        knowledge_io.write_npz(fh, header, arrays)
    return out


def test_a_bad_table_at_the_game_start_is_one_line_without_tracebacks(
    good_tables: Path, tmp_path: Path
) -> None:
    bad = _damaged(good_tables, tmp_path / "neg.npz", **{
        "e0.m_at": np.array([0], dtype=np.int32), "e0.m": np.array([-1])
    })
    proc = subprocess.run(
        [sys.executable, "-m", "herdteam.cli", "match", "--steps", "5", "--no-record",
         "--qtables", str(bad)],
        capture_output=True, text=True, timeout=60, cwd=ROOT,
    )
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and "IndexError" not in proc.stderr, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == f"herdteam: error: {bad}: negative visit counts"


class _FailingStart(RandomPolicy):
    def start(self, sim: SimStart, agents: list[str], rng: np.random.Generator) -> None:
        raise QTableFileError("cannot start")


def test_a_policy_that_cannot_start_leaves_no_running_simulation() -> None:
    core = TeamCore(["a1", "a2"], _FailingStart())
    sim = SimStart("0", "bot", 10, 20, 20, 0, 2, 0, 2)
    for agent in ("a1", "a2"):  # the second agent's sim-start fails the same way
        with pytest.raises(QTableFileError):
            core.sim_started(agent, sim)
        assert not core.in_simulation and core.stats.simulations == []


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("text", "not a Q-table file (not an .npz archive)"),
        ("checkpoint", "a training checkpoint (herdteam train"),
        ("nan", "entry 0 holds NaN or infinite Q-values"),
        ("inf", "entry 0 holds NaN or infinite Q-values"),
        ("negative index", "entry 0: visit-count indices out of range"),
        ("negative table", "entry 0: agents' table indices out of range"),
    ],
)
def test_bad_q_table_files_say_what_is_wrong(
    good_tables: Path, tmp_path: Path, kind: str, message: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = tmp_path / "q.npz"
    header, arrays = knowledge_io.read_npz(good_tables)
    q = arrays["e0.q"].copy()
    if kind == "text":
        path.write_text("hello\n")
    elif kind == "checkpoint":  # the header of experiments.training.state's checkpoints
        with path.open("wb") as fh:
            knowledge_io.write_npz(fh, {"kind": "herdteam-train-checkpoint", "version": 1}, {})
    elif kind in ("nan", "inf"):
        q[0, 0, 0, 0] = np.nan if kind == "nan" else np.inf
        _damaged(good_tables, path, **{"e0.q": q})
    elif kind == "negative index":
        _damaged(good_tables, path, **{
            "e0.m_at": np.array([-3], dtype=np.int32), "e0.m": np.array([5])
        })
    else:
        _damaged(good_tables, path, **{"e0.which": -np.ones(6, dtype=np.int16)})
    assert main(["tables", str(path)]) == 1
    _one_error(capsys.readouterr().err, message)


# --- view, python -m herdteam, fake-massim ----------------------------------------------------


@pytest.mark.parametrize("spelling", ["same", "symlink", "relative"])
def test_view_refuses_to_overwrite_its_recording(
    tmp_path: Path, spelling: str, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    recording = tmp_path / "wl.jsonl"
    recording.write_text("recorded\n")
    monkeypatch.chdir(tmp_path)
    out = {"same": str(recording), "relative": "../" + tmp_path.name + "/wl.jsonl"}.get(spelling)
    if out is None:
        (tmp_path / "link.html").symlink_to(recording)
        out = "link.html"
    assert main(["view", str(recording), "-o", out]) == 1
    _one_error(capsys.readouterr().err, "that is the recording itself")
    assert recording.read_text() == "recorded\n"


def test_python_dash_m_herdteam_is_the_cli() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "herdteam", "--version"],
        capture_output=True, text=True, timeout=60, cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("herdteam ")


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--port", "70000"], "--port 70000: a port is 0-65535"),
        (["--port", "-1"], "--port -1: a port is 0-65535"),
        (["--start-wait", "-1"], "--start-wait -1.0: must be a number of seconds >= 0"),
        (["--start-wait", "nan"], "--start-wait nan: must be a number of seconds >= 0"),
        (["--timeout-ms", "0"], "--timeout-ms 0: must be at least 1"),
        (["--timeout-ms", "-5"], "--timeout-ms -5: must be at least 1"),
        (["--world-log", "A_FILE/w.jsonl"], "cannot write the world log"),
    ],
)
def test_fake_massim_checks_its_options_before_serving(
    a_file: Path, flags: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    flags = [f.replace("A_FILE", str(a_file)) for f in flags]
    assert fake_massim_main(["--config", "map2008", "--port", "0", *flags]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fake-massim: error: ") and message in err[0], err
