"""fake-massim fidelity: real-server world traces replayed through fake_massim's rules."""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fake_massim.cli import main as fake_massim_main
from fake_massim.config import Account, Rect, TeamConfig, WorldConfig
from fake_massim.core import World
from fake_massim.fidelity import check_traces, outcome_probabilities, win_probabilities
from fake_massim.rules import RulesProfile
from fake_massim.traces import load_trace
from herdteam.errors import RecordingError
from herdteam.protocol.messages import ALL_DIRECTIONS

TRACES = Path(__file__).resolve().parents[1].parent / "shared" / "world-traces"
SHARED = sorted(TRACES.glob("*.jsonl.gz"))
needs_traces = pytest.mark.skipif(
    not SHARED, reason=f"no real-server world traces at {TRACES} (../shared is absent)"
)


# --- the contention formula --------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_win_probabilities_match_a_simulated_random_order(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.random(int(rng.integers(1, 5)))
    runs = 40_000
    claims = rng.random((runs, len(q))) < q
    order = np.argsort(rng.random((runs, len(q))), axis=1)
    wins = np.zeros(len(q))
    for r in range(runs):
        for i in order[r]:
            if claims[r, i]:
                wins[i] += 1
                break
    np.testing.assert_allclose(win_probabilities(q), wins / runs, atol=0.012)


def test_outcomes_of_two_cows_aiming_at_one_cell() -> None:
    claims = np.zeros((2, 9))
    claims[:, 1] = 1.0  # both go east...
    cells = np.array([[10, 20, 0, 0, 0, 0, 0, 0, 0], [30, 20, 0, 0, 0, 0, 0, 0, 0]])
    probs, approx = outcome_probabilities(claims, cells, np.zeros(40, dtype=bool))
    np.testing.assert_allclose(probs[:, :2], [[0.5, 0.5], [0.5, 0.5]])  # ...into cell 20
    assert not approx.any()


# --- synthetic traces: our own world written in the trace format -------------------------


