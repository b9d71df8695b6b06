"""The learning team's contest mode: the model-predictive mapper, the team layer, the mode."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from herdteam.cowmodel import CowWeights
from herdteam.errors import ConfigError
from herdteam.learning.actionmap import CowBoard
from herdteam.learning.config import ContestConfig, LearningConfig, PlayMode
from herdteam.learning.contest import ContestLayer
from herdteam.learning.contestmap import Intent, PushScene, contest_moves
from herdteam.policies import make_policy
from herdteam.protocol.messages import Direction
from herdteam.tactics.corral import Corral
from herdteam.tactics.herd import Herd
from herdteam.tactics.push import CorralPotential

W = CowWeights()
SIZE = 40
CORRAL = Corral(0, 30, 9, 39)  # south-west, open to the north and east


def _scene(
    agents: dict[str, tuple[int, int]], cows: list[tuple[int, int]], due: float = 1.0
) -> PushScene:
    obstacles = np.zeros((SIZE, SIZE), dtype=bool)
    board = CowBoard.of(W, obstacles, cows, list(agents.values()))
    pot = CorralPotential(CORRAL, SIZE, SIZE)
    pot.update(obstacles, 0)
    no_go = pot.inside & (pot.depth > 2)
    cells = np.array(cows, dtype=np.int64).reshape(-1, 2)
    return PushScene(board, pot.padded(board.pad), cells, np.full(len(cows), due), no_go, W, True)


def test_without_cows_the_intent_decides() -> None:
    scene = _scene({"a": (20, 10)}, [])
    got = contest_moves(["a"], {"a": (20, 10)}, {"a": Intent((21.0, 9.0), 0.3)}, scene)
    assert got == {"a": Direction.NORTHEAST}
    got = contest_moves(["a"], {"a": (20, 10)}, {"a": Intent((20.0, 10.0), 0.3)}, _scene(
        {"a": (20, 10)}, []))  # fmt: skip
    assert got == {"a": Direction.SKIP}


def test_a_due_cow_keeps_the_agent_from_walking_out_of_its_sight() -> None:
    """A lone cow north-east of the corral flees an agent within four cells, towards the
    corral here; walking on east (the intent) would leave it standing. With the cow due
    to move the mapper stays in its sight; with the cow not due the intent wins."""
    agent, cow = (17, 20), (13, 23)
    scene = _scene({"a": agent}, [cow])
    move = contest_moves(["a"], {"a": agent}, {"a": Intent((18.0, 20.0), 0.3)}, scene)["a"]
    new = (agent[0] + move.dx, agent[1] + move.dy)
    assert max(abs(new[0] - cow[0]), abs(new[1] - cow[1])) <= 4, move
    idle = _scene({"a": agent}, [cow], due=0.0)
    assert contest_moves(["a"], {"a": agent}, {"a": Intent((18.0, 20.0), 0.3)}, idle) == {
        "a": Direction.EAST
    }


def test_agents_never_walk_into_a_cell_an_earlier_one_takes_or_deep_into_the_corral() -> None:
    agents = {"a": (10, 10), "b": (12, 10)}
    scene = _scene(agents, [])
    to = (11.0, 10.0)
    got = contest_moves(["a", "b"], agents, {n: Intent(to, 1.0) for n in agents}, scene)
    cells = {n: (agents[n][0] + got[n].dx, agents[n][1] + got[n].dy) for n in agents}
    assert cells["a"] == (11, 10) and cells["b"] != (11, 10)
    deep = {"c": (5, 33)}  # depth 4 inside the corral, agents may go to depth 2
    got = contest_moves(["c"], deep, {"c": Intent((5.0, 39.0), 1.0)}, _scene(deep, []))
    assert got["c"] is Direction.SKIP


def test_the_modes_by_name() -> None:
    assert make_policy("learning").config.mode is PlayMode.CONTEST  # type: ignore[attr-defined]
    paper = make_policy("learning-paper")
    assert paper.config.mode is PlayMode.PAPER  # type: ignore[attr-defined]
    assert LearningConfig().mode is PlayMode.PAPER  # the experiments' default
    assert make_policy("learning", {"mode": "paper"}).config.mode is PlayMode.PAPER  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="learning-paper"):
        make_policy("learning-paper", {"mode": "contest"})
    with pytest.raises(ConfigError, match="contest_intent"):
        LearningConfig.from_mapping({"contest_intent": -1.0})


def test_contest_team_plays_legal_deterministic_games() -> None:
    from fake_massim.maps import small_world
    from herdteam.drivers.inprocess import play_inprocess

    cfg = small_world(4, size=30, cows=20, obstacles=8, corral=6, steps=150)
    runs = [
        play_inprocess(cfg, [make_policy("learning")], seeds=[9], keep_actions=True)
        for _ in range(2)
    ]
    assert runs[0].actions == runs[1].actions
    assert all(len(step) == 6 for step in runs[0].actions)
    assert runs[0].final_herded > 0.0


def _layer() -> ContestLayer:
    cfg = LearningConfig(mode=PlayMode.CONTEST)
    layer = ContestLayer(cfg, CORRAL, SIZE, SIZE, W, ["a", "b", "c"])
    layer.potential.update(np.zeros((SIZE, SIZE), dtype=bool), 0)
    return layer


def test_guards_stand_between_an_intruder_and_the_opening_only_while_one_is_in() -> None:
    layer = _layer()
    layer.cow_cells = np.array([(4, 36), (5, 36), (4, 35)], dtype=np.int64)
    agents = {"a": (12, 25), "b": (30, 5), "c": (3, 28)}
    assert layer._guards([(30, 30)], agents) == {}  # the enemy is far from our corral
    got = layer._guards([(4, 39)], agents)  # behind our cows, south of them
    assert list(got) == ["c"] and got["c"].guard  # the nearest agent to the guard point
    tx, ty = got["c"].target
    # between the cows' centre (4.3, 35.7) and the nearest way out: the east side's
    # entrance (9, 34), not the south side's midpoint on the map's edge
    assert 6.5 < tx < 8.0 and 34.0 < ty < 35.5
    layer.cow_cells = layer.cow_cells[:1]  # one cow is not worth a guard
    assert layer._guards([(4, 39)], agents) == {}


def test_a_guard_may_walk_deep_into_the_corral_others_may_not() -> None:
    deep = {"c": (5, 33)}
    scene = _scene(deep, [])
    got = contest_moves(["c"], deep, {"c": Intent((5.0, 39.0), 1.0)}, scene, frozenset({"c"}))
    assert got["c"] is Direction.SOUTH


def test_an_agent_left_deep_in_the_corral_walks_out() -> None:
    """A guard whose intruders left stands on no-go cells with no-go cells all round it:
    kept off them, it could only skip (in a trial of a corral keeper two former keepers
    stood so for about 300 steps of a contest100 game). Standing on one, an agent roams
    until it is out; elsewhere only guards do."""
    layer = _layer()
    layer.no_go = layer.potential.inside & (layer.potential.depth > 2)
    deep, out = (5, 33), (15, 20)
    assert layer.roams("c", deep) and not layer.roams("c", out)
    agents = {"c": deep}
    walk = {"c": Intent((20.0, 20.0), 1.0)}
    assert contest_moves(["c"], agents, walk, _scene(agents, []))["c"] is Direction.SKIP
    roam = frozenset(n for n in agents if layer.roams(n, agents[n]))
    assert contest_moves(["c"], agents, walk, _scene(agents, []), roam)["c"] is Direction.NORTHEAST


def _walk(
    layer: ContestLayer, start: tuple[int, int], target_at, steps: int, obstacles: np.ndarray
) -> list[tuple[int, int]]:
    """The cells a walker's intents take it to, one a step (no cows, nobody else)."""
    pos, cells = start, [start]
    for step in range(steps):
        view = SimpleNamespace(step=step, obstacles=obstacles)  # what walk_intent reads
        intent = layer.walk_intent("a", pos, target_at(step, pos), view)
        x, y = intent.point
        pos = (pos[0] + int(np.sign(round(x) - pos[0])), pos[1] + int(np.sign(round(y) - pos[1])))
        assert not obstacles[pos]
        cells.append(pos)
    return cells


