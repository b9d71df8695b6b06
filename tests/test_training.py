"""herdteam train: plans, exact resume, complete-or-absent checkpoints, evaluation
independent of --jobs, reproducible files, the merge of a round's learners."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from herdteam.cli import main
from herdteam.errors import ConfigError, ResultsError
from herdteam.experiments.training import report
from herdteam.experiments.training.games import draw_games
from herdteam.experiments.training.merge import merge_tables
from herdteam.experiments.training.plan import Plan, load_plan
from herdteam.experiments.training.state import CHECKPOINT, load_checkpoint
from herdteam.experiments.training.trainer import TABLES, TrainOptions, train
from herdteam.learning import knowledge
from herdteam.learning.knowledge import TableSet
from herdteam.progress import StatusLine

ROOT = Path(__file__).resolve().parents[1]

TINY = """
games = 4
steps = 40
seed = 11
learners = 2
checkpoint_every = 2

[epsilon]
start = 0.4
end = 0.1
decay_steps = 200
contest = 0.05

[[maps]]
config = "map2008"
weight = 2
[[maps]]
config = "contest70"

[[opponents]]
policy = "baseline"
[[opponents]]
policy = "random"
[[opponents]]
policy = "snapshot"

[snapshots]
every = 2
keep = 2

[evaluation]
every = 2
seeds = 1
opponents = ["random"]
maps = ["map2008"]
"""

PROVENANCE = {"saved_by": "test", "command": "herdteam train --plan tiny.toml"}


def _plan(tmp_path: Path, text: str = TINY, name: str = "tiny.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny plan's file (one path, so every command line run of it records the same)."""
    return _plan(tmp_path_factory.mktemp("plan"))


@pytest.fixture(scope="module")
def whole(tiny: Path) -> Path:
    """An uninterrupted run of the tiny plan (in this process, jobs 1)."""
    out = tiny.parent / "whole"
    _train(load_plan(tiny), out)
    return out


