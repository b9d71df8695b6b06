"""Bad input to the experiment, league and training commands: one line, a non-zero exit,
nothing lost (the findings of a bad-input sweep, each with its fix's test)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from herdteam.cli import main
from herdteam.experiments.training.state import CHECKPOINT
from herdteam.learning import knowledge

from .test_goalsearch_runner import TINY as GOAL_TINY
from .test_training import TINY as TRAIN_TINY
from .test_transfer_study import TINY as STUDY_TINY

Capture = pytest.CaptureFixture[str]
HERDING = ["experiment", "herding", "--steps", "20", "--seeds", "1", "--jobs", "1"]


def _one_line_error(capsys: Capture, *words: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("herdteam: error: "), err
    for w in words:
        assert w in err, err
    return err


def _herding(out: Path, *extra: str) -> int:
    return main([*HERDING, "--out", str(out), *extra])


def _study(tmp_path: Path, out: Path, *extra: str) -> int:
    design = tmp_path / "tiny-study.toml"
    design.write_text(STUDY_TINY)
    base = ["experiment", "transfer-study", "--design", str(design), "--no-plots"]
    return main([*base, "--jobs", "1", "--out", str(out), *extra])


def _goal_search(out: Path, tmp_path: Path, *extra: str) -> int:
    cfg = tmp_path / "tiny-goal.toml"
    cfg.write_text(GOAL_TINY)
    argv = ["experiment", "goal-search", "--episodes", "2", "--trials", "1", "--no-progress",
            "--config", str(cfg), "--out", str(out), *extra]
    return main(argv)


# --- 1. an --out that cannot be written -------------------------------------------------


@pytest.mark.parametrize("kind", ["herding", "goal-search", "transfer-study"])
def test_an_unwritable_out_is_one_line(kind: str, tmp_path: Path, capsys: Capture) -> None:
    precious = tmp_path / "precious.txt"
    precious.write_text("keep")
    run = {
        "herding": lambda out: _herding(out),
        "goal-search": lambda out: _goal_search(out, tmp_path),
        "transfer-study": lambda out: _study(tmp_path, out),
    }[kind]
    assert run(precious) == 1
    _one_line_error(capsys, "not a folder")
    assert precious.read_text() == "keep"
    if Path("/proc").is_dir():
        assert run(Path("/proc/nope")) == 1
        _one_line_error(capsys, "/proc/nope: cannot write there")


# --- 2. damaged results files -----------------------------------------------------------


@pytest.mark.parametrize(
    ("content", "words"),
    [("[]", "not herding experiment results"), ('{"kind": "herding"}', "damaged herding results")],
)
@pytest.mark.parametrize("command", [["experiment", "compare"], ["plot"]])
def test_damaged_herding_results_are_one_line(
    command: list[str], content: str, words: str, tmp_path: Path, capsys: Capture
) -> None:
    (tmp_path / "results.json").write_text(content)
    assert main([*command, str(tmp_path)]) == 1
    _one_line_error(capsys, "results.json", words)


def test_plot_names_a_damaged_seed_curve(tmp_path: Path, capsys: Capture) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "h"
    assert _herding(out) == 0
    curve = out / "s1-ss2-transfer-heur" / "seed0.csv"
    curve.write_text("step\n0\n1\n")
    capsys.readouterr()
    assert main(["plot", str(out)]) == 1
    _one_line_error(capsys, str(curve), "damaged success curve")
    curve.write_text("step,success\n0,1.0\n")  # cut short
    assert main(["plot", str(out)]) == 1
    _one_line_error(capsys, str(curve), "1 steps, the results' games have 20")


def test_damaged_goal_search_files(tmp_path: Path, capsys: Capture) -> None:
    out = tmp_path / "gs"
    assert _goal_search(out, tmp_path) == 0
    # a damaged trial is played again, as any trial that does not fit
    trial = out / "trials" / "proposed" / "trial-000.json"
    trial.write_text("[1, 2]")
    assert _goal_search(out, tmp_path) == 0
    assert isinstance(json.loads(trial.read_text()), dict)
    summary = out / "proposed-steps.json"
    summary.write_text("{not json")
    capsys.readouterr()
    assert main(["plot", str(out)]) == 1
    _one_line_error(capsys, str(summary), "unreadable")
    summary.write_text("[]")
    assert main(["plot", str(out)]) == 1
    _one_line_error(capsys, str(summary), "damaged goal-search summary")
    (out / "goalsearch.json").write_text("{")
    assert main(["plot", str(out)]) == 1
    err = _one_line_error(capsys, str(out / "goalsearch.json"), "unreadable")
    assert "results.json" not in err


# --- 3. a broken policy in a league -----------------------------------------------------

BROKEN = '''
from herdteam.policy import TeamPolicy


class Crashy(TeamPolicy):
    name = "crashy"

    def start(self, sim, agents, rng):
        pass

    def act(self, view, perceptions):
        raise RuntimeError("boom")

    def end(self, score):
        pass


class Nothing(Crashy):
    def act(self, view, perceptions):
        return None


class Sideways(Crashy):
    def act(self, view, perceptions):
        return {a: "sideways" for a in perceptions}
'''


@pytest.mark.parametrize("tcp", [False, True])
@pytest.mark.parametrize(
    ("policy", "words"),
    [
        ("Crashy", "act raised RuntimeError: boom"),
        ("Nothing", "act returned a NoneType, not a mapping"),
        ("Sideways", "'sideways' is not a Direction"),
    ],
)
def test_a_broken_policy_ends_the_league_naming_it(
    policy: str, words: str, tcp: bool, tmp_path: Path, capsys: Capture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    (tmp_path / "brokenpol.py").write_text(BROKEN)
    monkeypatch.syspath_prepend(str(tmp_path))
    argv = ["tournament", "--policy", f"brokenpol:{policy}", "--policy", "random",
            "--seeds", "1", "--steps", "5", "--jobs", "1", "--out", str(tmp_path / "out")]
    assert main([*argv, *(["--tcp"] if tcp else [])]) == 1
    err = capsys.readouterr().err.splitlines()
    # over TCP the team core logs its fallbacks first; the error is the last line
    assert err[-1].startswith(f"herdteam: error: policy {policy} in {policy} vs random")
    assert words in err[-1]
    assert not list((tmp_path / "out").rglob("*.json"))  # no game recorded as played


# --- 4. a hand-damaged training checkpoint ----------------------------------------------


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A training run of 4 games (its checkpoint), to copy and damage."""
    folder = tmp_path_factory.mktemp("train")
    (folder / "tiny.toml").write_text(TRAIN_TINY)
    out = folder / "out"
    argv = ["train", "--plan", str(folder / "tiny.toml"), "--games", "4", "--jobs", "1",
            "--quiet", "--out", str(out)]
    assert main(argv) == 0
    return out / CHECKPOINT