def test_a_walker_whose_target_flips_across_a_fence_keeps_one_goal() -> None:
    """On the 2008 map an agent stood beside a fence for 85 steps: its target (a detour
    point, a slot swapped with another agent) flipped every step between a point best
    reached round the fence's west end and one round its east end, so it stepped one way
    and back. A target that flips back within two steps keeps the goal it had."""
    fence = np.zeros((SIZE, SIZE), dtype=bool)
    fence[15:30, 20] = True  # y = 20, x 15-29
    west, east = (22.0, 22.0), (31.0, 22.0)  # both south of it

    def flipping(step: int, pos: tuple[int, int]) -> tuple[float, float]:
        return west if step % 2 == 0 else east

    cells = _walk(_layer(), (20, 19), flipping, 20, fence)
    assert max(abs(cells[-1][0] - 31), abs(cells[-1][1] - 22)) <= 1  # got round to one of them
    # a target that moves on for good is followed at once
    layer = _layer()
    cells = _walk(layer, (20, 15), lambda step, pos: (20.0, 5.0) if step < 3 else (35.0, 15.0), 8,
                  fence)  # fmt: skip
    assert cells[3][1] < 15 and cells[-1][0] == 25
    # a target that jitters by a cell keeps the goal cell (and the walk's progress)
    layer = _layer()
    jitter = [(10.2, 5.0), (10.6, 5.0), (9.6, 5.4)]
    _walk(layer, (10, 15), lambda step, pos: jitter[step % 3], 3, fence)
    assert layer._walks["a"].goal == (10, 5) and layer._walks["a"].started == 0