@pytest.fixture(scope="module")
def whole_cli(tiny: Path) -> Path:
    """An uninterrupted run of the tiny plan through the command line."""
    out = tiny.parent / "whole-cli"
    assert main(["train", "--plan", str(tiny), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    return out


def _train(plan: Plan, out: Path, *, jobs: int = 1, resume: bool = False) -> Path:
    options = TrainOptions(out, jobs=jobs, resume=resume, show_progress=False,
                           provenance=PROVENANCE)
    return train(plan, options).tables


def _same_learner(digest: str, a: Path, b: Path) -> None:
    one, two = (load_checkpoint(p / CHECKPOINT, digest) for p in (a, b))
    assert one.games_done == two.games_done
    assert one.knowledge.trained_steps == two.knowledge.trained_steps
    assert one.rng.bit_generator.state == two.rng.bit_generator.state
    assert set(one.knowledge.entries) == set(two.knowledge.entries)
    for key, t in one.knowledge.entries.items():
        assert np.array_equal(t.q, two.knowledge.entries[key].q)  # exact float64
        assert np.array_equal(t.m, two.knowledge.entries[key].m)


# --- plans -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("games = 4", "games = 0"), "games: must be >= 1, got 0"),
        (("seed = 11", "seed = 11\ngamez = 3"), "unknown key(s) 'gamez'"),
        (('policy = "random"', 'policy = "nobody"'), "opponents[1].policy: policy: unknown"),
        (('config = "contest70"', 'config = "nowhere.toml"'), "maps[1].config: nowhere.toml"),
        (("weight = 2", "weight = -1"), "maps[0].weight: must be > 0, got -1.0"),
        (("[snapshots]", "[learner]\ngamma = 2.0\n[snapshots]"), "learner.gamma: must be in"),
        (("[snapshots]", "[learner]\nqtables = 'q.npz'\n[snapshots]"), "learner.qtables:"),
        (("checkpoint_every = 2", "checkpoint_every = 3"), "checkpoint_every: 3 is not a mult"),
        (("end = 0.1", "end = 0.9"), "epsilon.end: must not exceed epsilon.start"),
        (('opponents = ["random"]', 'opponents = "random"'), "evaluation.opponents: must be a"),
        (("steps = 40", "steps = [40"), "not valid TOML"),
        (
            ("seed = 11", 'seed = 11\ncorral = "west"'),
            "corral: must be one of 'both', 'first', 'second', got 'west'",
        ),
    ],
)
def test_bad_plan_is_one_line_naming_the_key(
    change: tuple[str, str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = _plan(tmp_path, TINY.replace(*change, 1))
    assert main(["train", "--plan", str(plan), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("herdteam: error: "), err
    assert message in err and str(plan) in err
    assert not (tmp_path / "out").exists()  # nothing written for a bad plan


def test_bad_command_line_values_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = str(_plan(tmp_path))
    assert main(["train", "--plan", plan, "--games", "3", "--out", str(tmp_path / "o")]) == 1
    assert "--games: 3 is not a multiple of learners (2)" in capsys.readouterr().err
    assert main(["train", "--plan", plan, "--jobs", "0"]) == 1
    assert "--jobs 0: at least one" in capsys.readouterr().err


def test_a_plan_s_corral_keeps_the_learner_on_one_side(tmp_path: Path) -> None:
    """``corral = "second"``: every game from the map's second corral; the default
    alternates, and leaves the plan's identity (its checkpoints, its tables' provenance)
    as it was before the key."""
    both = load_plan(_plan(tmp_path))
    text = TINY.replace("seed = 11", 'seed = 11\ncorral = "second"')
    second = load_plan(_plan(tmp_path, text, "second.toml"))
    rng = np.random.default_rng(0)
    assert [g.side for g in draw_games(both, rng, 0, 4, 0)] == [0, 1, 0, 1]
    assert [g.side for g in draw_games(second, rng, 0, 4, 0)] == [1, 1, 1, 1]
    assert "corral" not in both.identity()["plan"] and second.digest() != both.digest()


def test_the_bundled_plan_loads_and_names_its_maps() -> None:
    plan = load_plan("train-contest")
    assert [m.label for m in plan.maps] == ["map2008", "contest70", "contest100"]
    assert plan.doc.steps == 700 and plan.snapshots_used
    assert load_plan(ROOT / "configs" / "train-contest.toml").digest() == plan.digest()
    # the shipped tables were trained before the end game and with settling 4 deep: the
    # plan keeps both as they were, for the learner and its snapshots alike, so it still
    # makes them (docs/learning.md)
    for played in (plan.learner, plan.contest):
        assert (played.contest.endgame_pace, played.contest.keep_steps) == (0, 0)
        assert played.contest.settle_depth == 4


def test_the_plan_trains_the_learning_policy_s_mode_unless_it_says_otherwise(
    tmp_path: Path,
) -> None:
    from herdteam.learning.config import PlayMode

    text = (ROOT / "configs" / "train-contest.toml").read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if not line.startswith("mode =")]
    plan = tmp_path / "plan.toml"

    def learner_mode(*mode: str) -> PlayMode:
        at = next(i for i, x in enumerate(lines) if x.startswith("[learner]")) + 1
        plan.write_text("\n".join([*lines[:at], *mode, *lines[at:]]) + "\n", encoding="utf-8")
        return load_plan(plan).learner.mode

    assert learner_mode() is PlayMode.CONTEST  # no mode: as the `learning` policy plays
    assert learner_mode('mode = "paper"') is PlayMode.PAPER
    with pytest.raises(ConfigError, match=r"learner\.mode"):
        learner_mode('mode = "x"')


# --- training, resume, checkpoints -------------------------------------------------------


def test_training_writes_tables_curve_and_games(whole: Path) -> None:
    shipped = knowledge.load(whole / TABLES)
    assert shipped.contest_epsilon == 0.05 and shipped.trained_steps == 4 * 40
    assert shipped.provenance["command"] == PROVENANCE["command"]
    assert shipped.provenance["plan"]["text"] == TINY
    assert shipped.provenance["seeds"]["trainer"] == 11
    assert shipped.visited() > 0  # it learned something
    rows = (whole / "training.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 and rows[0].startswith("game,map,side,opponent")
    assert {r.split(",")[2] for r in rows[1:]} == {"0", "1"}  # both corral sides
    opponents = {r.split(",")[3] for r in rows[1:]}
    assert any(o.startswith("snapshot@") for o in opponents)  # a frozen copy of the learner
    curve = (whole / "curve.csv").read_text().splitlines()
    assert [c.split(",")[0] for c in curve[1:]] == ["0", "2", "4"]  # every 2 games, and 0
    evaluation = (whole / "evaluation.csv").read_text().splitlines()
    assert len(evaluation) == 1 + 3 * 2  # 3 evaluations x 1 seed x 2 sides


def test_resumed_run_ends_with_the_same_tables_as_an_uninterrupted_one(
    tiny: Path, whole: Path, tmp_path: Path
) -> None:
    plan = load_plan(tiny)
    _train(plan.with_games(2), tmp_path / "parts")
    assert load_checkpoint(tmp_path / "parts" / CHECKPOINT, plan.digest()).games_done == 2
    parts = _train(plan, tmp_path / "parts", resume=True)
    assert (whole / TABLES).read_bytes() == parts.read_bytes()
    _same_learner(plan.digest(), whole, tmp_path / "parts")
    for name in ("training.csv", "evaluation.csv", "curve.csv"):
        assert (whole / name).read_text() == (tmp_path / "parts" / name).read_text()


def test_a_checkpoint_is_not_overwritten_without_resume_nor_resumed_by_another_plan(
    tiny: Path, tmp_path: Path
) -> None:
    plan = load_plan(tiny)
    _train(plan.with_games(2), tmp_path / "out")
    with pytest.raises(ResultsError, match="--resume to continue it"):
        _train(plan, tmp_path / "out")
    other = load_plan(_plan(tmp_path, TINY.replace("seed = 11", "seed = 12"), "other.toml"))
    with pytest.raises(ResultsError, match="written by another plan"):
        _train(other, tmp_path / "out", resume=True)
    made, now = "a" * 40, "b" * 40
    train(plan.with_games(2), TrainOptions(tmp_path / "code", show_progress=False,
                                           provenance={"git_commit": made}))
    with pytest.raises(ResultsError, match="made by the code of commit aaaaaaa, this is bbbbb"):
        train(plan, TrainOptions(tmp_path / "code", resume=True, show_progress=False,
                                 provenance={"git_commit": now}))


def test_a_tiny_plan_trained_twice_gives_identical_files(
    tiny: Path, whole_cli: Path, tmp_path: Path
) -> None:
    again = tmp_path / "again"
    assert main(["train", "--plan", str(tiny), "--out", str(again), "--jobs", "1",
                 "--quiet"]) == 0
    assert (whole_cli / TABLES).read_bytes() == (again / TABLES).read_bytes()
    meta = knowledge.read_header(again / TABLES)["provenance"]
    assert meta["command"] == f"herdteam train --plan {tiny}"  # no --out, --jobs
    assert meta["git_commit"] is None or len(meta["git_commit"]) == 40


_KILL_MID_WRITE = """
import os, signal, sys
from herdteam.learning import knowledge
from herdteam.experiments.training import state
real, calls = knowledge.write_npz, [0]
def dying(fh, header, arrays):
    if header.get("kind") == state.KIND:
        calls[0] += 1
        if calls[0] == 2:  # the second checkpoint: half its arrays, then killed
            names = list(arrays)
            real(fh, header, {n: arrays[n] for n in names[: len(names) // 2]})
            fh.flush()
            os.kill(os.getpid(), signal.SIGKILL)
    real(fh, header, arrays)
knowledge.write_npz = dying
from herdteam.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _cli(*args: str, code: str | None = None) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-c", code] if code else [sys.executable, "-m", "herdteam.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=300, cwd=ROOT)


@pytest.mark.slow
def test_a_checkpoint_killed_mid_write_leaves_the_previous_one(
    tiny: Path, whole_cli: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    args = ["train", "--plan", str(tiny), "--out", str(out), "--jobs", "1", "--quiet"]
    killed = _cli(*args, code=_KILL_MID_WRITE)
    assert killed.returncode == -signal.SIGKILL
    assert list(out.glob(".checkpoint.npz.*.tmp"))  # the half-written one, never renamed
    digest = load_plan(tiny).digest()
    assert load_checkpoint(out / CHECKPOINT, digest).games_done == 2  # the first, whole
    assert _cli(*args, "--resume").returncode == 0
    assert not list(out.glob(".*.tmp"))  # cleaned up by the resumed run
    assert (out / TABLES).read_bytes() == (whole_cli / TABLES).read_bytes()


@pytest.mark.slow
def test_a_run_resumed_between_evaluations_adds_none(tmp_path: Path) -> None:
    """Killed after the checkpoint of game 2 with evaluations due at 0 and 4 only, the
    resumed run's curve is the uninterrupted run's: no evaluation at the resume point."""
    plan = _plan(tmp_path, TINY.replace("every = 2\nseeds", "every = 4\nseeds"))
    out, whole = tmp_path / "out", tmp_path / "whole"
    args = ["train", "--plan", str(plan), "--jobs", "1", "--quiet"]
    assert _cli(*args, "--out", str(out), code=_KILL_MID_WRITE).returncode == -signal.SIGKILL
    assert load_checkpoint(out / CHECKPOINT, load_plan(plan).digest()).games_done == 2
    assert _cli(*args, "--out", str(out), "--resume").returncode == 0
    assert _cli(*args, "--out", str(whole)).returncode == 0
    for name in ("evaluation.csv", "curve.csv", "training.csv"):
        assert (out / name).read_text() == (whole / name).read_text(), name
    games = {line.split(",")[0] for line in (out / "evaluation.csv").read_text().splitlines()[1:]}
    assert games == {"0", "4"}


@pytest.mark.slow
def test_killed_at_random_moments_the_checkpoint_is_whole_or_absent(tmp_path: Path) -> None:
    longer = TINY.replace("games = 4", "games = 8").replace("every = 2\nseeds", "every = 4\nseeds")
    plan = _plan(tmp_path, longer)
    digest = load_plan(plan).digest()
    out = tmp_path / "out"
    args = [sys.executable, "-m", "herdteam.cli", "train", "--plan", str(plan), "--out",
            str(out), "--jobs", "1", "--quiet", "--resume"]
    rng = np.random.default_rng(3)
    kills = 0
    for _ in range(3):  # killed three times at random moments, then left to finish
        proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            proc.wait(timeout=float(rng.uniform(1.5, 5.0)))
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
            kills += 1
        if (out / CHECKPOINT).exists():
            load_checkpoint(out / CHECKPOINT, digest)  # whole: loads, or this raises
    assert kills >= 1
    assert subprocess.run(args, cwd=ROOT, capture_output=True, timeout=300).returncode == 0
    whole = tmp_path / "whole"
    assert _cli("train", "--plan", str(plan), "--out", str(whole), "--quiet").returncode == 0
    assert (out / TABLES).read_bytes() == (whole / TABLES).read_bytes()


@pytest.mark.slow
def test_evaluation_and_tables_do_not_depend_on_jobs(
    tiny: Path, whole: Path, tmp_path: Path
) -> None:
    two = _train(load_plan(tiny), tmp_path / "two", jobs=2)
    for name in ("evaluation.csv", "training.csv"):
        assert (whole / name).read_text() == (tmp_path / "two" / name).read_text()
    assert (whole / TABLES).read_bytes() == two.read_bytes()


def test_progress_line_shows_games_win_rate_and_cows(tiny: Path, tmp_path: Path) -> None:
    import io

    plan = load_plan(tiny).with_games(2)
    stream = io.StringIO()
    line = StatusLine(stream, tty=False, plain_interval=0.0)
    options = TrainOptions(tmp_path / "out", jobs=1, provenance=PROVENANCE)
    summary = train(plan, options, line)
    text = stream.getvalue()
    assert "train 2/2 games, last 2: won " in text
    assert "cows " in text and "epsilon " in text
    assert "evaluation after 2 games: random won" in text
    assert summary.games == 2 and summary.played == 2


def test_without_matplotlib_the_curve_is_csv_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    point = report.CurvePoint(0, 0, "random", 2, 1, 0, 1, 0.5, 3.0, 1.0)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    note = report.plot_curve(tmp_path, [point], "t")
    assert "matplotlib is not installed" in note and not (tmp_path / report.CURVE_PNG).exists()


def test_curve_png_is_drawn_with_matplotlib(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    points = [report.CurvePoint(g, g * 700, "baseline", 4, g // 10, 0, 4 - g // 10,
                                g / 40, 5.0 + g, 20.0 - g) for g in (0, 10, 20)]
    assert report.plot_curve(tmp_path, points, "t").startswith("wrote")
    assert (tmp_path / report.CURVE_PNG).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- the merge of a round ----------------------------------------------------------------


def test_one_learner_per_round_takes_its_game_as_it_is() -> None:
    rng = np.random.default_rng(0)
    game = TableSet(rng.normal(size=(2, 1, 3, 2)), rng.integers(0, 5, size=(2, 1, 3, 2)))
    assert merge_tables(None, [game]) is game


def test_a_round_of_learners_is_merged_by_the_visits_each_added() -> None:
    shape = (2, 1, 2, 1)  # 2 agents, 1 behaviour, 2 states, 1 action
    start = TableSet(np.zeros(shape), np.zeros(shape, dtype=np.int64))
    start.m[0, 0, 0, 0] = 4
    start.q[:, 0, 0, 0] = 1.0
    a, b = start.copy(), start.copy()
    a.q[0, 0, 0, 0], a.m[0, 0, 0, 0] = 3.0, 4 + 1  # agent 0, state 0: one more visit
    b.q[0, 0, 0, 0], b.m[0, 0, 0, 0] = 0.0, 4 + 3  # three more
    b.q[1, 0, 1, 0], b.m[1, 0, 1, 0] = 2.0, 1  # agent 1, state 1: only in game b
    b.q[0, 0, 1, 0] = 2.0  # agent 0 took agent 1's value through the transfer
    merged = merge_tables(start, [a, b])
    assert merged.q[0, 0, 0, 0] == pytest.approx((3.0 * 1 + 0.0 * 3) / 4)  # Eq. 5, added M
    assert merged.m[0, 0, 0, 0] == 4 + 1 + 3
    assert merged.q[1, 0, 1, 0] == 2.0 and merged.m[1, 0, 1, 0] == 1
    assert merged.q[0, 0, 1, 0] == 2.0  # the team's visit, not game a's untouched 0
    assert merged.q[1, 0, 0, 0] == 1.0  # nobody's: as the games left it
    with pytest.raises(ValueError, match="lost visits"):
        merge_tables(a, [start, b])

