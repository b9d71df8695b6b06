"""The goal search's open arms: the no-sharing twin of the faithful method, the ablations
of [2], the D_th x K sweep and the statistics the report is built from."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from herdteam.cli import main
from herdteam.errors import ConfigError
from herdteam.experiments.goalsearch import report, runner
from herdteam.experiments.goalsearch.config import GoalSearchConfig, Rect
from herdteam.experiments.goalsearch.configfile import load_config
from herdteam.experiments.goalsearch.env import GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.methods import Method, make_team, run_method_trial
from herdteam.experiments.goalsearch.plots import config_of
from herdteam.experiments.goalsearch.proposed import AreaQTeam
from herdteam.experiments.goalsearch.ref2 import Ref2Team
from herdteam.experiments.goalsearch.sweep import (
    Sweep,
    SweepAxis,
    load_sweep,
    parse_sweep,
    read_sweep_marker,
)
from herdteam.stats import holm_adjust, mean_ci

ROOT = Path(__file__).resolve().parents[1]
SWEEP_FILE = ROOT / "configs" / "goalsearch-ref2-sweep.toml"


def _shared_world(n_agents: int = 3) -> GoalSearchConfig:
    """One area, starts side by side below a near goal: sharing changes what agents do."""
    starts = (
        Rect(120.0, 20.0, 130.0, 30.0),
        Rect(145.0, 20.0, 155.0, 30.0),
        Rect(170.0, 20.0, 180.0, 30.0),
    )[:n_agents]
    cfg = GoalSearchConfig()
    env = dataclasses.replace(
        cfg.env,
        max_steps=150,
        goal=Rect(140.0, 60.0, 160.0, 80.0),
        areas=(Rect(0.0, 0.0, 300.0, 300.0),),
        starts=starts,
    )
    return dataclasses.replace(cfg, env=env)


def _team(method: Method, cfg: GoalSearchConfig) -> object:
    rs = RandomStream(np.random.default_rng(0))
    return make_team(method, GoalSearchEnv(cfg.env), cfg, rs)


# -- independent-faithful --------------------------------------------------------------------


def test_the_new_methods_exist_with_their_parents_sections() -> None:
    assert Method("independent-faithful") is Method.INDEPENDENT_FAITHFUL
    assert Method("ref2-no-replay") is Method.REF2_NO_REPLAY
    assert Method("ref2-no-sharing") is Method.REF2_NO_SHARING
    assert Method.INDEPENDENT_FAITHFUL.config_sections == Method.PROPOSED_FAITHFUL.config_sections
    assert Method.REF2_NO_REPLAY.config_sections == Method.REF2.config_sections
    assert Method.REF2_NO_SHARING.config_sections == Method.REF2.config_sections
    assert len({m.label for m in Method}) == len(Method)


def test_independent_faithful_is_proposed_faithful_without_the_merge() -> None:
    cfg = GoalSearchConfig()
    twin = _team(Method.INDEPENDENT_FAITHFUL, cfg)
    faithful = _team(Method.PROPOSED_FAITHFUL, cfg)
    assert isinstance(twin, AreaQTeam) and isinstance(faithful, AreaQTeam)
    assert (twin.share, faithful.share) == (False, True)
    # everything else as the faithful method: one-step, flat initial values, same state
    assert twin.lam == faithful.lam == 0.0
    assert twin.q == faithful.q
    assert all(v == cfg.learning.q_init for table in twin.q[0] for row in table for v in row)
    assert (twin.alpha, twin.gamma) == (faithful.alpha, faithful.gamma)
    assert twin.state.n_states == faithful.state.n_states
    assert (twin.state.a, twin.state.d) == (faithful.state.a, faithful.state.d)
    assert twin.trace_episodes == faithful.trace_episodes == 0
    # and unlike the options' no-sharing arm, no heading prior and no traces
    indep = _team(Method.INDEPENDENT, cfg)
    assert isinstance(indep, AreaQTeam) and indep.lam > 0 and indep.q != twin.q


def test_independent_faithful_changes_only_the_sharing() -> None:
    # with one agent there is nobody to share with: the two methods are the same run
    alone = _shared_world(n_agents=1)
    a = run_method_trial(Method.INDEPENDENT_FAITHFUL, alone, 4, base_seed=3, trial=0)
    b = run_method_trial(Method.PROPOSED_FAITHFUL, alone, 4, base_seed=3, trial=0)
    assert a == b
    # three agents in one area: the merge changes the course of the same seeded trial
    cfg = _shared_world()
    runs = [run_method_trial(Method.INDEPENDENT_FAITHFUL, cfg, 3, 5, t) for t in range(3)]
    shared = [run_method_trial(Method.PROPOSED_FAITHFUL, cfg, 3, 5, t) for t in range(3)]
    assert runs != shared
    assert runs == [run_method_trial(Method.INDEPENDENT_FAITHFUL, cfg, 3, 5, t) for t in range(3)]


# -- the ablations of [2] --------------------------------------------------------------------


def test_ref2_ablations_change_one_setting_each() -> None:
    cfg = GoalSearchConfig()
    full, no_replay, no_share = (
        _team(m, cfg) for m in (Method.REF2, Method.REF2_NO_REPLAY, Method.REF2_NO_SHARING)
    )
    assert isinstance(full, Ref2Team) and isinstance(no_replay, Ref2Team)
    assert isinstance(no_share, Ref2Team)
    assert full.cfg.replay_steps > 0 and full.cfg.share
    assert no_replay.cfg == dataclasses.replace(full.cfg, replay_steps=0)
    assert no_share.cfg == dataclasses.replace(full.cfg, share=False)


def test_ref2_ablations_are_ref2_with_the_setting_off() -> None:
    cfg = _shared_world()
    off = dataclasses.replace(cfg, ref2=dataclasses.replace(cfg.ref2, replay_steps=0))
    assert run_method_trial(Method.REF2_NO_REPLAY, cfg, 3, 5, 1) == run_method_trial(
        Method.REF2, off, 3, 5, 1
    )
    alone = dataclasses.replace(cfg, ref2=dataclasses.replace(cfg.ref2, share=False))
    no_share = run_method_trial(Method.REF2_NO_SHARING, cfg, 3, 5, 1)
    assert no_share == run_method_trial(Method.REF2, alone, 3, 5, 1)
    assert no_share != run_method_trial(Method.REF2, cfg, 3, 5, 1)


def test_without_sharing_no_pair_is_ever_fused() -> None:
    cfg = _shared_world()
    rs = RandomStream(np.random.default_rng(1))
    env = GoalSearchEnv(cfg.env)
    team = make_team(Method.REF2_NO_SHARING, env, cfg, rs)
    assert isinstance(team, Ref2Team)
    from herdteam.experiments.goalsearch.trial import run_trial

    run_trial(env, team, cfg.learning, 2, rs)
    assert team.shared_pairs == 0 and all(not f for f in team.fused)
    assert any(team.models)  # the agents did learn their own models


# -- the sweep -------------------------------------------------------------------------------


def test_the_sweep_file_brackets_our_assumed_values() -> None:
    sweep = load_sweep(SWEEP_FILE)
    axes = {a.key: a.values for a in sweep.axes}
    base = GoalSearchConfig().ref2
    assert set(axes) == {"dist_threshold", "replay_steps"}
    assert all(a.section == "ref2" for a in sweep.axes)
    assert len(axes["dist_threshold"]) >= 3 and len(axes["replay_steps"]) >= 3
    for key, ours in (("dist_threshold", base.dist_threshold), ("replay_steps", base.replay_steps)):
        assert min(axes[key]) < ours < max(axes[key]) and ours in axes[key]


def test_the_sweep_config_round_trips() -> None:
    sweep = load_sweep(SWEEP_FILE)
    import tomllib

    again = parse_sweep(tomllib.loads(sweep.to_toml()), "round trip")
    assert again == sweep
    assert parse_sweep(json.loads(json.dumps(sweep.to_dict())), "json") == sweep
    mixed = Sweep(
        (
            SweepAxis("ref2", "replay_start", ("current", "random")),
            SweepAxis("env", "slip_prob", (0.0, 0.25)),
            SweepAxis("ref2", "share", (True, False)),
        )
    )
    assert parse_sweep(tomllib.loads(mixed.to_toml()), "mixed") == mixed


def test_sweep_points_change_only_their_settings() -> None:
    base = GoalSearchConfig()
    points = load_sweep(SWEEP_FILE).points(base)
    sweep = load_sweep(SWEEP_FILE)
    assert len(points) == math.prod(len(a.values) for a in sweep.axes)
    assert len({p.name for p in points}) == len(points)
    first = points[0]
    assert first.name == "dist_threshold=0.1,replay_steps=5"
    assert first.config.ref2 == dataclasses.replace(base.ref2, dist_threshold=0.1, replay_steps=5)
    for p in points:
        assert (p.config.env, p.config.learning, p.config.proposed) == (
            base.env,
            base.learning,
            base.proposed,
        )
        assert p.config.ref2.dist_threshold == p.value("dist_threshold")
    assert sum(p.config == base for p in points) == 1  # our default is one of the points


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("", "at least one"),
        ("[[axis]]\nsection = 'nope'\nkey = 'x'\nvalues = [1]\n", "section must be"),
        ("[[axis]]\nsection = 'ref2'\nkey = 'typo'\nvalues = [1]\n", "scalar setting"),
        ("[[axis]]\nsection = 'env'\nkey = 'goal'\nvalues = [1]\n", "scalar setting"),
        ("[[axis]]\nsection = 'ref2'\nkey = 'replay_steps'\nvalues = [1.5]\n", "integer"),
        ("[[axis]]\nsection = 'ref2'\nkey = 'replay_steps'\nvalues = []\n", "non-empty"),
        ("[[axis]]\nsection = 'ref2'\nkey = 'replay_steps'\nvalues = [2, 2]\n", "repeat"),
        ("[[axis]]\nsection = 'ref2'\nkey = 'replay_start'\nvalues = ['later']\n", "one of"),
        ("[[axis]]\nsection='ref2'\nkey='cell'\nvalues=[1]\nstep=2\n", "unknown key"),
        ("grid = 1\n", "unknown key"),
    ],
)
def test_bad_sweep_files_are_config_errors(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=words):
        load_sweep(path)


def test_a_point_the_config_cannot_use_is_named() -> None:
    sweep = Sweep((SweepAxis("ref2", "share_weight", (0.5, 2.0)),))
    with pytest.raises(ConfigError, match=r"share_weight=2\.0.*share_weight"):
        sweep.points(GoalSearchConfig())


TINY = "[env]\nmax_steps = 40\ngoal = [140.0, 60.0, 160.0, 80.0]\n"
SMALL_SWEEP = (
    "[[axis]]\nsection = 'ref2'\nkey = 'dist_threshold'\nvalues = [0.1, 0.3]\n"
    "[[axis]]\nsection = 'ref2'\nkey = 'replay_steps'\nvalues = [0, 10]\n"
)


def _sweep_cli(tmp_path: Path, *extra: str) -> int:
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "sweep.toml").write_text(SMALL_SWEEP)
    return main(
        [
            "experiment",
            "goal-search",
            "--method",
            "ref2",
            "--episodes",
            "3",
            "--trials",
            "2",
            "--no-progress",
            "--config",
            str(tmp_path / "tiny.toml"),
            "--sweep",
            str(tmp_path / "sweep.toml"),
            "--out",
            str(tmp_path / "out"),
            *extra,
        ]
    )


def test_sweep_cli_runs_each_point_into_its_folder(tmp_path: Path) -> None:
    assert _sweep_cli(tmp_path, "--point", "dist_threshold=0.3,replay_steps=0") == 0
    out = tmp_path / "out"
    sweep, names = read_sweep_marker(out)
    assert sweep == load_sweep(tmp_path / "sweep.toml") and len(names) == 4
    done = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert done == ["dist_threshold=0.3,replay_steps=0"]
    summary = json.loads((out / done[0] / "ref2-steps.json").read_text())
    stored = config_of(summary)  # a point's config survives the result files
    assert (stored.ref2.dist_threshold, stored.ref2.replay_steps) == (0.3, 0)
    assert stored.env.max_steps == 40
    assert _sweep_cli(tmp_path) == 0  # then the rest
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(names)
    base = load_config(tmp_path / "tiny.toml")
    cells = report.load_sweep_cells(out, base, Method.REF2)
    assert [c.runs is not None for c in cells] == [True] * 4
    assert report.default_cell(cells, base) is cells[3]
    text = report.sweep_markdown(cells, base)
    assert "| dist_threshold \\ replay_steps | 0 | 10 |" in text
    assert "**" in text  # the default point (0.3, 10) is marked
    pytest.importorskip("matplotlib")
    figure = report.plot_sweep(cells, tmp_path / "sweep.png")
    assert figure is not None and figure.stat().st_size > 1000


def test_sweep_cli_rejects_unknown_points(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _sweep_cli(tmp_path, "--point", "dist_threshold=9,replay_steps=0") == 1
    err = capsys.readouterr().err
    assert "not a point of" in err and err.count("\n") == 1
    code = main(["experiment", "goal-search", "--point", "x", "--out", str(tmp_path / "o")])
    assert code == 1
    assert "--point needs --sweep" in capsys.readouterr().err


# -- statistics and report -------------------------------------------------------------------


def _runs(method: Method, values: list[list[float]]) -> report.MethodRuns:
    """Trials of a fake one-agent method: ``values[t]`` is trial t's steps per episode."""
    arr = np.asarray(values, dtype=np.float64)[:, None, :]
    return report.MethodRuns(method, arr, [1.0] * len(values), [2.0] * len(values))