def _settle(cfg: LearningConfig, corral: Corral, obstacles: np.ndarray | None = None) -> int:
    layer = ContestLayer(cfg, corral, SIZE, SIZE, W, ["a"])
    grid = np.zeros((SIZE, SIZE), dtype=bool) if obstacles is None else obstacles
    layer.potential.update(grid, 0)
    layer.update_settle(grid, np.ones((SIZE, SIZE), dtype=bool))
    unseen = layer.settle_depth
    layer.update_settle(grid, np.zeros((SIZE, SIZE), dtype=bool))
    assert layer.settle_depth == 0  # nothing seen round the corral: no settling yet
    layer.update_settle(grid, np.ones((SIZE, SIZE), dtype=bool))
    assert layer.settle_depth == unseen
    return layer.settle_depth


def test_a_corral_that_leaks_settles_its_shallow_cows_one_that_holds_does_not() -> None:
    """settle_depth applies where the corral leaks: seen open along most of its edge and, under
    the real server's misspelt westward escapes, in the map's west half (anywhere without
    them); a herd of corral cows near the edge gets a goal deeper in."""
    cfg = LearningConfig.from_mapping({"mode": "contest", "contest_settle_depth": 4})
    ne = Corral(30, 0, 39, 9)
    assert (_settle(cfg, CORRAL), _settle(cfg, ne)) == (4, 0)
    no_bug = LearningConfig.from_mapping(
        {"mode": "contest", "contest_settle_depth": 4, "contest_west_bug": False}
    )
    assert _settle(no_bug, ne) == 4
    off = LearningConfig.from_mapping({"mode": "contest", "contest_settle_depth": 0})
    assert _settle(off, CORRAL) == 0
    # a fence along the corral's east side, open only in its north-east corner: it holds
    fenced = np.zeros((SIZE, SIZE), dtype=bool)
    fenced[10, 34:40] = True
    fenced[10:12, 34] = True
    fenced[0:5, 29] = True
    assert _settle(cfg, CORRAL, fenced) == 0
    layer = ContestLayer(cfg, CORRAL, SIZE, SIZE, W, ["a"])
    layer.potential.update(np.zeros((SIZE, SIZE), dtype=bool), 0)
    cells = np.array([(8, 31), (9, 31), (8, 32)], dtype=np.int64)  # inside, by the corner
    assert all(int(layer.potential.depth[x, y]) < 4 for x, y in cells.tolist())
    ((herd, goal, dist),) = layer.rank_herds(np.arange(3), cells, np.zeros(3, dtype=np.int64))
    assert dist == 0 and herd.size == 3
    gx, gy = (round(v) for v in goal)
    assert int(layer.potential.depth[gx, gy]) > int(layer.potential.depth[8, 31])


def test_yield_to_ranks_a_herd_enemy_agents_work_after_a_free_one() -> None:
    """Two herds of four cows, the contested one nearer the corral: without yield_to it
    comes first (size over distance); with yield_to = 1 and three enemy agents round it,
    the free herd does. Enemy agents far from a herd do not count."""
    cells = np.array(
        [(14, 25), (15, 25), (14, 26), (15, 26), (30, 10), (31, 10), (30, 11), (31, 11)],
        dtype=np.int64,
    )
    labels = np.array([0, 0, 0, 0, 1, 1, 1, 1], dtype=np.int64)
    near = [(13, 24), (17, 27), (16, 23)]

    def first(yield_to: int, enemies: list[tuple[int, int]]) -> tuple[float, float]:
        cfg = LearningConfig.from_mapping({"mode": "contest", "contest_yield_to": yield_to})
        layer = ContestLayer(cfg, CORRAL, SIZE, SIZE, W, ["a"])
        layer.potential.update(np.zeros((SIZE, SIZE), dtype=bool), 0)
        ranked = layer.rank_herds(np.arange(8), cells, labels, enemies)
        assert len(ranked) == 2
        return ranked[0][0].gcm

    assert first(0, near) == (14.5, 25.5)
    assert first(1, near) == (30.5, 10.5)
    assert first(1, [(2, 2), (38, 38)]) == (14.5, 25.5)
    with pytest.raises(ConfigError):
        LearningConfig.from_mapping({"mode": "contest", "contest_yield_to": -1})