def _resume(checkpoint: Path, out: Path, games: int) -> int:
    plan = checkpoint.parent.parent / "tiny.toml"
    return main(["train", "--plan", str(plan), "--games", str(games), "--resume", "--quiet",
                 "--jobs", "1", "--out", str(out)])


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("rng", -1, "damaged training checkpoint (Python integer -1 out of bounds"),
        ("games_done", -4, "games_done -4, but 4 training games recorded"),
        ("games_done", 1000, "games_done 1000, but 4 training games recorded"),
    ],
)
def test_a_damaged_checkpoint_is_refused(
    field: str, value: int, words: str, checkpoint: Path, tmp_path: Path, capsys: Capture
) -> None:
    header, arrays = knowledge.read_npz(checkpoint)
    if field == "rng":
        header["rng"]["state"]["state"] = value
    else:
        header[field] = value
    with (tmp_path / CHECKPOINT).open("wb") as fh:
        knowledge.write_npz(fh, header, arrays)
    assert _resume(checkpoint, tmp_path, 8) == 1
    _one_line_error(capsys, str(tmp_path / CHECKPOINT), words)


def test_a_checkpoint_of_more_games_than_the_plan_is_refused(
    checkpoint: Path, tmp_path: Path, capsys: Capture
) -> None:
    (tmp_path / CHECKPOINT).write_bytes(checkpoint.read_bytes())
    assert _resume(checkpoint, tmp_path, 2) == 1
    _one_line_error(capsys, "4 games done, more than the plan's 2; --games 4 or more")


