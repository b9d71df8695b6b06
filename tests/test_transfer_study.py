"""The transfer study (herdteam experiment transfer-study): design, games, statistics."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from herdteam.cli import main
from herdteam.errors import ConfigError
from herdteam.experiments.transfer.design import (
    Arm,
    Corral,
    Scoring,
    load_design,
    parse_design,
)
from herdteam.experiments.transfer.study import StudyGame, games, play_game
from herdteam.stats import hedges_g, holm_adjust, paired_t, welch_diff_ci, welch_t

TINY = """
seeds = 2
gate = 3
arms = ["off", "eq5", "gated"]
[base]
steps = 40
[epsilon.default]
start = 0.5
end = 0.05
decay_steps = 100
[vary]
steps = [60]
agents = [3]
"""


def _tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_bundled_design_cells_and_shared_games() -> None:
    design = load_design()
    keys = [c.key for c in design.cells()]
    assert keys[0] == "base" and "heuristics=off" in keys and "variant=tuned" in keys
    assert {"state_space=1", "agents=3", "scoring=protocol2008", "epsilon=fast"} <= set(keys)
    assert design.arms == (Arm.OFF, Arm.EQ5, Arm.GATED) and design.seeds >= 10
    # the budget cells share the base point's games: one line, its longest budget
    all_games = games(design)
    budgets = [c.setting.steps for c in design.cells() if c.factor in (None, "steps")]
    base_games = [g for g in all_games if g.setting.line == design.base.line]
    assert {g.steps for g in base_games} == {max(budgets)}
    lines = {c.setting.line for c in design.cells()}
    assert len(all_games) == len(lines) * len(design.arms) * design.seeds
    # line by line: the base point's games come first, every seed of them
    assert all(g.setting.line == design.base.line for g in all_games[: len(base_games)])


def test_overrides_scale_the_budget_factor() -> None:
    design = parse_design({"base": {"steps": 5000}, "vary": {"steps": [10000, 20000]}}, "x")
    small = design.with_overrides(seeds=3, steps=100)
    assert small.seeds == 3 and small.base.steps == 100 and small.vary["steps"] == (200, 400)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"vary": {"colour": [1]}}, "vary.colour: not a factor"),
        ({"vary": {"agents": ["six"]}}, "must be an integer"),
        ({"base": {"scoring": "fifa"}}, "must be one of"),
        ({"base": {"epsilon": "slow"}}, "'slow' is not defined"),
        ({"epsilon": {"fast": {"start": 2}}}, "epsilon.fast.start"),
        ({"arms": ["eq5"]}, "needs 'off'"),
        ({"arms": ["off", "bogus"]}, "'bogus' is not one of"),
        ({"seeds": 1}, "seeds: an integer of at least 2"),
        ({"sede": 3}, "unknown key(s) 'sede'"),
        ({"base": {"steps": 2}}, "base.steps"),
    ],
)
def test_bad_designs_are_one_line_errors(data: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_design(data, "d.toml")
    assert message in str(err.value) and "\n" not in str(err.value)


def _game(steps: int, arm: Arm = Arm.GATED, agents: int = 6) -> StudyGame:
    design = parse_design({"base": {"steps": steps, "agents": agents}}, "x")
    return next(g for g in games(design) if g.arm is arm and g.seed == 1)


@pytest.mark.slow
def test_a_short_budget_is_the_start_of_a_longer_game() -> None:
    """Why the budget cells may share games: the first steps of a longer game are the
    shorter game, but for its last step (the agents skip it, Algorithm 2 line 11)."""
    short = play_game(_game(50))["curve"]
    long = play_game(_game(120))["curve"]
    np.testing.assert_array_equal(short[:-1], long[: len(short) - 1])


@pytest.mark.slow
def test_study_cli_jobs_independence_resume_and_report(tmp_path: Path) -> None:
    design = _tiny(tmp_path)
    one, two = tmp_path / "one", tmp_path / "two"
    base = ["experiment", "transfer-study", "--design", str(design), "--no-plots"]
    assert main([*base, "--jobs", "1", "--out", str(one)]) == 0
    assert main([*base, "--jobs", "2", "--out", str(two)]) == 0
    a, b = (json.loads((d / "results.json").read_text()) for d in (one, two))
    assert a == b  # the statistics do not depend on how many processes played
    assert (one / "transfer.md").read_text() == (two / "transfer.md").read_text()
    cells = {c["key"]: c for c in a["cells"]}
    assert set(cells) == {"base", "steps=60", "agents=3"}
    gated = cells["base"]["vs_off"]["gated"]["auc"]
    assert gated is not None and 0.0 <= gated["p"] <= gated["p_holm"] <= 1.0
    assert math.isfinite(gated["hedges_g"])
    assert cells["steps=60"]["arms"]["off"]["auc"]["n"] == 2
    # the base point's AUC is read off the first 40 steps of the 60-step games
    assert cells["base"]["folders"] == cells["steps=60"]["folders"]
    # a second run needs --resume and then plays nothing again
    assert main([*base, "--out", str(one)]) == 1
    stamp = {p: p.stat().st_mtime_ns for p in one.rglob("seed*.json")}
    assert main([*base, "--resume", "--out", str(one)]) == 0
    assert {p: p.stat().st_mtime_ns for p in one.rglob("seed*.json")} == stamp
    # --report-only plays nothing and needs a study folder
    assert main([*base, "--report-only", "--out", str(one)]) == 0
    assert {p: p.stat().st_mtime_ns for p in one.rglob("seed*.json")} == stamp
    assert main([*base, "--report-only", "--out", str(tmp_path / "none")]) == 1
    # another design may not reuse the folder
    design.write_text(TINY.replace("gate = 3", "gate = 4"))
    assert main([*base, "--resume", "--out", str(one)]) == 1
    table = (one / "transfer.md").read_text()
    assert "| base point | 40 | 2 |" in table and "Holm" in table


def test_game_settings_name_the_sharing_rule() -> None:
    off, eq5, gated = (_game(40, arm) for arm in Arm)
    assert off.policy_table()["transfer"] is False
    assert eq5.policy_table()["transfer"] and eq5.policy_table()["transfer_gate"] == 0
    assert gated.policy_table()["transfer_gate"] == gated.gate > 0
    assert len({g.folder for g in (off, eq5, gated)}) == 3
    assert _game(40).setting.scoring is Scoring.MASSIM2011


def test_the_corral_factor_is_its_own_line_and_names_itself() -> None:
    design = parse_design({"base": {"steps": 40}, "vary": {"corral": ["ne"]}}, "x")
    assert [c.key for c in design.cells()] == ["base", "corral=ne"]
    by_corral = {g.setting.corral: g for g in games(design) if g.arm is Arm.OFF and g.seed == 0}
    sw, ne = by_corral[Corral.SW], by_corral[Corral.NE]
    assert sw.folder != ne.folder and "-corral_ne-" in ne.folder
    assert "corral" not in sw.settings() and ne.settings()["corral"] == "ne"
    with pytest.raises(ConfigError, match="corral"):
        parse_design({"vary": {"corral": ["se"]}}, "x")


def test_statistics_against_scipy() -> None:
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(3)
    a, b = list(rng.normal(1.0, 1.0, 10)), list(rng.normal(0.0, 2.0, 10))
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert welch_t(a, b).p == pytest.approx(ref.pvalue, rel=1e-9)
    ci = welch_diff_ci(a, b)
    low, high = ref.confidence_interval(0.95)
    assert (ci.low, ci.high) == (pytest.approx(low, rel=1e-6), pytest.approx(high, rel=1e-6))
    d = welch_t(a, b).effect
    assert hedges_g(a, b) == pytest.approx(d * (1 - 3 / (4 * 20 - 9)))
    assert holm_adjust([0.01, 0.04, 0.03, 0.5]) == pytest.approx([0.04, 0.09, 0.09, 0.5])
    assert holm_adjust([]) == []
    assert paired_t(a, b) == pytest.approx(stats.ttest_rel(a, b).pvalue, rel=1e-9)


def test_extension_design_keeps_the_first_studys_base_point() -> None:
    # docs/transfer.md reads the extension's 3k/5k/10k cells as a check of the first study:
    # that holds only while both designs have the same base point, schedules, arms and seeds.
    root = Path(__file__).resolve().parents[1] / "configs"
    first = load_design(root / "transfer-study.toml")
    ext = load_design(root / "transfer-extension.toml")
    assert ext.base == first.base
    # the extension's seeds are the first study's first ones (seeds 0 .. ext.seeds - 1)
    assert ext.seeds <= first.seeds and (ext.gate, ext.arms) == (first.gate, first.arms)
    assert ext.epsilons["default"] == first.epsilons["default"]
    keys = [c.key for c in ext.cells()]
    assert {"steps=5000", "steps=10000", "steps=20000", "scenario=2", "scenario=3"} <= set(keys)
    longest = max(g.setting.steps for g in games(ext) if g.setting.scenario == 1)
    assert longest == 20000
    # the 50,000-step line replays the extension's scenario-1 games as its prefixes
    paper = load_design(root / "transfer-50k.toml")
    assert paper.base == first.base and paper.epsilons == ext.epsilons
    assert paper.seeds >= ext.seeds and (paper.gate, paper.arms) == (ext.gate, ext.arms)
    assert {g.setting.steps for g in games(paper)} == {50000}
    # the corral design: the same base point but for the corral (the same seeds and maps)
    corral = load_design(root / "transfer-corral.toml")
    assert corral.base.corral is Corral.NE
    assert dataclasses.replace(corral.base, corral=Corral.SW, steps=first.base.steps) == first.base


@pytest.mark.parametrize(
    "name", ["transfer-study.toml", "transfer-extension.toml", "transfer-corral.toml"]
)
def test_every_batch_of_a_bundled_design_has_one_world_shape(name: str) -> None:
    """--batch groups a study's games by the world batch's own shape rule: the bundled
    study once mixed its 3-agent and 6-agent games in one batch and stopped."""
    from fake_massim.batch import check_same_shape
    from herdteam.experiments.herding import batches

    root = Path(__file__).resolve().parents[1] / "configs"
    jobs = games(load_design(root / name))
    grouped = batches(jobs, 16)
    assert sum(len(b.jobs) for b in grouped) == len(jobs)
    for b in grouped:
        check_same_shape([j.game()[0] for j in b.jobs])


def test_the_configs_design_is_the_packaged_one() -> None:
    """configs/transfer-study.toml links to the design the package ships (what the CLI
    plays without --design, also from an installed wheel): editing one edits both."""
    from herdteam.experiments.transfer.design import bundled_design

    local = Path(__file__).resolve().parents[1] / "configs" / "transfer-study.toml"
    assert local.read_bytes() == bundled_design().read_bytes()
