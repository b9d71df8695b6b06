"""The compiled kernels (the ``fast`` extra) give the numpy path's results bit for bit, and
the switch turns them off."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from fake_massim.configs import resolve
from fake_massim.tomlconfig import load_config
from herdteam import kernels, numerics
from herdteam.cowmodel import DIRECTION_OFFSETS, CowWeights, blocked_draw_ways
from herdteam.drivers.inprocess import play_inprocess
from herdteam.experiments.batchplay import play_learning_batch
from herdteam.experiments.herding import VARIANTS, scenario_config
from herdteam.learning import contestmap, core, herds, mapper, teammap
from herdteam.learning.actionmap import CowBoard
from herdteam.learning.config import LearningConfig
from herdteam.learning.contestmap import Intent, PushScene, contest_moves
from herdteam.learning.team import LearningTeamPolicy
from herdteam.policies import make_policy
from herdteam.tactics import herd, navigation, push
from herdteam.tactics.corral import Corral
from herdteam.tactics.navigation import UNREACHED, dilation_field, distance_field
from herdteam.tactics.push import CorralPotential, push_gains

needs_numba = pytest.mark.skipif(
    kernels.layered_bfs is None,
    reason="numba is not installed (the 'fast' extra) or HERDTEAM_NUMBA=0",
)


def _grids(seed: int, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    passable = rng.random((w, h)) > rng.uniform(0.05, 0.5)
    sources = rng.random((w, h)) < rng.uniform(0.0, 0.02)
    return passable, sources


@needs_numba
@pytest.mark.parametrize("seed", range(12))
def test_the_compiled_search_gives_the_dilation_s_counts(seed: int) -> None:
    w, h = [(100, 100), (70, 70), (13, 29), (1, 1)][seed % 4]
    passable, sources = _grids(seed, w, h)
    got = navigation.multi_source_field(passable, sources)
    want = dilation_field(passable, sources)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    assert (got < UNREACHED).sum() > sources.sum() or not passable.any() or not sources.any()
    # stopping at a cell: the layer that reaches it is complete, the rest unreached
    rng = np.random.default_rng(seed + 100)
    for _ in range(5):
        stop = (int(rng.integers(w)), int(rng.integers(h)))
        got = navigation.multi_source_field(passable, sources, stop)
        assert np.array_equal(got, dilation_field(passable, sources, stop)), stop


@needs_numba
def test_the_compiled_search_stops_as_the_dilation_does_at_a_source_and_off_the_map() -> None:
    passable = np.ones((9, 9), dtype=np.bool_)
    passable[4, :] = False  # a wall the search does not cross
    field = distance_field(passable, (2, 2), stop_at=(2, 2))  # the goal: one layer still
    assert np.array_equal(field, dilation_field(passable, field == 0, (2, 2)))
    assert int(field[3, 3]) == 1 and int(field[0, 0]) == UNREACHED
    assert int(distance_field(passable, (2, 2))[8, 8]) == UNREACHED
    assert np.array_equal(distance_field(passable, (20, 20)), np.full((9, 9), UNREACHED))


def test_the_kernels_fixed_point_is_numerics_one() -> None:
    """The mapper's kernel compares scores in herdteam.numerics' fixed point (a copy: the
    kernels sit beside numerics in the layers and import nothing of herdteam)."""
    assert float(numerics.FIXED_UNITS) == kernels._FIXED_UNITS
    assert np.iinfo(np.int64).max == kernels._INT64_MAX


@needs_numba
def test_the_compiled_atan2_is_numerics_atan2_bit_for_bit() -> None:
    """Random angles of every size, the axes, signed zeros and infinities: the kernel's
    values are the scalar atan2's and the numpy path's."""
    rng = np.random.default_rng(5)
    special = [0.0, -0.0, 1.0, -1.0, 1e-300, np.inf, -np.inf]
    y = np.concatenate([rng.normal(size=3000) * 10.0 ** rng.integers(-3, 4, 3000), special * 7])
    x = np.concatenate([rng.normal(size=3000) * 10.0 ** rng.integers(-3, 4, 3000),
                        np.repeat(special, 7)])  # fmt: skip
    fast = numerics.atan2_np(y, x, kernels.atan2)
    scalar = np.array([numerics.atan2(a, b) for a, b in zip(y.tolist(), x.tolist(), strict=True)])
    slow = numerics.atan2_np(y, x)
    # NaN (both infinite) carries no sign IEEE would fix: equal as NaN, the rest bit for bit
    nan = np.isnan(scalar)
    assert nan.sum() == 4 and np.isnan(fast[nan]).all() and np.isnan(slow[nan]).all()
    assert fast[~nan].tobytes() == slow[~nan].tobytes() == scalar[~nan].tobytes()
    assert numerics.atan2_np(y[:5].reshape(5, 1), x[:3], kernels.atan2).shape == (5, 3)
    with numerics.other_rounding(1):  # the determinism tests' other machine: numpy's path
        other = numerics.atan2_np(y, x, kernels.atan2)
    assert other[~nan].tobytes() != fast[~nan].tobytes()


def test_the_switch_turns_the_kernels_off() -> None:
    env = {**os.environ, kernels.SWITCH: "0"}
    code = "from herdteam import kernels; print(kernels.layered_bfs is None)"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "True"


def test_a_numba_that_cannot_compile_leaves_the_numpy_path_with_a_warning(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def broken_jit(fn: object) -> object:
        raise RuntimeError("this numba does not fit this numpy")

    monkeypatch.setattr(kernels, "_numba_jit", lambda: broken_jit)
    with pytest.warns(UserWarning, match="numba kernels off, numpy path instead"):
        assert kernels._compiled() is None


def _crowded(
    obstacles: np.ndarray, cows: list[tuple[int, int]], agents: list[tuple[int, int]],
    weights: CowWeights,
) -> tuple[CowBoard, CorralPotential]:
    """The board of ``cows`` and ``agents`` (their cells cleared of obstacles) and the
    corral potential of a 30x30 map, our corral south-west, theirs north-east."""
    size = obstacles.shape[0]
    obstacles[tuple(np.array(cows + agents).T)] = False
    board = CowBoard.of(weights, obstacles, cows, agents)
    pot = CorralPotential(Corral(0, 22, 7, 29), size, size, depth_cap=4)
    pot.set_enemy(Corral(22, 0, 29, 7))
    pot.update(obstacles, 0)
    return board, pot


@pytest.mark.skipif(kernels.push_gains is None, reason="numba is not installed (the 'fast' extra)")
@pytest.mark.parametrize("seed", range(16))
def test_the_compiled_push_gains_are_the_numpy_path_s_bit_for_bit(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Random crowded boards (cows, agents, obstacles, blocked cows, the opponent's corral
    on the potential), due weights of 1, 0.3 and 1/3, both west rules: the kernel's gains
    equal the numpy path's exactly."""
    rng = np.random.default_rng(seed)
    size = 30
    obstacles = rng.random((size, size)) < 0.08
    cells = rng.permutation([c for c in range(size * size) if 2 <= c // size < size - 2])
    cows = [(int(c // size), int(c % size)) for c in cells[:200]]
    # our agent beside the first cow, so cows are within its reach
    here = (cows[0][0] + 1, cows[0][1])
    others = [(int(c // size), int(c % size)) for c in cells[200:205]]
    agents = [here] + [a for a in others if a != here]
    cows = [c for c in cows if c != here]
    weights = CowWeights()
    board, pot = _crowded(obstacles, cows, agents, weights)
    padded = pot.padded(board.pad)
    cands = np.array([(here[0] + dx, here[1] + dy) for dx, dy in DIRECTION_OFFSETS])
    cands = np.clip(cands, 0, size - 1)
    near = [c for c in cows if max(abs(c[0] - here[0]), abs(c[1] - here[1])) <= weights.radius + 1]
    assert near
    due = rng.choice([1.0, 0.3, 1.0 / 3.0], size=len(near))
    cow_xy = np.array(near, dtype=np.int64)
    draws: list[int] = []

    def counted(free: np.ndarray, west_bug: bool) -> tuple[np.ndarray, np.ndarray]:
        draws.append(int(np.asarray(free).shape[0]))
        return blocked_draw_ways(free, west_bug)

    for west in (False, True):
        fast = push_gains(board, padded, cow_xy, due, here, cands, weights, west)
        monkeypatch.setattr(kernels, "push_gains", None)
        monkeypatch.setattr(push, "blocked_draw_ways", counted)
        slow = push_gains(board, padded, cow_xy, due, here, cands, weights, west)
        monkeypatch.undo()
        assert fast.tobytes() == slow.tobytes(), (west, fast, slow)
    assert draws  # some cow's wanted cell was taken: the blocked draw was compared too


def _mapper_scene(
    seed: int,
) -> tuple[
    list[str], dict[str, tuple[int, int]], dict[str, Intent], PushScene, frozenset[str], np.ndarray
]:
    """A crowded 30x30 board: cows round six agents, obstacles, a corral whose inside is
    no-go for all but the roaming agents, intents near and far, due weights of 1, 0.3, 1/3."""
    rng = np.random.default_rng(seed)
    size = 30
    obstacles = rng.random((size, size)) < 0.06
    cells = rng.permutation(size * size)
    agents = [(int(c // size), int(c % size)) for c in cells[:6]]
    cows = [(int(c // size), int(c % size)) for c in cells[6 : 6 + int(rng.integers(0, 160))]]
    for a in agents[:3]:  # some cows within every sight, blocked ones among them
        cows += [(min(a[0] + dx, size - 1), a[1]) for dx in (1, 2)]
    cows = sorted(set(cows) - set(agents))
    weights = CowWeights()
    board, pot = _crowded(obstacles, cows, agents, weights)
    no_go = np.zeros((size, size), dtype=np.bool_)
    no_go[0:5, 24:30] = True
    due = rng.choice([1.0, 0.3, 1.0 / 3.0], size=len(cows))
    scene = PushScene(
        board,
        pot.padded(board.pad),
        np.array(cows, dtype=np.int64).reshape(-1, 2),
        due,
        no_go,
        weights,
        bool(seed % 2),
    )
    names = [f"a{i}" for i in range(6)]
    order = [names[i] for i in rng.permutation(6)]
    positions = dict(zip(names, agents, strict=True))
    intents = {
        n: Intent(
            (float(x + rng.normal(0, 3)), float(y + rng.integers(-4, 5))),
            float(rng.choice([0.0, 0.6, 3.0])),
        )
        for n, (x, y) in positions.items()
    }
    roam = frozenset(n for n in names if rng.random() < 0.3)
    return order, positions, intents, scene, roam, board.codes.copy()


@pytest.mark.skipif(
    kernels.contest_moves is None, reason="numba is not installed (the 'fast' extra)"
)
@pytest.mark.parametrize("seed", range(24))
def test_the_compiled_mapper_moves_as_the_numpy_path(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The contest mapper's kernel chooses every agent's move as the numpy path does and
    leaves the board as it does (agents on their new cells)."""
    order, positions, intents, scene, roam, codes = _mapper_scene(seed)
    fast = contest_moves(order, positions, intents, scene, roam)
    fast_codes = scene.board.codes.copy()
    scene.board.codes[...] = codes
    monkeypatch.setattr(kernels, "contest_moves", None)
    assert contestmap._compiled_moves(order, positions, intents, scene, roam) is None
    slow = contest_moves(order, positions, intents, scene, roam)
    assert fast == slow
    assert np.array_equal(fast_codes, scene.board.codes)
    assert any(d.name != "SKIP" for d in slow.values())


@pytest.mark.skipif(
    kernels.contest_moves is None, reason="numba is not installed (the 'fast' extra)"
)
def test_a_contest_game_is_the_same_with_the_compiled_mapper(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """On a generated 100x100 map (the 2008 map is in the golden traces), 150 steps: the
    same cells every step with the kernel and with the numpy path."""
    cfg = load_config(resolve("contest100"))

    def trail() -> list[bytes]:
        seen: list[bytes] = []
        teams = [make_policy("learning"), make_policy("baseline")]
        play_inprocess(
            cfg,
            teams,
            seeds=[3, 4],
            steps=150,
            on_step=lambda _, w: seen.append(w.agent_pos.tobytes() + w.cow_pos.tobytes()),
        )
        return seen

    fast = trail()
    monkeypatch.setattr(kernels, "contest_moves", None)
    assert fast == trail()


@needs_numba
@pytest.mark.parametrize(
    ("scenario", "variant", "extra"),
    [(2, "paper", {}), (3, "tuned", {}), (1, "tuned", {"haql": 0.5, "heuristics": False})],
)
def test_the_compiled_paper_step_is_the_numpy_path_s(
    scenario: int, variant: str, extra: dict[str, object], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every request of four games played as a batch (the Table 3 runner's path) maps to
    the same compass move with the kernel and with the numpy path, and every step's herds,
    behaviours, states, frames and chosen actions, and the team's maps, are the same."""
    def twice(fn: Callable[..., Any], kernel: str, same: Callable[[Any, Any], bool],
              seen: list[Any]) -> Callable[..., Any]:  # fmt: skip
        """``fn`` by the kernel, then by the numpy path, the two results compared."""

        def both(*args: object) -> Any:
            fast = fn(*args)
            with monkeypatch.context() as m:
                m.setattr(kernels, kernel, None)
                assert same(fast, fn(*args)), kernel
            seen.append(fast)
            return fast

        return both

    def same_plans(a: core.HerdPlan, b: core.HerdPlan) -> bool:
        fields = ("behaviour", "state", "values", "forward", "inward")
        return all(getattr(a, n).tobytes() == getattr(b, n).tobytes() for n in fields)

    calls: list[np.ndarray] = []
    plans: list[core.HerdPlan] = []
    unused: list[object] = []
    for name, fn, same, seen in (
        ("map_moves", mapper.map_moves, np.array_equal, calls),
        ("team_herds", herds.team_herds, _herds_equal, unused),
        ("classify", core.classify, same_plans, plans),
        ("select", core.select, np.array_equal, unused),
    ):
        monkeypatch.setattr(core, name, twice(fn, name, same, seen))
    update = teammap.TeamMaps.update
    folded: list[int] = []

    def both_maps(self: teammap.TeamMaps, obs: object) -> None:
        twin = copy.deepcopy(self)
        update(self, obs)  # type: ignore[arg-type]
        with monkeypatch.context() as m:
            m.setattr(kernels, "fold_maps", None)
            update(twin, obs)  # type: ignore[arg-type]
        for name in ("obstacles", "last_seen", "cow_xy", "cow_step", "ever", "_seen_in", "_cow_in"):
            assert np.array_equal(getattr(self, name), getattr(twin, name)), name
        folded.append(int((self.cow_step >= 0).sum()))

    monkeypatch.setattr(teammap.TeamMaps, "update", both_maps)
    configs = [scenario_config(scenario, seed, 200) for seed in range(4)]
    options = {**VARIANTS[variant], "total_cows": len(configs[0].cows), **extra}
    play_learning_batch(configs, LearningConfig.from_mapping(options), list(range(4)))
    assert len(calls) > 150 and sum(map(len, calls)) > 600  # most steps, several herders
    assert len(plans) > 150 and any((p.behaviour % 2).any() for p in plans)  # Eq. 4 groups
    assert len(folded) == 200 and folded[-1] > 0  # every step's maps, cows remembered


def _herds_equal(a: herds.Herds, b: herds.Herds) -> bool:
    fields = ("member", "has", "label", "leader", "size", "gcm", "radius", "count")
    return all(
        getattr(a, f).dtype == getattr(b, f).dtype
        and getattr(a, f).tobytes() == getattr(b, f).tobytes()
        for f in fields
    )


@needs_numba
@pytest.mark.parametrize("seed", range(16))
def test_the_compiled_team_herds_are_the_numpy_path_s(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Random sightings of 1-5 games of six agents (crowded and sparse, agents unable to
    detect, shared cells, both cooperation settings): the same herds, groups and shapes."""
    rng = np.random.default_rng(seed)
    g_n, n_n, c_n = int(rng.integers(1, 6)), 6, int(rng.choice([1, 20, 200]))
    span = int(rng.choice([8, 30, 100]))
    cow_xy = rng.integers(0, span, size=(g_n, c_n, 2))
    agents = rng.integers(0, span, size=(g_n, n_n, 2))
    visible = rng.random((g_n, n_n, c_n)) < rng.uniform(0.05, 0.9)
    able = rng.random((g_n, n_n)) < 0.85
    for cooperate in (True, False):
        args = (visible, cow_xy, agents, able, int(rng.integers(0, 5)), span, cooperate, 8)
        fast = herds.team_herds(*args)
        with monkeypatch.context() as m:
            m.setattr(kernels, "team_herds", None)
            slow = herds.team_herds(*args)
        assert _herds_equal(fast, slow), (cooperate, fast, slow)
        assert fast.has.any() or not (visible & able[:, :, None]).any()


@needs_numba
@pytest.mark.parametrize("seed", range(20))
def test_the_compiled_clusters_are_the_numpy_path_s_labels(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Random cows (shared cells among them, negative cells, sparse and dense, thresholds
    0 to 6): the same labels, the smallest index of each component."""
    rng = np.random.default_rng(seed)
    n = int(rng.choice([2, 3, 17, 150, 900]))
    span = int(rng.choice([3, 30, 200]))
    pos = rng.integers(-5, span, size=(n, 2))
    threshold = int(rng.integers(0, 7))
    fast = herd.cluster_labels(pos, threshold)
    monkeypatch.setattr(kernels, "cluster_labels", None)
    slow = herd.cluster_labels(pos, threshold)
    assert fast.dtype == slow.dtype and np.array_equal(fast, slow)
    assert (fast <= np.arange(n)).all()


@pytest.mark.skipif(kernels.push_gains is None, reason="numba is not installed (the 'fast' extra)")
def test_a_game_compiles_nothing_after_import() -> None:
    """The kernels are compiled at import for the argument types a game gives them: a
    contest game on a generated 100x100 map adds no specialisation (which would compile
    inside a live decision, for about a second)."""
    compiled = (
        kernels.push_gains,
        kernels.layered_bfs,
        kernels.contest_moves,
        kernels.map_moves,
        kernels.cluster_labels,
        kernels.atan2,
        kernels.team_herds,
        kernels.classify,
        kernels.select,
        kernels.fold_maps,
    )

    def signatures() -> tuple[int, ...]:
        return tuple(len(k.signatures) for k in compiled)  # type: ignore[union-attr]

    before = signatures()
    cfg = load_config(resolve("contest100"))
    play_inprocess(cfg, [make_policy("learning"), make_policy("baseline")], seeds=[1, 2], steps=60)
    paper = LearningConfig.from_mapping({**VARIANTS["paper"], "total_cows": 400})
    play_inprocess(scenario_config(2, 1, 60), [LearningTeamPolicy(paper)])
    play_learning_batch([scenario_config(2, s, 60) for s in range(3)], paper, [0, 1, 2])
    assert signatures() == before == (1,) * 10
