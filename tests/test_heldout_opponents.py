"""The held-out opponents ``jason`` and ``contester`` (docs/opponents.md): their rules one
by one, a short game in which each herds, the same decisions under another machine's
rounding, and their absence from the training plan. tests/test_opponents.py checks them
with the other opponents (legal actions, determinism, degenerate worlds, disconnected
agents, the policy check)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest

from fake_massim.config import Rect, TeamConfig, WorldConfig, default_accounts
from fake_massim.tomlconfig import load_config
from herdteam import numerics
from herdteam.drivers.inprocess import play_inprocess
from herdteam.opponents.base import KnownHerd, Target
from herdteam.opponents.contester import ContesterPolicy, push_way
from herdteam.opponents.jason import (
    JasonPolicy,
    group_size,
    next_turn,
    turn_when_stalled,
)
from herdteam.policies import make_policy
from herdteam.policy import TeamPolicy
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.tactics.assignment import Group
from herdteam.tactics.contest import CowTrail, advance, escorted
from herdteam.tactics.formation import assign_greedy, assign_in_order
from herdteam.tactics.navigation import IntGrid
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

ROOT = Path(__file__).resolve().parents[1]
MAP2008 = ROOT / "configs" / "map2008.toml"
HELD_OUT = ("jason", "contester")


# --- jason ------------------------------------------------------------------------------


def test_jason_staffs_a_herder_and_a_herdboy_more_per_five_cows_up_to_four() -> None:
    assert [group_size(n) for n in (0, 1, 5, 6, 10, 11, 15, 16, 40)] == [0, 1, 1, 2, 2, 3, 3, 4, 4]


def test_jason_turns_towards_the_bend_then_wider_then_the_other_side() -> None:
    seq, turn = [], 0.0
    for _ in range(5):
        turn = next_turn(turn, -1.0)
        seq.append(turn)
    assert seq == [-45.0, -90.0, 45.0, 90.0, -45.0]


def test_jason_turns_only_when_the_herd_stalled_with_its_herders_there() -> None:
    g = Group(["a"], {"c"})
    for step in range(20):
        g.track.append((step, (10.0, 10.0)))
        turn_when_stalled(g, step, ready=False, bend=1.0)
    assert g.turn == 0.0  # getting there does not count
    for step in range(20, 36):
        g.track.append((step, (10.0, 10.0 + 0.01 * step)))
        turn_when_stalled(g, step, ready=True, bend=1.0)
    assert g.turn == 45.0  # 15 steps in position without moving
    for step in range(36, 60):
        g.track.append((step, (10.0 + 0.5 * (step - 35), 10.0)))
        turn_when_stalled(g, step, ready=True, bend=1.0)
    assert g.turn == 0.0  # it moves: straight again


def test_jason_fills_its_slots_in_order_unlike_the_greedy_pairing() -> None:
    agents = {"a": (0, 0), "b": (10, 0)}
    slots = [(4.0, 0.0), (11.0, 0.0)]
    # The middle slot takes the nearest agent, even though b is nearer its own slot.
    assert assign_in_order(agents, slots) == {"a": 0, "b": 1}
    agents = {"a": (5, 0), "b": (10, 0)}
    slots = [(9.0, 0.0), (0.0, 0.0)]
    assert assign_in_order(agents, slots) == {"b": 0, "a": 1}
    assert assign_greedy(agents, slots) == {"b": 0, "a": 1}
    assert assign_in_order({"a": (1, 1)}, slots) == {"a": 0}


def _started(policy: TeamPolicy, sim: SimStart) -> None:
    policy.start(sim, [f"a{i}" for i in range(6)], np.random.default_rng(0))


SW = SimStart("0", "", 700, 70, 70, 0, 14, 55, 69, 17)  # the 2008 map's south-west corral


def test_jason_puts_its_base_point_behind_the_herd_at_the_farthest_cow_plus_one() -> None:
    jason = JasonPolicy()
    _started(jason, SW)
    cfield = jason.centre.field(np.zeros((70, 70), dtype=np.bool_), 0)
    cows = np.array([[40, 40], [41, 40], [40, 41], [42, 42]], dtype=np.int64)
    h = jason.herd_of(["0", "1", "2", "3"], cows, cfield)
    # the path to the corral's centre (7, 62) heads south-west from the herd
    hx, hy = h.heading
    assert hx < 0 and hy > 0
    far = cows[int(np.argmax(cfield[cows[:, 0], cows[:, 1]]))]
    d = jason.base_distance(h, cfield)
    assert d == numerics.dist((float(far[0]), float(far[1])), h.gcm) + 1.0
    middle = jason.slots(h, 3, 0.0, d, np.zeros((70, 70), dtype=np.bool_))[0]
    assert numerics.dist(middle, h.gcm) == pytest.approx(d)
    assert (middle[0] - h.gcm[0]) * hx + (middle[1] - h.gcm[1]) * hy < 0  # behind it


# --- contester --------------------------------------------------------------------------


def test_the_cow_trail_gives_where_a_cow_was_a_lag_ago() -> None:
    trail = CowTrail(lag=4)
    for step in range(10):
        trail.record(step, {"c": (step, 0)} if step != 5 else {})
    assert trail.earlier("c", 10) == (6, 0)  # the latest at least 4 steps back
    assert trail.earlier("c", 9) == (4, 0)  # step 5 unseen: step 4, within 2 lags
    assert trail.earlier("c", 18) is None  # nothing seen within (10, 14]
    assert trail.earlier("nobody", 9) is None


def test_advance_sums_the_field_steps_the_cows_came_nearer() -> None:
    field = np.tile(np.arange(20, dtype=np.int32)[:, None], (1, 5))  # distance = x
    field[19, :] = 10_005  # off every known path
    trail = CowTrail(lag=2)
    trail.record(0, {"a": (10, 0), "b": (12, 1), "c": (19, 2)})
    now = np.array([[7, 0], [12, 1], [18, 2], [3, 3]], dtype=np.int64)
    assert advance(trail, 2, ["a", "b", "c", "d"], now, field) == (3, 2)


def test_escorted_is_an_enemy_within_reach_of_a_cow() -> None:
    cows = np.array([[5, 5], [6, 5]], dtype=np.int64)
    assert escorted(cows, [(11, 9)], 5)
    assert not escorted(cows, [(12, 5)], 5)
    assert not escorted(cows, [], 5)


def test_push_way_is_the_mean_of_home_and_away_from_theirs() -> None:
    x, y = push_way((-1.0, 0.0), (0.0, -1.0))  # home west, theirs north
    assert x == pytest.approx(-(0.5**0.5)) and y == pytest.approx(0.5**0.5)
    assert push_way((1.0, 0.0), (-1.0, 0.0)) == (1.0, 0.0)
    assert push_way((1.0, 0.0), (1.0, 0.0)) == (1.0, 0.0)  # they cancel: home


class Still:
    """A team that never moves (an enemy herder standing by a herd)."""

    name = "still"

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        return None

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        return dict.fromkeys(perceptions, Direction.SKIP)

    def end(self, score: int | None) -> None:
        return None


def test_contester_fights_for_a_herd_an_enemy_works_from_between_it_and_their_corral() -> None:
    # 40x40, our corral south-west, theirs north-east; a herd in the middle with an enemy
    # agent on its south-west side (driving it north-east) and two of ours near.
    cows = tuple((x, y) for x in (20, 21, 22) for y in (18, 19))
    cfg = WorldConfig(
        width=40,
        height=40,
        obstacles=(),
        corrals=(Rect(0, 32, 7, 39), Rect(32, 0, 39, 7)),
        teams=(
            TeamConfig("a", default_accounts("a", 2), ((14, 26), (16, 27))),
            TeamConfig("b", default_accounts("b", 1), ((18, 21),)),
        ),
        cows=cows,
        steps=40,
        cow_period=1000,  # the cows stay put: only where the agents stand is tested
        p_fail=0.0,
        p_distort=0.0,
    )
    contester = ContesterPolicy()
    fought: list[bool] = []
    plan = contester.plan

    def spy(view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        targets = plan(view, now, field)
        fought.append(bool(contester.contests.groups))
        return targets

    contester.plan = spy  # type: ignore[method-assign]  # a spy on the step's plan
    positions: list[list[tuple[int, int]]] = []
    play_inprocess(
        cfg,
        [contester, Still()],
        seeds=[1, 2],
        on_step=lambda step, world: positions.append(
            [(x, y) for x, y in world.agent_pos.tolist()[:2]]
        ),
    )
    assert all(fought[3:])  # the herd is contested as soon as the enemy is seen by it
    gcm = (21.0, 18.5)
    enemy_corral = (35.5, 3.5)
    for x, y in positions[-1]:  # both of ours ended on the enemy-corral side of the herd
        assert numerics.dist((x, y), enemy_corral) < numerics.dist(gcm, enemy_corral)
        assert max(abs(x - 21), abs(y - 18.5)) <= 5  # next to the herd, not elsewhere


# --- both ---------------------------------------------------------------------------------


@pytest.mark.parametrize("side", ["SW", "NE"])
@pytest.mark.parametrize("name", HELD_OUT)
def test_a_short_game_herds_cows_and_beats_random_movers(name: str, side: str) -> None:
    """300 steps on the 2008 map (seed 1: 16-18 cows from either corral, random movers 0)."""
    cfg = load_config(MAP2008).with_changes(steps=300, seed=1)
    teams = [make_policy(name), make_policy("random")]
    if side == "NE":
        teams.reverse()
    scores = play_inprocess(cfg, teams, seeds=[1, 1], keep_actions=True).scores[-1]
    ours, theirs = (scores[0], scores[1]) if side == "SW" else (scores[1], scores[0])
    assert ours >= 10 and ours >= theirs + 8, (ours, theirs)


@pytest.mark.parametrize("name", HELD_OUT)
def test_no_decision_hinges_on_the_last_bits(name: str) -> None:
    """As tests/test_determinism.py's golden games: under another machine's rounding (every
    distance, angle and cow vector moved by up to two units in the last place) the game
    against the baseline plays the same, move for move."""
    cfg = load_config(MAP2008).with_changes(steps=250, seed=4)

    def game() -> list[dict[str, Direction]]:
        teams = [make_policy(name), make_policy("baseline")]
        return play_inprocess(cfg, teams, seeds=[4, 5], keep_actions=True).actions

    plain = game()
    with numerics.other_rounding(3):
        moved = game()
    assert moved == plain


def test_the_held_out_opponents_are_not_in_the_training_plan_but_a_plan_may_name_them(
    tmp_path: Path,
) -> None:
    from herdteam.experiments.training.plan import load_plan

    plan = load_plan("train-contest")
    trained = {o.name for o in plan.opponents} | {s.name for s in plan.eval_opponents}
    assert not trained & set(HELD_OUT)
    text = (ROOT / "configs" / "train-contest.toml").read_text(encoding="utf-8")
    extra = "".join(f'\n[[opponents]]\npolicy = "{n}"\nweight = 1.0\n' for n in HELD_OUT)
    mine = tmp_path / "plan.toml"
    mine.write_text(text.replace("[snapshots]", extra + "\n[snapshots]"), encoding="utf-8")
    assert set(HELD_OUT) <= {o.name for o in load_plan(mine).opponents}


def test_known_herd_goal_of_a_jason_herd_is_on_the_way_to_the_corral_centre() -> None:
    jason = JasonPolicy()
    _started(jason, SW)
    obstacles = np.zeros((70, 70), dtype=np.bool_)
    obstacles[15, 40:70] = True  # a fence east of the corral, as on the 2008 map
    cfield = jason.centre.field(obstacles, 0)
    cows = np.array([[20, 62], [21, 62]], dtype=np.int64)
    h: KnownHerd = jason.herd_of(["0", "1"], cows, cfield)
    assert h.goal[1] < h.gcm[1]  # round the fence's north end, not west into it
