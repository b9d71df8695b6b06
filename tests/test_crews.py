"""Learnt crews (herdteam/learning/crews.py): the state, the choice, the credit, the tables
in the team's knowledge and in a game."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from herdteam.cli import main
from herdteam.cowmodel import CowWeights
from herdteam.learning import knowledge as knowledge_io
from herdteam.learning.config import LearningConfig, PlayMode
from herdteam.learning.contest import ContestLayer
from herdteam.learning.crews import (
    HORIZON,
    N_CREWS,
    N_STATES,
    CrewChoice,
    CrewTable,
    HerdScene,
    crew_key,
    crew_state,
    rule_crew,
)
from herdteam.learning.knowledge import Knowledge, TableKey, TableSet
from herdteam.learning.shipped import contest_config
from herdteam.learning.team import LearningTeamPolicy
from herdteam.tactics.corral import Corral
from herdteam.tactics.herd import Herd

SIZE = 40
CORRAL = Corral(0, 30, 9, 39)


def _table(q: np.ndarray | None = None, cost: float = 0.5, learn: bool = True) -> CrewTable:
    return CrewTable(q, None, np.random.default_rng(3), cost, learn)


def test_every_state_has_its_own_index_and_the_bins_follow_the_hand_rule() -> None:
    seen = {
        crew_state(size, HerdScene(dist, rivals, near, covered, 6), leaks)
        for size in (1, 3, 7, 13)
        for dist in (0, 10, 25, 50)
        for rivals in (0, 1, 3)
        for near in (0, 10, 25)
        for covered in (False, True)
        for leaks in (False, True)
    }
    assert seen == set(range(N_STATES))
    # the hand rule's steps (2 | 3 and 6 | 7 cows) are bin edges; free agents are not state
    scene = HerdScene(5, 0, 0, False, 6)
    assert crew_state(2, scene, False) != crew_state(3, scene, False)
    assert crew_state(6, scene, False) != crew_state(7, scene, False)
    assert crew_state(3, scene, False) == crew_state(6, HerdScene(9, 0, 9, False, 1), False)
    assert [rule_crew(n) for n in (1, 2, 3, 6, 7, 40)] == [1, 1, 2, 2, 3, 3]


def test_the_best_crew_the_free_agents_can_make_up_and_ties_by_the_games_order() -> None:
    q = np.zeros((N_STATES, N_CREWS))
    q[5] = [0.0, 1.0, 4.0, 9.0]
    table = _table(q)
    assert table.choose(5, free=6) == 3
    assert table.choose(5, free=2) == 2  # three agents cannot be sent
    assert table.choose(5, free=1) == 1
    # an empty state: the game's own order of the tied crews, the same every step
    first = table.tie_order[7][table.tie_order[7] < 4].tolist()
    assert table.choose(7, free=6) == int(np.argmin(table.tie_order[7]))
    assert all(table.choose(7, free=6) == table.choose(7, free=6) for _ in range(5))
    assert sorted(first) == [0, 1, 2, 3]
    # values a last bit apart are a tie (fixed point), decided by the order, not the bit
    q[9] = [1.0, 1.0 + 1e-12, 0.0, 0.0]
    tied = _table(q)
    assert tied.choose(9, free=6) == (0 if tied.tie_order[9, 0] < tied.tie_order[9, 1] else 1)


def test_an_exploring_state_keeps_one_crew_for_the_period() -> None:
    q = np.zeros((N_STATES, N_CREWS))
    q[:, 3] = 10.0
    table = _table(q)
    rng = np.random.default_rng(0)
    table.explore(rng, 0.0)
    assert (table.explored == -1).all() and table.choose(4, 6) == 3
    table.explore(rng, 1.0)
    assert (table.explored >= 0).all()
    crew = int(table.explored[4])
    assert table.choose(4, 6) == crew and table.choose(4, 6) == crew
    assert table.choose(4, 1) == min(crew, 1)  # at most the free agents
    table.explore(rng, 0.3)
    share = float((table.explored >= 0).mean())
    assert 0.15 < share < 0.45


def test_a_choice_earns_its_cows_progress_over_the_horizon_minus_its_agents_price() -> None:
    potential = np.tile(np.arange(SIZE, dtype=np.float64)[:, None], (1, SIZE))  # x = distance
    table = _table(cost=0.5)
    cells = np.array([[30, 5], [20, 5], [10, 5]], dtype=np.int64)
    table.record(10, [CrewChoice(4, 2, np.array([0, 1]))], cells)
    later = cells.copy()
    later[0, 0], later[1, 0], later[2, 0] = 18, 25, 0  # 12 cells on, 5 back; cow 2 not in it
    table.settle(10 + HORIZON - 1, later, potential)
    assert table.m.sum() == 0  # not yet
    table.settle(10 + HORIZON, later, potential)
    assert table.m[4, 2] == 1
    assert table.q[4, 2] == pytest.approx((12 - 5) - 0.5 * 2 * HORIZON)
    # the running mean of what its choices earned
    table.record(11, [CrewChoice(4, 2, np.array([0]))], cells)
    table.settle(11 + HORIZON, later, potential)
    assert table.m[4, 2] == 2
    assert table.q[4, 2] == pytest.approx(((7 - HORIZON) + (12 - HORIZON)) / 2)
    # a cow's way is clipped at the horizon (a wall seen on its way is not a leap)
    table.record(12, [CrewChoice(8, 0, np.array([0]))], cells)
    far = cells.copy()
    far[0, 0] = -500
    table.settle(12 + HORIZON, far, np.where(np.arange(SIZE)[:, None] == 0, -1e4, potential))
    assert table.q[8, 0] == HORIZON


def test_a_frozen_table_records_nothing() -> None:
    table = _table(learn=False)
    cells = np.zeros((2, 2), dtype=np.int64)
    table.record(1, [CrewChoice(0, 1, np.array([0]))], cells)
    table.settle(1 + HORIZON, cells, np.zeros((SIZE, SIZE)))
    assert table.m.sum() == 0 and table.q.sum() == 0.0


def _layer() -> ContestLayer:
    cfg = LearningConfig(mode=PlayMode.CONTEST)
    layer = ContestLayer(cfg, CORRAL, SIZE, SIZE, CowWeights(), ["a", "b", "c", "d"])
    layer.potential.update(np.zeros((SIZE, SIZE), dtype=bool), 0)
    layer.cow_cells = np.zeros((0, 2), dtype=np.int64)
    return layer


def test_the_layer_gives_each_herd_the_crew_the_picker_says() -> None:
    cells = np.array([(20 + k % 3, 20 + k // 3) for k in range(8)])
    big = Herd.of([str(k) for k in range(8)], cells, np.arange(8))
    lone = Herd.of(["9"], np.array([(30, 10)]), np.array([9]))
    herds = [(big, (15.0, 25.0), 15), (lone, (25.0, 15.0), 20)]
    view = SimpleNamespace(enemies=[], obstacles=np.zeros((SIZE, SIZE), bool), step=5)
    agents = {"a": (25, 25), "b": (26, 25), "c": (30, 14), "d": (10, 10)}
    layer = _layer()
    layer._explore_target = lambda *_: (0.0, 0.0)  # type: ignore[method-assign]
    layer.assign(view, herds, agents)  # type: ignore[arg-type]
    assert [len(p.agents) for p in layer.herds] == [3, 1]  # the hand rule
    asked: list[tuple[int, HerdScene]] = []

    def pick(herd: Herd, scene: HerdScene) -> int:
        asked.append((herd.size, scene))
        return 0 if herd.size > 1 else 2

    plan = layer.assign(view, herds, agents, crew=pick)  # type: ignore[arg-type]
    # the big herd is left this step: its agents go on to the lone cow (the nearest two)
    assert [p.agents for p in layer.herds] == [("b", "c")]
    assert plan["a"].herd is None and plan["d"].herd is None
    assert asked[0] == (8, HerdScene(15, 0, 4, False, 4)) and asked[1][1].free == 4
    # an agent sent to the big herd stands next to the lone cow: it is covered
    asked.clear()
    layer.assign(view, herds, agents, crew=lambda herd, scene: (  # type: ignore[arg-type]
        asked.append((herd.size, scene)) or (1 if herd.size > 1 else 0)))
    assert asked[1][1] == HerdScene(20, 0, 4, False, 3)  # a, the nearest, went; c is 4 off
    asked.clear()  # three to the big herd: c, 4 cells from the lone cow, among them
    layer.assign(view, herds, agents, crew=lambda herd, scene: (  # type: ignore[arg-type]
        asked.append((herd.size, scene)) or (3 if herd.size > 1 else 0)))
    assert asked[1][1] == HerdScene(20, 0, 20, True, 1)


def _policy(**options: object) -> LearningTeamPolicy:
    return LearningTeamPolicy(contest_config({"fresh": True, "contest_crews": True, **options}))


def _game(policy: LearningTeamPolicy, seed: int = 9) -> None:
    from fake_massim.maps import small_world
    from herdteam.drivers.inprocess import play_inprocess

    cfg = small_world(4, size=30, cows=20, obstacles=8, corral=6, steps=250)
    play_inprocess(cfg, [policy], seeds=[seed])


def test_a_game_learns_the_crew_table_into_the_knowledge_and_a_file_keeps_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    policy = _policy()
    _game(policy)
    assert policy.knowledge is not None
    key = crew_key(policy.config.d, policy.config.a)
    got = policy.knowledge.get(key)
    assert got is not None and got.q.shape == (1, 1, N_STATES, N_CREWS) and got.m.sum() > 0
    again = _policy()
    _game(again)  # the same seed: the same table, value for value
    other = again.knowledge.get(key) if again.knowledge else None
    assert other is not None and np.array_equal(other.q, got.q) and np.array_equal(other.m, got.m)
    path = tmp_path / "q.npz"
    policy.save(path)
    loaded = knowledge_io.load(path)
    crew = loaded.lookup(key)
    assert crew is not None and np.array_equal(crew.q, got.q)
    assert loaded.summary()["crew_table"] and 0 not in loaded.summary()["grid_sides"]
    assert main(["tables", str(path)]) == 0
    out = capsys.readouterr().out
    assert "and the contest layer's crew table" in out and "crews of herds" in out
    # the next game starts from it
    on = LearningTeamPolicy(dataclasses.replace(policy.config, qtables=path, learn=False))
    _game(on, seed=10)
    assert on.knowledge is not None
    kept = on.knowledge.get(key)
    assert kept is not None and np.array_equal(kept.m, got.m)  # frozen: nothing learnt


def test_the_crew_table_and_the_behaviour_tables_are_looked_up_apart() -> None:
    knowledge = Knowledge()
    behaviours = TableKey(20, 10, 70, 288, ("a", "b"), 9, "frame", 6)
    knowledge.put(behaviours, TableSet.empty(behaviours))
    assert knowledge.lookup(crew_key(20, 10)) is None  # no misfit error: just none yet
    knowledge.put(crew_key(20, 10), TableSet.empty(crew_key(20, 10)))
    assert knowledge.lookup(dataclasses.replace(behaviours, grid_side=100)) is None
    with pytest.raises(Exception, match="d is 20 in the file but 10 now"):
        knowledge.lookup(dataclasses.replace(behaviours, d=10))
    assert "crew table" in crew_key(20, 10).describe()


def test_with_crews_off_the_table_is_neither_used_nor_learnt() -> None:
    policy = _policy(contest_crews=False)
    _game(policy)
    assert policy.knowledge is not None
    key = crew_key(policy.config.d, policy.config.a)
    assert policy.knowledge.get(key) is None  # no empty crew table in its file
    # tables that have one keep it as it was
    crews = TableSet.empty(key)
    crews.q[0, 0, 3] = [1.0, 2.0, 3.0, 4.0]
    policy.knowledge.put(key, crews)
    _game(policy, seed=11)
    kept = policy.knowledge.get(key)
    assert kept is not None and kept.m.sum() == 0 and kept.q[0, 0, 3].tolist() == [1, 2, 3, 4]