def test_resume_without_a_checkpoint_says_it_starts_fresh(
    checkpoint: Path, tmp_path: Path, capsys: Capture
) -> None:
    assert _resume(checkpoint, tmp_path / "fresh", 2) == 0
    err = capsys.readouterr().err
    assert "no checkpoint to resume; training from the start" in err


# --- 5, 6. --steps and --seeds of herding -----------------------------------------------


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--steps", "99999999999999", "--batch", "1"], "99999999999999: from 1 to 1,000,000"),
        (["--seeds", "0"], "--seeds 0: at least one"),
        (["--seeds", "-1"], "--seeds -1: at least one"),
    ],
)
def test_herding_refuses_bad_steps_and_seeds(
    flags: list[str], words: str, tmp_path: Path, capsys: Capture
) -> None:
    assert _herding(tmp_path / "h", *flags) == 1
    _one_line_error(capsys, words)
    assert not (tmp_path / "h").exists()


def test_a_study_s_steps_have_the_same_bound(tmp_path: Path, capsys: Capture) -> None:
    assert _study(tmp_path, tmp_path / "ts", "--steps", "2000000") == 1
    _one_line_error(capsys, "--steps 2000000: from 10 to 1,000,000")


# --- 7, 8. folders of one kind of run, and of one design --------------------------------


def test_report_only_reads_the_study_s_own_design(tmp_path: Path, capsys: Capture) -> None:
    out = tmp_path / "ts"
    assert _study(tmp_path, out) == 0
    results = json.loads((out / "results.json").read_text())
    capsys.readouterr()
    # no --design: the folder's, not the bundled one
    assert main(["experiment", "transfer-study", "--report-only", "--no-plots",
                 "--out", str(out)]) == 0
    assert json.loads((out / "results.json").read_text()) == results
    assert "12 games in the design (report only" in capsys.readouterr().out
    # a --steps that makes another design is refused, and nothing is rewritten
    assert main(["experiment", "transfer-study", "--report-only", "--no-plots",
                 "--steps", "50", "--out", str(out)]) == 1
    _one_line_error(capsys, "holds a study of another design")
    assert json.loads((out / "results.json").read_text()) == results


def test_experiments_do_not_overwrite_each_other(tmp_path: Path, capsys: Capture) -> None:
    herding, study, goal = tmp_path / "h", tmp_path / "ts", tmp_path / "gs"
    assert _herding(herding) == 0
    assert _study(tmp_path, study) == 0
    assert _goal_search(goal, tmp_path) == 0
    capsys.readouterr()
    files = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert _herding(study) == 1
    _one_line_error(capsys, "holds a transfer study, not herding results")
    assert _herding(goal) == 1
    _one_line_error(capsys, "holds goal-search results")
    for extra in ([], ["--resume"]):
        assert _study(tmp_path, herding, *extra) == 1
        _one_line_error(capsys, "holds herding results, not a transfer study")
    assert _goal_search(herding, tmp_path) == 1
    _one_line_error(capsys, "holds herding results, not goal-search results")
    # the same experiment of other settings: the same file names, so refused too
    assert _herding(herding, "--variant", "tuned") == 1
    _one_line_error(capsys, "holds herding results of --steps 20 --variant paper --corral sw, "
                    "not --steps 20 --variant tuned")
    assert _herding(herding, "--steps", "30") == 1
    _one_line_error(capsys, "not --steps 30")
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == files
    # the same settings go on as before (resume: nothing to play)
    assert _herding(herding) == 0
