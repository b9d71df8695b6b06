"""Perceptions built by the core: order, clipping, contents, distortion, and fidelity to the
real server's first request-action on the 2008 map."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fake_massim.config import Account, Rect, TeamConfig, WorldConfig
from fake_massim.core import World
from fake_massim.massimxml import load_server_config
from herdteam.protocol.messages import Content, Direction, Perception

SHARED = Path(__file__).parents[1].parent / "shared"
SERVERCONFIG = SHARED / "reference" / "massim2008-conf" / "serverconfig.xml"
EXPECTED = SHARED / "transcripts" / "expected"
needs_shared = pytest.mark.skipif(
    not SERVERCONFIG.exists(), reason=f"the shared reference data is absent ({SHARED})"
)


def two_team_world(**kw: Any) -> World:
    kw.setdefault("p_distort", 0.0)
    cfg = WorldConfig(
        width=30,
        height=30,
        obstacles=((5, 6),),
        corrals=(Rect(0, 0, 3, 3), Rect(26, 26, 29, 29)),
        teams=(
            TeamConfig("a", (Account("a1", "1"), Account("a2", "2")), ((2, 2), (5, 5))),
            TeamConfig("b", (Account("b1", "1"),), ((6, 6),)),
        ),
        cows=((1, 1), (7, 7), (3, 3)),
        **kw,
    )
    return World(cfg, np.random.default_rng(kw.get("seed", 0)))


def content_at(p: Perception, x: int, y: int) -> int:
    hit = np.flatnonzero((p.xs == x) & (p.ys == y))
    assert len(hit) == 1, f"cell ({x}, {y}) listed {len(hit)} times"
    return int(p.contents[hit[0]])


def test_cells_are_clipped_and_in_server_order() -> None:
    w = two_team_world()
    p = w.perception("a1")  # at (2, 2): x and y from 0 to 10
    assert len(p) == 11 * 11
    expected = [(x, y) for x in range(0, 11) for y in range(0, 11)]  # x outer, y inner
    assert list(zip(p.xs.tolist(), p.ys.tolist(), strict=True)) == expected
    centre = w.perception("a2")  # at (5, 5): x -3..13 clipped to 0..13
    assert len(centre) == 14 * 14
    assert (centre.posx, centre.posy, centre.step, centre.request_id) == (5, 5, 0, "1")


def test_contents_match_the_server_encoding() -> None:
    w = two_team_world()
    a = w.perception("a2")
    assert content_at(a, 5, 5) == Content.ALLY  # itself, without EMPTY
    assert content_at(a, 6, 6) == Content.ENEMY
    assert content_at(a, 5, 6) == Content.OBSTACLE
    assert content_at(a, 7, 7) == Content.COW
    assert content_at(a, 8, 8) == Content.EMPTY
    assert content_at(a, 0, 0) == Content.CORRAL_ALLY  # a corral cell holds no EMPTY
    assert content_at(a, 1, 1) == Content.COW | Content.CORRAL_ALLY
    assert content_at(a, 2, 2) == Content.ALLY | Content.CORRAL_ALLY
    b = w.perception("b1")
    assert content_at(b, 2, 2) == Content.ENEMY | Content.CORRAL_ENEMY
    assert content_at(b, 6, 6) == Content.ALLY
    # cows in cell order (x outer): (1,1) id 0, (3,3) id 2, (7,7) id 1
    assert a.cows == (("0", 1, 1), ("2", 3, 3), ("1", 7, 7))
    assert b.cows == a.cows


def test_arrays_are_read_only_and_perception_is_stable_within_a_step() -> None:
    w = two_team_world(p_distort=0.3, seed=4)
    p1 = w.perception("a1", deadline=123)
    p2 = w.perceptions(deadline=123)[0]
    assert p1 == p2
    assert p1.deadline == 123
    for arr in (p1.xs, p1.ys, p1.contents):
        with pytest.raises(ValueError):
            arr[0] = 1


def test_full_distortion_hides_everything_including_the_own_cell() -> None:
    w = two_team_world(p_distort=1.0)
    p = w.perception("a2")
    assert set(p.contents.tolist()) == {int(Content.UNKNOWN)}
    assert p.cows == ()
    assert p.allies() == []


def test_distortion_rate_and_exact_unknown_content() -> None:
    w = two_team_world(p_distort=0.1, seed=9, steps=400)
    hidden = total = 0
    for _ in range(400):
        for p in w.perceptions():
            unknown = p.mask(Content.UNKNOWN)
            assert np.all(p.contents[unknown] == Content.UNKNOWN)
            hidden += int(unknown.sum())
            total += len(p)
        w.step([])
    assert 0.09 <= hidden / total <= 0.11


def test_building_perceptions_does_not_change_the_dynamics() -> None:
    acts = [Direction.EAST, Direction.SOUTH, Direction.NORTHWEST]
    w1, w2 = two_team_world(p_distort=0.2, seed=2), two_team_world(p_distort=0.2, seed=2)
    for _ in range(50):
        w1.perceptions()
        w1.step(acts)
        w2.step(acts)
    np.testing.assert_array_equal(w1.agent_pos, w2.agent_pos)
    np.testing.assert_array_equal(w1.cow_pos, w2.cow_pos)


def counts(p: Perception) -> dict[str, int]:
    """Per-element counts as in the expected/*.jsonl decodings."""
    names = {
        Content.ALLY: "agent",
        Content.ENEMY: "agent",
        Content.COW: "cow",
        Content.OBSTACLE: "obstacle",
        Content.CORRAL_ALLY: "corral",
        Content.CORRAL_ENEMY: "corral",
        Content.EMPTY: "empty",
        Content.UNKNOWN: "unknown",
    }
    out: Counter[str] = Counter()
    for c in p.contents.tolist():
        for flag, name in names.items():
            if c & flag:
                out[name] += 1
    return dict(out)


def first_request(name: str) -> dict[str, Any]:
    path = EXPECTED / f"map70-200steps--{name}.conn1.recv.jsonl"
    for line in path.read_text().splitlines():
        obj = json.loads(line)
        if obj["type"] == "request-action":
            return obj
    raise AssertionError(f"no request-action in {path}")


@needs_shared
@pytest.mark.parametrize("account", ["participant1", "botagent1"])
def test_step0_perception_matches_the_real_server(account: str) -> None:
    cfg = load_server_config(SERVERCONFIG, p_distort=0.0, steps=200)
    w = World(cfg, np.random.default_rng(0))
    want = first_request(account)
    p = w.perception(account, deadline=want["deadline"])
    assert (p.posx, p.posy, p.step, p.score, p.request_id) == (
        want["posx"],
        want["posy"],
        want["step"],
        want["score"],
        want["id"],
    )
    assert len(p) == want["cells"] == 255
    assert counts(p) == want["counts"]
    # ids are the 0-based indices of the config arrays; of two cows sharing a cell
    # ((13, 28): cows 80 and 85) the server shows the later one only.
    assert sorted([int(i), x, y] for i, x, y in p.cows) == want["cows"]
    assert sorted(list(c) for c in p.allies()) == want["allies"]
    assert sorted(list(c) for c in p.enemies()) == want["enemies"]


@needs_shared
def test_sim_start_matches_the_real_server() -> None:
    cfg = load_server_config(SERVERCONFIG, steps=200)
    w = World(cfg, np.random.default_rng(0))
    for account in ("participant1", "botagent1"):
        path = EXPECTED / f"map70-200steps--{account}.conn1.recv.jsonl"
        want = next(
            json.loads(line)
            for line in path.read_text().splitlines()
            if json.loads(line)["type"] == "sim-start"
        )
        s = w.sim_start_for(account)
        got = {
            "corralx0": s.corralx0,
            "corralx1": s.corralx1,
            "corraly0": s.corraly0,
            "corraly1": s.corraly1,
            "gsizex": s.gsizex,
            "gsizey": s.gsizey,
            "lineOfSight": s.line_of_sight,
            "opponent": s.opponent,
            "steps": s.steps,
        }
        assert {k: str(v) for k, v in got.items()} == {k: want[k] for k in got}
