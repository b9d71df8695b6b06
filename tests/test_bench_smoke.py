"""The benchmark scripts run on tiny workloads and print their figures (so they cannot rot),
and every perception the server writes for whole games decodes back through the fast path."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fake_massim.core import World, simulation_rng
from fake_massim.tomlconfig import load_config
from herdteam.protocol import codec
from herdteam.protocol.messages import ALL_DIRECTIONS, RequestAction
from tests.massim_client import small_config

ROOT = Path(__file__).resolve().parents[1]


def _script(*args: str) -> str:
    proc = subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_bench_server_prints_a_rate() -> None:
    out = _script("scripts/bench_server.py", "--steps", "20", "--repeats", "1")
    assert out.startswith("machine: ")
    assert re.search(r"median: \d+ steps/s \(server's own clock", out), out
    assert "missed actions 0" in out and "load average" in out


def test_bench_runtime_prints_overheads_and_match_rates() -> None:
    out = _script(
        "scripts/bench_runtime.py",
        "--steps",
        "15",
        "--match-steps",
        "10",
        "--repeats",
        "1",
        "--policies",
        "random",
        "--matches",
        "random/random",
    )
    assert re.search(r"random +overhead median [\d.]+ ms, p99 [\d.]+ ms", out), out
    assert re.search(r"random/random +median \d+ steps/s", out), out


def test_bench_view_prints_size_and_build_time() -> None:
    out = _script("scripts/bench_view.py", "--steps", "300", "--repeats", "1", "--no-browser")
    assert re.search(r"world log: 300 steps, [\d.]+ MiB", out), out
    assert re.search(r"page: [\d.]+ MiB \([\d.]+ bytes a step\); build .* median [\d.]+ s", out)
    assert "load average" in out


@pytest.mark.parametrize(
    "config",
    [
        load_config(ROOT / "configs" / "map2008.toml").with_changes(steps=60),
        small_config(steps=60, team_size=3, p_distort=0.3, seed=3),  # fog, borders, corrals
    ],
    ids=["map2008", "small-foggy"],
)
def test_world_perceptions_encode_canonically(config: object) -> None:
    """What the server writes is canonical: the fast decoding path takes it, unchanged."""
    world = World(config, simulation_rng(config))  # type: ignore[arg-type]
    rng = np.random.default_rng(1)
    n = len(world.agents)
    while not world.finished:
        for i in range(n):
            p = world.perception(i, deadline=1_700_000_000_000 + world.step_index)
            raw = codec.encode(RequestAction(p, 1_700_000_000_000 + i))
            fast = codec._fast_request_action(raw)
            assert fast is not None and fast.perception == p, (world.step_index, i)
        world.step([ALL_DIRECTIONS[k] for k in rng.integers(0, 9, n)])


def test_bench_policy_prints_wall_and_cpu_figures_for_both_variants() -> None:
    for variant in ("tuned", "paper"):
        out = _script("scripts/bench_policy.py", "--steps", "40", "--variant", variant)
        assert f"variant {variant}: 40 steps" in out and "load average" in out, out
        assert re.search(r"team act\(\) CPU time +n= +40 median +[\d.]+ ms +p99", out), out


def test_bench_game_prints_a_game_and_a_table_estimate() -> None:
    out = _script("scripts/bench_game.py", "--steps", "40", "--scenario", "1")
    assert re.search(r"s1-ss2-transfer-heur, variant paper: 40 steps in [\d.]+ s wall", out)
    out = _script("scripts/bench_game.py", "--table3", "20", "--seeds", "2")
    assert out.count(" 20 steps: ") == 10, out
    assert re.search(r"at 2 seeds \(20 games of 50000 steps, batches of 1\): \d+ core-s", out), out
    out = _script("scripts/bench_game.py", "--steps", "30", "--scenario", "1", "--batch", "3")
    assert re.search(r"a batch of 3: 30 steps in [\d.]+ s wall, [\d.]+ s CPU: [\d.]+ s CPU a", out)


def test_bench_opponents_prints_act_times() -> None:
    out = _script("scripts/bench_opponents.py", "--steps", "10", "--policy", "formation")
    assert re.search(r"formation +act\(\) n= +20 +median +[\d.]+ ms +p99 +[\d.]+ ms", out), out
    assert "CPU time" in out and "load average" in out


def test_opponents_league_prints_a_table(tmp_path: Path) -> None:
    argv = ["scripts/opponents_league.py", "--seeds", "1", "--steps", "10", "--no-doc"]
    out = _script(*argv, "--policy", "raider", "--against", "random", "--out", str(tmp_path))
    assert re.search(r"\| raider \| random \| \*\*both\*\* \| 2 \| \d-\d-\d \|", out), out
    assert (tmp_path / "league.json").exists()


def test_the_opponents_round_robin_prints_standings_pairs_and_details(tmp_path: Path) -> None:
    argv = ["scripts/opponents_league.py", "--seeds", "1", "--steps", "10", "--no-doc"]
    pols = ["--policy", "jason", "--policy", "contester", "--policy", "random"]
    out = _script(*argv, *pols, "--out", str(tmp_path))
    assert re.search(r"\| jason \| 4 \| \d-\d-\d \| [\d.]+ \|", out), out  # standings
    assert "| **contester** | " in out  # the cross table
    assert re.search(r"\| jason \| contester \| 2 \| \d-\d-\d \| \d-\d-\d \|", out), out
    assert "6 games of 10 steps" in out
    assert (tmp_path / "league.json").exists()


def test_bench_env_prints_rates() -> None:
    pytest.importorskip("pettingzoo", reason="the optional extra 'rl' is not installed")
    out = _script(
        "scripts/bench_env.py", "--steps", "30", "--repeats", "1", "--opponents", "none,random"
    )
    assert out.startswith("machine: ")
    for name in ("none", "random"):
        found = re.search(
            rf"opponent {name} +30 steps x 1: median \d+ env steps/s wall-clock "
            r".* \d+ per CPU-second .*load average",
            out,
        )
        assert found is not None, out


def test_bench_goalsearch_prints_cpu_seconds_per_trial() -> None:
    out = _script(
        "scripts/bench_goalsearch.py", "--cases", "ref2:0.3:5,independent", "--episodes", "2"
    )
    assert out.startswith("code: ")
    assert re.search(r"ref2:0\.3:5 +CPU s per trial: median +[\d.]+ .* \| steps \d+ \| load", out)
    assert re.search(r"independent +CPU s per trial: median", out), out


def test_bench_core_prints_world_and_batch_rates() -> None:
    out = _script(
        "scripts/bench_core.py", "--steps", "30", "--batch-steps", "10", "--repeats", "1",
        "--games", "1,3",
    )  # fmt: skip
    assert out.startswith("machine: ") and "load average" in out
    assert re.search(r"median: \d+ steps/s wall-clock", out), out
    assert re.search(r"WorldBatch G=3, .*\nmedian: \d+ game-steps/s wall-clock", out), out