def test_windows_and_episodes_read_the_right_trials() -> None:
    r = _runs(Method.REF2, [[10, 20, 30], [30, 40, 50]])
    assert r.at_episode(0, 2) == [20.0, 40.0]
    assert r.window(0, 2, 3) == [25.0, 45.0]
    assert r.window(None, 1, 1) == [10.0, 30.0]


def test_comparison_table_has_intervals_differences_and_p_values() -> None:
    scipy_stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(4)
    a_vals = rng.normal(100.0, 10.0, size=(40, 500)).tolist()
    b_vals = rng.normal(130.0, 10.0, size=(40, 500)).tolist()
    a, b = _runs(Method.PROPOSED_FAITHFUL, a_vals), _runs(Method.INDEPENDENT_FAITHFUL, b_vals)
    text = report.comparison_markdown(a, b)
    row = next(line for line in text.splitlines() if line.startswith("| 1 | 32 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    va, vb = a.at_episode(0, 32), b.at_episode(0, 32)
    ci = mean_ci(va)
    assert cells[2] == f"{ci.mean:.0f} [{ci.low:.0f}, {ci.high:.0f}]"
    assert cells[4] == f"{np.mean(vb) - np.mean(va):+.0f}"
    p = scipy_stats.ttest_ind(vb, va, equal_var=False).pvalue
    assert cells[5] == report.fmt_p(p)
    assert float(cells[7]) > 1.0  # 3 standard deviations apart
    # Holm over the table's rows: the last row's adjusted p from all raw p-values
    rows = [r for r in text.splitlines() if r.startswith("| ") and r[2].isdigit()]
    raw = [
        scipy_stats.ttest_ind(b.window(ag, lo, hi), a.window(ag, lo, hi), equal_var=False).pvalue
        for _, ag, (lo, hi) in report._rows(a)
    ]
    assert len(rows) == len(raw)
    last = [c.strip() for c in rows[-1].strip("|").split("|")]
    assert last[6] == report.fmt_p(holm_adjust(raw)[-1])
    assert "| 1 | mean 401-500 |" in text and "| 1 | mean 1-50 |" in text


def test_holm_adjustment() -> None:
    assert holm_adjust([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm_adjust([0.5, 0.001]) == pytest.approx([0.5, 0.002])
    assert holm_adjust([]) == []


def test_trial_files_record_their_compute_time(tmp_path: Path) -> None:
    (tmp_path / "tiny.toml").write_text(TINY)
    argv = ["experiment", "goal-search", "--method", "independent-faithful", "--episodes", "3"]
    argv += ["--trials", "2", "--no-progress", "--config", str(tmp_path / "tiny.toml")]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 0
    record = json.loads(
        runner.trial_path(tmp_path / "out", Method.INDEPENDENT_FAITHFUL, 1).read_text()
    )
    assert record["cpu_seconds"] >= 0 and record["wall_seconds"] >= record["cpu_seconds"] / 2
    runs = report.load_runs(tmp_path / "out", Method.INDEPENDENT_FAITHFUL)
    assert runs is not None and runs.trials == 2 and len(runs.cpu_seconds) == 2
    assert "| independent-faithful | 2 |" in report.runs_markdown([runs])


def test_report_script_fills_every_block_of_the_doc(tmp_path: Path) -> None:
    import subprocess
    import sys

    (tmp_path / "tiny.toml").write_text(TINY)
    common = ["--episodes", "3", "--trials", "2", "--no-progress"]
    common += ["--config", str(tmp_path / "tiny.toml")]
    for m in ("proposed-faithful", "independent-faithful", "ref2", "ref2-no-replay"):
        argv = ["experiment", "goal-search", "--method", m, *common]
        assert main([*argv, "--out", str(tmp_path / "main")]) == 0
    doc = tmp_path / "goalsearch.md"
    doc.write_text((ROOT / "docs" / "goalsearch.md").read_text())
    args = ["--main", str(tmp_path / "main"), "--sweep", str(tmp_path / "none")]
    script = ROOT / "scripts" / "goalsearch_report.py"
    done = subprocess.run(
        [sys.executable, str(script), *args, "--doc", str(doc)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    text = doc.read_text()
    assert "| proposed-faithful | independent-faithful | difference | Welch p | Holm p |" in text
    assert "**ref2 vs ref2-no-replay**" in text
    assert (
        "**ref2 vs ref2-no-sharing** (incremental model learning [2] / [2] without sharing)"
        ": not run yet (ref2-no-sharing)." in text
    )
    assert "**proposed vs independent**" in text and "not run yet (proposed, independent)" in text
    assert "(the sweep has not been run yet)" in text
    assert "| independent-faithful | 2 |" in text  # the compute-time block
    assert text.count("<!-- BEGIN") == text.count("<!-- END")
    # proposed and independent are missing: Tables 4-6 keep their columns, and it says so
    block = "<!-- BEGIN goalsearch-tables -->"
    before = (ROOT / "docs" / "goalsearch.md").read_text()
    end = "<!-- END goalsearch-tables -->"
    assert text.split(block)[1].split(end)[0] == before.split(block)[1].split(end)[0]
    assert "goalsearch-tables left as it is: no results for proposed, independent" in done.stderr


def test_report_script_without_the_main_folder_keeps_the_method_blocks(tmp_path: Path) -> None:
    import subprocess
    import sys

    doc = tmp_path / "goalsearch.md"
    before = (ROOT / "docs" / "goalsearch.md").read_text()
    doc.write_text(before)
    args = ["--main", str(tmp_path / "absent"), "--sweep", str(tmp_path / "none")]
    script = ROOT / "scripts" / "goalsearch_report.py"
    done = subprocess.run(
        [sys.executable, str(script), *args, "--doc", str(doc)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "no such folder" in done.stderr
    text = doc.read_text()

    def block(t: str, name: str) -> str:
        return t.split(f"<!-- BEGIN {name} -->")[1].split(f"<!-- END {name} -->")[0]

    for name in ("tables", "sharing", "ablations", "runs"):
        assert block(text, f"goalsearch-{name}") == block(before, f"goalsearch-{name}")
    assert block(text, "goalsearch-sweep").strip() == "(the sweep has not been run yet)"
    assert block(text, "goalsearch-sweep-runs").strip() == "(no sweep point has been run yet)"
