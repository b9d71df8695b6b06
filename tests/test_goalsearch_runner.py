"""Runner: results files, resume, CLI, tables and figures."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from herdteam.cli import main
from herdteam.experiments.goalsearch import runner
from herdteam.experiments.goalsearch.plots import (
    PAPER,
    TABLE_EPISODES,
    plot_goal_search,
    smooth,
    tables_markdown,
)

TINY = "[env]\nmax_steps = 40\ngoal = [140.0, 60.0, 160.0, 80.0]\n"


def _run(tmp_path: Path, *extra: str) -> int:
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    out = tmp_path / "out"
    argv = [
        "experiment",
        "goal-search",
        "--episodes",
        "4",
        "--trials",
        "2",
        "--no-progress",
        "--config",
        str(cfg),
        "--out",
        str(out),
        *extra,
    ]
    return main(argv)


def test_run_writes_csv_json_and_marker(tmp_path: Path) -> None:
    assert _run(tmp_path, "--method", "all") == 0
    out = tmp_path / "out"
    assert runner.is_goal_search_dir(out)
    for m in ("proposed", "ref2", "independent"):
        rows = list(csv.DictReader((out / f"{m}-steps.csv").open()))
        assert [r["episode"] for r in rows] == ["1", "2", "3", "4"]
        summary = json.loads((out / f"{m}-steps.json").read_text())
        assert summary["trials"] == 2 and len(summary["mean_steps"]) == 3
        assert float(rows[0]["agent2_mean"]) == summary["mean_steps"][1][0]
        assert len(list((out / "trials" / m).glob("trial-*.json"))) == 2


def test_resume_reuses_matching_trials_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert _run(tmp_path) == 0
    calls: list[int] = []
    real = runner.run_method_trial

    def counting(*args: object) -> list[list[int]]:
        calls.append(1)
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(runner, "run_method_trial", counting)
    assert _run(tmp_path) == 0
    assert calls == []  # both trials were reused
    (tmp_path / "out/trials/proposed/trial-001.json").write_text("{broken")
    assert _run(tmp_path) == 0
    assert len(calls) == 1  # only the damaged one is recomputed
    assert _run(tmp_path, "--seed", "9") == 0
    assert len(calls) == 3  # another seed: nothing matches


def test_tables_markdown_has_paper_layout_and_numbers(tmp_path: Path) -> None:
    assert _run(tmp_path, "--method", "proposed", "--method", "ref2") == 0
    text = tables_markdown(runner.load_summaries(tmp_path / "out"))
    for k in (4, 5, 6):
        assert f"Table {k}" in text
    assert text.count("| 466 |") == 3
    assert f"| {TABLE_EPISODES[0]} |" in text
    assert str(PAPER[3][0][1]) in text  # 311


def test_smooth_is_a_trailing_mean() -> None:
    import numpy as np

    got = smooth(np.array([1.0, 3.0, 5.0, 7.0]), 2)
    assert got.tolist() == [1.0, 2.0, 4.0, 6.0]


def test_plot_writes_figures(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    assert _run(tmp_path, "--method", "proposed") == 0
    paths = plot_goal_search(tmp_path / "out")
    names = sorted(p.name for p in paths)
    assert names == [
        "goalsearch-agent1.png",
        "goalsearch-agent2.png",
        "goalsearch-agent3.png",
        "goalsearch-layout.png",
        "goalsearch-tables.md",
    ]
    assert all(p.stat().st_size > 1000 for p in paths if p.suffix == ".png")


def test_bad_config_is_a_clean_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[env]\nstep = -1\n")
    code = main(["experiment", "goal-search", "--config", str(bad), "--out", str(tmp_path)])
    assert code == 1
    assert "env.size and env.step" in capsys.readouterr().err