def _world(seed: int) -> World:
    rng = np.random.default_rng(seed)
    cells = rng.permutation(20 * 20)[:40]
    cows = tuple((int(c % 20), int(c // 20)) for c in cells[:30])
    starts = [(int(c % 20), int(c // 20)) for c in cells[30:36]]
    teams = (
        TeamConfig("alpha", tuple(Account(f"alpha{i}", "p") for i in (1, 2, 3)), tuple(starts[:3])),
        TeamConfig("beta", tuple(Account(f"beta{i}", "p") for i in (1, 2, 3)), tuple(starts[3:])),
    )
    cfg = WorldConfig(
        width=20, height=20, obstacles=(), corrals=(Rect(0, 15, 4, 19), Rect(15, 0, 19, 4)),
        teams=teams, cows=cows, steps=90, seed=seed, p_distort=0.0,
    )
    return World(cfg, np.random.default_rng(seed))


def _line(world: World, step: int, acts: list[int], failed: list[bool], old: Any) -> dict[str, Any]:
    hidden = world.hidden_cows(np.arange(world.n_cows))
    return {
        "step": step,
        "scores": dict(zip(("alpha", "beta"), world.cows_in_corrals(), strict=True)),
        "agents": [
            {"name": a.username, "team": a.team_name, "x": int(world.agent_pos[a.index, 0]),
             "y": int(world.agent_pos[a.index, 1]), "old_x": int(old[a.index][0]),
             "old_y": int(old[a.index][1]), "action": ALL_DIRECTIONS[acts[a.index]].value,
             "failed": failed[a.index], "pushed": False}
            for a in world.agents
        ],
        "cows": [
            {"id": i, "x": int(x), "y": int(y), **({"hidden": True} if hidden[i] else {})}
            for i, (x, y) in enumerate(world.cow_pos.tolist())
        ],
    }


def write_trace(path: Path, world: World, seed: int) -> Path:
    """Play ``world`` with random movers and write it as a real-server trace."""
    cfg, rng = world.config, np.random.default_rng(seed + 1)
    n = len(world.agents)
    header = {
        "grid": [cfg.width, cfg.height], "teams": ["alpha", "beta"], "max_steps": cfg.steps,
        "obstacles": [list(c) for c in cfg.obstacles],
        "corrals": {f"stable{i + 1}": {"team": t, "x": [r.x0, r.x1], "y": [r.y0, r.y1]}
                    for i, (t, r) in enumerate(zip(("alpha", "beta"), cfg.corrals, strict=True))},
        "params": {"cowSpeed": 3, "cowSight": 4, "cowPrivateField": 1, "fogprobability": 0},
        # The trace's phase is the server step k = world step + 1 with k % 3 == turn.
        "cow_turn": {str(i): int(p) for i, p in enumerate(world.cow_phase.tolist())},
    }
    lines = [{**_line(world, 0, [0] * n, [False] * n, world.agent_pos.copy()), **header}]
    while not world.finished:
        old = world.agent_pos.copy()
        acts = rng.integers(0, 9, n).tolist()
        report = world.step([ALL_DIRECTIONS[a] for a in acts])
        failed = [o.name == "FAILED" for o in report.outcomes]
        lines.append(_line(world, world.step_index, acts, failed, old))
    with gzip.open(path, "wt") as out:
        out.writelines(json.dumps(line) + "\n" for line in lines)
    return path


def test_our_own_world_replays_with_full_agreement(tmp_path: Path) -> None:
    paths = [write_trace(tmp_path / f"own{s}.jsonl.gz", _world(s), s) for s in (1, 2)]
    report = check_traces(paths)
    assert report["cow_decisions"] > 500
    assert report["deterministic_agreement"] == 1.0
    assert report["cow_agreement"] == 1.0
    assert report["agent_agreement"] == 1.0
    assert report["score_agreement"] == 1.0
    assert report["phase_agreement"] == 1.0
    assert [t["trace"] for t in report["traces"]] == ["own1", "own2"]


def test_a_tampered_trace_is_caught(tmp_path: Path) -> None:
    path = write_trace(tmp_path / "t.jsonl.gz", _world(3), 3)
    with gzip.open(path, "rt") as f:
        lines = [json.loads(x) for x in f]
    # Teleport cow 0 three cells east at step 40 and for the rest of the game.
    for line in lines[40:]:
        line["cows"][0]["x"] = (line["cows"][0]["x"] + 3) % 20
    with gzip.open(path, "wt") as out:
        out.writelines(json.dumps(line) + "\n" for line in lines)
    report = check_traces([path])
    assert report["cow_agreement"] < 1.0 or report["phase_agreement"] < 1.0
    assert any("cow 0" in d for d in report["disagreements"])


def test_bad_trace_files_are_one_line_errors(tmp_path: Path, capsys: Any) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"step": 0}\n')
    with pytest.raises(RecordingError, match=r"bad.jsonl:1: missing key 'grid'"):
        load_trace(bad)
    (tmp_path / "junk.jsonl.gz").write_bytes(b"not gzip at all")
    assert fake_massim_main(["fidelity", str(tmp_path / "junk.jsonl.gz")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fake-massim fidelity: error:") and len(err.splitlines()) == 1
    path = write_trace(tmp_path / "gap.jsonl.gz", _world(4), 4)
    with gzip.open(path, "rt") as f:
        lines = f.readlines()
    del lines[5]
    with gzip.open(path, "wt") as out:
        out.writelines(lines)
    with pytest.raises(RecordingError, match="expected step 5, got 6"):
        load_trace(path)


def _rewrite(path: Path, change: Any) -> Path:
    with gzip.open(path, "rt") as f:
        lines = [json.loads(x) for x in f]
    change(lines)
    with gzip.open(path, "wt") as out:
        out.writelines(json.dumps(line) + "\n" for line in lines)
    return path


def _non_object_agent(lines: list[Any]) -> None:
    lines[3]["agents"][0] = 5


def _agent_off_the_grid(lines: list[Any]) -> None:
    lines[3]["agents"][0]["x"] = 9999


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        ("truncated", r"truncated or damaged gzip file"),
        (_non_object_agent, r"w.jsonl.gz:4: 'agents' must hold JSON objects, got 5"),
        (_agent_off_the_grid, r"step 3: an agent at \(9999, \d+\) is off the 20x20 grid"),
    ],
)
def test_damaged_traces_are_one_line_errors_in_fidelity_and_view(
    tmp_path: Path, capsys: Any, damage: Any, message: str
) -> None:
    from herdteam.cli import main as herdteam_main

    path = write_trace(tmp_path / "w.jsonl.gz", _world(4), 4)
    if damage == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    else:
        _rewrite(path, damage)
    with pytest.raises(RecordingError, match=message):
        load_trace(path)
    assert fake_massim_main(["fidelity", str(path)]) == 1
    assert herdteam_main(["view", str(path), "-o", str(tmp_path / "w.html")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and err[0].startswith("fake-massim fidelity: error:"), err
    assert err[1].startswith("herdteam: error:") and not (tmp_path / "w.html").exists()


# --- the real server's traces ---------------------------------------------------------------


@pytest.mark.slow
@needs_traces
@pytest.mark.slow
def test_the_real_traces_meet_the_fidelity_targets(capsys: Any) -> None:
    assert fake_massim_main(["fidelity", *map(str, SHARED), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["random_part_p"] >= 0.01
    assert report["cow_decisions"] > 150_000
    for entry in [report, *report["traces"]]:
        assert entry["deterministic_agreement"] >= 0.99, entry.get("trace", "")
        assert entry["agent_agreement"] >= 0.99
        assert entry["score_agreement"] == 1.0
    assert len(report["traces"]) == len(SHARED)


@pytest.mark.slow
@needs_traces
def test_the_documents_rules_fail_against_the_real_server() -> None:
    report = check_traces(SHARED[:1], RulesProfile.PROTOCOL2008)
    assert report["random_part_p"] < 1e-6  # the westward escapes the real server never makes
    assert report["deterministic_agreement"] < 0.9995  # two-decimal truncation of the vector


@pytest.mark.parametrize(
    "patch",
    [{"grid": [70]}, {"grid": ["a", 3]}, {"obstacles": [[1]]}, {"obstacles": [["x", 2]]},
     {"corrals": {"s": {"team": "alpha"}}}, {"teams": ["alpha"]}],
)
def test_malformed_trace_headers_are_recording_errors(tmp_path: Path, patch: dict) -> None:
    path = write_trace(tmp_path / "h.jsonl.gz", _world(5), 5)
    with gzip.open(path, "rt") as f:
        lines = [json.loads(x) for x in f]
    lines[0].update(patch)
    with gzip.open(path, "wt") as out:
        out.writelines(json.dumps(line) + "\n" for line in lines)
    with pytest.raises(RecordingError):
        load_trace(path)