def test_a_herd_whose_centre_is_a_wall_is_ranked_from_its_cows() -> None:
    """A ring of eight cows round an obstacle has its centre on the obstacle, which the
    corral field puts 10,000 cells away: ranked from there, the nearer and bigger herd
    came last and went unworked. It is ranked from its cow nearest the centre (ties to
    the smallest cell), and a lone cow farther out comes after it."""
    ring = [(x, y) for x in (19, 20, 21) for y in (19, 20, 21) if (x, y) != (20, 20)]
    cells = np.array([*ring, (30, 15)], dtype=np.int64)
    labels = np.array([0] * 8 + [1], dtype=np.int64)
    obstacles = np.zeros((SIZE, SIZE), dtype=bool)
    obstacles[20, 20] = True
    cfg = LearningConfig.from_mapping({"mode": "contest"})
    layer = ContestLayer(cfg, CORRAL, SIZE, SIZE, W, ["a"])
    layer.potential.update(obstacles, 0)
    assert int(layer.potential.distance[20, 20]) >= 10_000
    ranked = layer.rank_herds(np.arange(9), cells, labels)
    (herd, _, dist), (lone, _, far) = ranked
    assert herd.gcm == (20.0, 20.0) and lone.size == 1
    assert dist == int(layer.potential.distance[19, 20]) < far < 10_000


def _end_layer(pace: int, keep: int) -> ContestLayer:
    cfg = LearningConfig(
        mode=PlayMode.CONTEST,
        contest=ContestConfig(endgame_pace=pace, keep_steps=keep),
    )
    layer = ContestLayer(cfg, CORRAL, SIZE, SIZE, W, ["a", "b", "c"], total_steps=700)
    layer.potential.update(np.zeros((SIZE, SIZE), dtype=bool), 0)
    return layer


def test_in_the_end_game_herds_that_cannot_arrive_are_left() -> None:
    near = Herd.of(["1"], np.array([(12, 28)]), np.array([1]))
    far = Herd.of(["2"], np.array([(35, 5)]), np.array([2]))
    herds = [(far, (30.0, 10.0), 30), (near, (9.0, 30.0), 3)]
    layer = _end_layer(pace=4, keep=0)
    assert layer._arriving(herds, 500) == herds  # 200 steps left: 30 cells x 4 fit
    assert layer._arriving(herds, 600) == [herds[1]]  # 100 steps left: they do not
    assert _end_layer(pace=0, keep=0)._arriving(herds, 690) == herds  # off


def test_in_the_end_game_free_agents_keep_the_corrals_cows() -> None:
    layer = _end_layer(pace=4, keep=100)
    held = np.array([(4, 36), (5, 36), (4, 35)], dtype=np.int64)
    agents = {"a": (12, 25), "b": (30, 5), "c": (3, 28)}
    assert layer._keepers(["a", "b"], agents, held, 550, 2) == {}  # not yet the end game
    got = layer._keepers(["a", "b"], agents, held, 650, 2)
    assert sorted(got) == ["a", "b"] and all(k.guard for k in got.values())
    for k in got.values():  # between the cows and the way out east of them, in the corral
        tx, ty = k.target
        assert 5.5 < tx <= 9.0 and 30.0 <= ty <= 39.0
    assert len(layer._keepers(["a", "b"], agents, held, 650, 1)) == 1  # one guard is posted
    assert layer._keepers(["a", "b"], agents, held[:1], 650, 2) == {}  # one cow: nobody
    assert _end_layer(pace=4, keep=0)._keepers(["a"], agents, held, 690, 2) == {}  # off
    # through the plan: the agent whose herd cannot arrive keeps, none explores
    far = Herd.of(["2"], np.array([(35, 5)]), np.array([2]))
    view = SimpleNamespace(enemies=[], obstacles=np.zeros((SIZE, SIZE), bool), step=650)
    layer.cow_cells = np.zeros((0, 2), dtype=np.int64)
    plan = layer.assign(view, [(far, (30.0, 10.0), 30)], {"b": (30, 5)}, held)  # type: ignore[arg-type]
    assert plan["b"].guard and layer.herds == []


def test_the_keepers_room_counts_the_guards_not_the_herd_agents() -> None:
    """Two agents on a herd that can still arrive leave the third free to keep: the
    corral's room (MAX_GUARDS) is for guards and keepers, not for the herd's agents."""
    layer = _end_layer(pace=4, keep=100)
    held = np.array([(4, 36), (5, 36), (4, 35)], dtype=np.int64)
    near = Herd.of(["1", "2", "3"], np.array([(12, 28), (13, 28), (12, 29)]), np.array([1, 2, 3]))
    view = SimpleNamespace(enemies=[], obstacles=np.zeros((SIZE, SIZE), bool), step=650)
    layer.cow_cells = np.zeros((0, 2), dtype=np.int64)
    agents = {"a": (14, 27), "b": (14, 30), "c": (30, 5)}
    plan = layer.assign(view, [(near, (9.0, 30.0), 3)], agents, held)  # type: ignore[arg-type]
    assert [p.agents for p in layer.herds] == [("a", "b")]
    assert plan["c"].guard and not plan["a"].guard and not plan["b"].guard
