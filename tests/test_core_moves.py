"""Action resolution and cow movement of the simulator core."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
import pytest

from fake_massim.config import Account, Cell, Rect, TeamConfig, WorldConfig
from fake_massim.core import AgentOutcome, World
from fake_massim.rules import RulesProfile, phase_of_world_step
from herdteam.cowmodel import CowWeights
from herdteam.protocol.messages import Content, Direction

E, W, N, S, SKIP = Direction.EAST, Direction.WEST, Direction.NORTH, Direction.SOUTH, Direction.SKIP
CORNERS = (Rect(0, 0, 0, 0), Rect(19, 4, 19, 4))
SIGHT3 = CowWeights(sight=3)  # cows see only their 8 neighbours: easy to reason about


def make_world(
    *,
    size: tuple[int, int] = (10, 10),
    team: tuple[Cell, ...] = ((1, 1),),
    enemies: tuple[Cell, ...] = (),
    cows: tuple[Cell, ...] = (),
    obstacles: tuple[Cell, ...] = (),
    corrals: tuple[Rect, Rect] = (Rect(0, 8, 1, 9), Rect(8, 0, 9, 1)),
    seed: int = 0,
    **kw: Any,
) -> World:
    teams = [TeamConfig("a", tuple(Account(f"a{i}", "p") for i in range(len(team))), team)]
    if enemies:
        accs = tuple(Account(f"b{i}", "p") for i in range(len(enemies)))
        teams.append(TeamConfig("b", accs, enemies))
    kw.setdefault("p_fail", 0.0)
    kw.setdefault("p_distort", 0.0)
    kw.setdefault("cow_period", 1)
    kw.setdefault("weights", SIGHT3)
    cfg = WorldConfig(
        width=size[0],
        height=size[1],
        obstacles=obstacles,
        corrals=corrals,
        teams=tuple(teams),
        cows=cows,
        seed=seed,
        **kw,
    )
    return World(cfg, np.random.default_rng(seed))


def positions(world: World) -> list[Cell]:
    return [(x, y) for x, y in world.agent_pos.tolist()]


def test_simple_move_and_skip() -> None:
    w = make_world(team=((1, 1), (5, 5)))
    rep = w.step([E, SKIP])
    assert positions(w) == [(2, 1), (5, 5)]
    assert rep.outcomes == (AgentOutcome.MOVED, AgentOutcome.SKIPPED)
    w.step({1: Direction.NORTHWEST})
    assert positions(w) == [(2, 1), (4, 4)]


def test_contested_cell_has_exactly_one_random_winner() -> None:
    winners: Counter[int] = Counter()
    for seed in range(200):
        w = make_world(team=((2, 2), (4, 2)), seed=seed)
        rep = w.step([E, W])
        moved = [i for i, o in enumerate(rep.outcomes) if o is AgentOutcome.MOVED]
        assert len(moved) == 1, f"seed {seed}: {rep.outcomes}"
        assert positions(w)[moved[0]] == (3, 2)
        assert rep.outcomes[1 - moved[0]] is AgentOutcome.BLOCKED
        winners[moved[0]] += 1
    assert 60 < winners[0] < 140  # both win, about equally often


def test_swap_fails() -> None:
    for seed in range(20):
        w = make_world(team=((2, 2), (3, 2)), seed=seed)
        rep = w.step([E, W])
        assert positions(w) == [(2, 2), (3, 2)]
        assert rep.outcomes == (AgentOutcome.BLOCKED, AgentOutcome.BLOCKED)


def test_cannot_follow_into_a_cell_vacated_in_the_same_step() -> None:
    for seed in range(50):
        w = make_world(team=((2, 2),), enemies=((3, 2),), seed=seed)
        rep = w.step([E, E])
        assert positions(w) == [(2, 2), (4, 2)]
        assert rep.outcomes == (AgentOutcome.BLOCKED, AgentOutcome.MOVED)


def test_off_grid_obstacle_and_cow_block() -> None:
    w = make_world(team=((0, 0), (5, 5), (7, 7)), obstacles=((6, 5),), cows=((7, 6),))
    rep = w.step([W, E, N])
    assert positions(w) == [(0, 0), (5, 5), (7, 7)]
    assert set(rep.outcomes) == {AgentOutcome.BLOCKED}


def test_corral_cells_never_block() -> None:
    w = make_world(team=((2, 9), (7, 1)), enemies=((2, 1),))
    w.step([W, E, SKIP])  # into own corral, into the other team's corral
    assert positions(w)[:2] == [(1, 9), (8, 1)]


def test_failure_rate_is_p_fail() -> None:
    w = make_world(
        size=(20, 5), team=((10, 2),), p_fail=0.10, corrals=CORNERS, steps=20_000, seed=7
    )
    failed = 0
    for k in range(20_000):
        rep = w.step([E if k % 2 == 0 else W])
        failed += rep.outcomes[0] is AgentOutcome.FAILED
    assert 0.08 <= failed / 20_000 <= 0.12


def test_no_failures_without_p_fail() -> None:
    w = make_world(size=(20, 5), team=((10, 2),), corrals=CORNERS, steps=1000)
    outcomes = {w.step([E if k % 2 == 0 else W]).outcomes[0] for k in range(1000)}
    assert outcomes == {AgentOutcome.MOVED}


def test_cow_flees_an_adjacent_agent() -> None:
    w = make_world(team=((4, 5),), cows=((5, 5),))
    w.step([SKIP])
    assert tuple(w.cow_pos[0]) == (6, 5)


def test_cows_decide_after_the_agents_moved() -> None:
    # The agent steps next to the cow in this very step: the cow already sees it.
    w = make_world(team=((3, 5),), cows=((5, 5),))
    w.step([E])
    assert positions(w) == [(4, 5)]
    assert tuple(w.cow_pos[0]) == (6, 5)


@pytest.mark.parametrize("profile", list(RulesProfile))
def test_blocked_cow_picks_a_free_neighbour_or_stays(profile: RulesProfile) -> None:
    # Agent west of the cow, obstacle east of it: the preferred cell is blocked. Free
    # neighbours: NW, SW (west of the cow), N, S, NE, SE; with "stay", seven draws.
    west = {(1, 1), (1, 3)}
    others = {(2, 1), (2, 3), (3, 1), (3, 3)}
    seen: Counter[Cell] = Counter()
    runs = 700
    for seed in range(runs):
        w = make_world(
            size=(5, 5),
            team=((1, 2),),
            cows=((2, 2),),
            obstacles=((3, 2),),
            corrals=(Rect(0, 0, 0, 0), Rect(4, 4, 4, 4)),
            seed=seed,
            rules=profile,
        )
        w.step([SKIP])
        seen[(int(w.cow_pos[0, 0]), int(w.cow_pos[0, 1]))] += 1
    if profile is RulesProfile.PROTOCOL2008:
        assert set(seen) == west | others | {(2, 2)}
        assert all(60 <= n <= 140 for n in seen.values()), seen
    else:
        # The real server misspells the westward names: drawing one leaves the cow put.
        assert set(seen) == others | {(2, 2)}
        assert all(60 <= seen[c] <= 140 for c in others), seen
        assert 3 * runs / 7 - 60 <= seen[(2, 2)] <= 3 * runs / 7 + 60, seen


def test_two_cows_wanting_one_cell_one_gets_it() -> None:
    winners: Counter[int] = Counter()
    for seed in range(100):
        w = make_world(team=((1, 5),), enemies=((5, 5),), cows=((2, 5), (4, 5)), seed=seed)
        w.step([SKIP, SKIP])
        at = [(int(x), int(y)) for x, y in w.cow_pos.tolist()]
        assert at.count((3, 5)) == 1, f"seed {seed}: {at}"
        loser = 1 - at.index((3, 5))
        assert at[loser] == [(2, 5), (4, 5)][loser]
        winners[at.index((3, 5))] += 1
    assert winners[0] > 20 and winners[1] > 20


def test_cows_move_only_in_their_phase() -> None:
    w = make_world(
        size=(30, 30),
        team=((15, 15),),
        cows=tuple((x, 3) for x in range(2, 28, 3)),
        cow_period=3,
        steps=300,
        seed=3,
        weights=CowWeights(),
    )
    rng = np.random.default_rng(0)
    moves = list(Direction)
    moved_at: dict[int, set[int]] = {i: set() for i in range(w.n_cows)}
    for step in range(300):
        before = w.cow_pos.copy()
        w.step([moves[int(rng.integers(0, 9))]])
        phase = phase_of_world_step(step, 3, w.config.rules)
        for i in np.flatnonzero((w.cow_pos != before).any(axis=1)).tolist():
            moved_at[i].add(phase)
    assert any(moved_at.values())
    for i, phases in moved_at.items():
        assert phases <= {int(w.cow_phase[i])}


def test_board_stays_consistent_on_a_busy_map() -> None:
    cows = tuple((x, y) for x in range(1, 19, 2) for y in range(1, 19, 3))
    w = make_world(
        size=(20, 20),
        team=((0, 0), (19, 0), (0, 10)),
        enemies=((19, 19),),
        cows=cows,
        obstacles=((10, 10), (10, 11)),
        weights=CowWeights(),
        p_fail=0.1,
        steps=500,
        seed=5,
    )
    rng = np.random.default_rng(1)
    moves = list(Direction)
    for _ in range(500):
        w.step([moves[int(rng.integers(0, 9))] for _ in range(4)])
        board = w.inner_board()
        cells = {tuple(p) for p in w.cow_pos[w.cow_alive].tolist()}
        assert len(cells) == int(w.cow_alive.sum())  # never two cows on one cell
        assert int(((board & 2) != 0).sum()) == len(cells)
        assert not cells & {tuple(p) for p in w.agent_pos.tolist()}
        assert not cells & {(10, 10), (10, 11)}


def test_step_after_the_end_raises() -> None:
    w = make_world(steps=1)
    w.step([])
    assert w.finished
    with pytest.raises(RuntimeError):
        w.step([])


def test_world_cows_follow_the_cow_model() -> None:
    # Every due cow heads where herdteam.cowmodel predicts from the board after the agents
    # moved; it gets there unless the cell was taken or contested.
    from herdteam.cowmodel import predict_directions

    rng = np.random.default_rng(8)
    cells = rng.choice(30 * 30, size=120, replace=False)
    cows = tuple((int(c) // 30, int(c) % 30) for c in cells[:100])
    obstacles = tuple((int(c) // 30, int(c) % 30) for c in cells[100:116])
    team = tuple((int(c) // 30, int(c) % 30) for c in cells[116:])
    w = make_world(
        size=(30, 30),
        team=team,
        cows=cows,
        obstacles=obstacles,
        corrals=(Rect(0, 0, 0, 0), Rect(29, 29, 29, 29)),
        weights=CowWeights(),
    )
    checked = 0
    for _ in range(20):
        board = w.inner_board()
        grids = [(board & bit) != 0 for bit in (1, 12, 2)]  # obstacle, agents, cows
        before = [(int(x), int(y)) for x, y in w.cow_pos.tolist()]
        predicted = predict_directions(before, *grids, w.config.weights)
        targets = [(x + d.dx, y + d.dy) for (x, y), d in zip(before, predicted, strict=True)]
        w.step([SKIP] * len(team))
        after = [(int(x), int(y)) for x, y in w.cow_pos.tolist()]
        occupied = set(before) | {tuple(p) for p in w.agent_pos.tolist()} | set(obstacles)
        for i, d in enumerate(predicted):
            t = targets[i]
            if d is SKIP:
                assert after[i] == before[i]
            elif t not in occupied and 0 <= t[0] < 30 and 0 <= t[1] < 30:
                # A free target is reached unless another cow (one wanting the same cell,
                # or a blocked cow picking it at random) won it.
                assert after[i] == t or (after[i] == before[i] and t in after), (
                    f"cow {i} went {before[i]}->{after[i]}, not {t}"
                )
                checked += after[i] == t
            else:  # blocked: a free neighbour or stay
                assert max(abs(after[i][0] - before[i][0]), abs(after[i][1] - before[i][1])) <= 1
    assert checked > 100


def test_cows_sharing_a_start_cell_show_the_last_and_separate_as_the_server_does() -> None:
    # The board keeps one cow mark per cell, so the board shows the later cow of the pair.
    # When both flee east to (5, 5), the first in the move order gets it and the second,
    # blocked now, stays and marks its cell again: both are shown afterwards.
    for seed in range(10):
        w = make_world(size=(10, 10), team=((3, 5),), cows=((4, 5), (4, 5), (8, 8)), seed=seed)
        p = w.perception(0)
        assert [c for c in p.cows if c[1:] == (4, 5)] == [("1", 4, 5)]  # the later cow only
        assert w.hidden_cows(np.arange(3)).tolist() == [True, False, False]
        w.step([SKIP])
        at = [(int(x), int(y)) for x, y in w.cow_pos.tolist()[:2]]
        assert sorted(at) == [(4, 5), (5, 5)]
        for i, cell in enumerate(at):
            assert int(w.cow_at[cell]) == i and w.inner_board()[cell] & 2
        assert {"0", "1"} <= {c[0] for c in w.perception(0).cows}


def test_a_twin_left_behind_off_its_turn_stays_hidden_until_its_turn() -> None:
    # Only the shown cow of the pair is due: it leaves and clears the shared cell's mark,
    # which hides its twin; the twin's own turn marks the cell again.
    w = make_world(size=(10, 10), team=((3, 5),), cows=((4, 5), (4, 5)), cow_period=3)
    now = phase_of_world_step(0, 3, w.config.rules)
    w.restore(0, [(3, 5)], [(4, 5), (4, 5)], [False, True], cow_phase=[(now + 1) % 3, now])
    w.step([SKIP])
    assert tuple(w.cow_pos[1]) == (5, 5) and tuple(w.cow_pos[0]) == (4, 5)
    assert w.hidden_cows(np.array([0, 1])).tolist() == [True, False]
    assert not w.inner_board()[4, 5] & 2
    w.step([SKIP])  # the twin's turn: it moves away or stays, and is marked either way
    assert not w.hidden_cows(np.array([0]))[0]


def test_a_hidden_cow_is_free_ground_until_its_turn_marks_it_again() -> None:
    # Cow 0 hides under cow 1 at (4, 5); cow 1 has left for (5, 5) and cow 0 is hidden.
    w = make_world(size=(10, 10), team=((3, 5),), cows=((4, 5), (4, 5)), cow_period=3)
    w.restore(0, [(3, 5)], [(4, 5), (5, 5)], [False, True], cow_phase=[2, 2])
    p = w.perception(0)
    cell = int(np.flatnonzero((p.xs == 4) & (p.ys == 5))[0])
    assert p.contents[cell] == Content.EMPTY and ("0", 4, 5) not in p.cows
    w.step([E])  # the agent steps onto the hidden cow's cell: it looks free
    assert tuple(w.agent_pos[0]) == (4, 5)
    assert w.hidden_cows(np.array([0])).tolist() == [True]
    while int(w.cow_phase[0]) != phase_of_world_step(w.step_index, 3, w.config.rules):
        w.step([SKIP])
    w.step([SKIP])  # cow 0's turn: boxed in by the agent on its own cell, it is marked
    assert not w.hidden_cows(np.array([0]))[0]


@pytest.mark.parametrize("profile", list(RulesProfile))
def test_sampled_cow_moves_are_the_claim_tables_draws(profile: RulesProfile) -> None:
    """The simulator's shortcut (rows only for blocked cows) draws exactly what sampling the
    full claim table draws, on crowded random boards, and leaves the generator the same."""
    from fake_massim import board as B
    from fake_massim.rules import (
        blocked_draw,
        cow_claims,
        flat_steps,
        sample_claims,
        sample_cow_moves,
    )

    gen = np.random.default_rng(7)
    h = 12
    steps = flat_steps(h)
    blocked_rows = 0
    for trial in range(200):
        board = np.where(gen.random((12, h)) < 0.45, B.COW, 0).astype(np.uint8)
        board[gen.random((12, h)) < 0.15] |= B.OBSTACLE
        board[[0, -1], :] = board[:, [0, -1]] = B.OBSTACLE  # padding: every move stays inside
        inner = np.array([(x, y) for x in range(1, 11) for y in range(1, h - 1)])
        cells = inner[gen.permutation(len(inner))[: gen.integers(1, 40)]]
        base = (cells[:, 0] * h + cells[:, 1]).astype(np.intp)
        wanted = gen.integers(0, 9, len(base)).astype(np.intp)
        flat = board.ravel()
        a, b = np.random.default_rng(trial), np.random.default_rng(trial)
        want = sample_claims(cow_claims(flat, base, wanted, steps, profile), a)
        got = sample_cow_moves(flat, base, wanted, steps, profile, b)
        assert got.tolist() == want.tolist()
        assert a.random() == b.random()
        free = (flat[base + steps[wanted]] & B.BLOCKING) == 0
        blocked_rows += int(((wanted != 0) & ~free).sum())
        assert blocked_draw(flat, base, steps, profile).shape == (len(base), 9)
    assert blocked_rows > 500  # the draws were exercised, not only the certain moves
