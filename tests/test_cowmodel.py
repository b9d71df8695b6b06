"""The 2008 cow algorithm: hand-computed vectors, sectors, truncation, weight validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from herdteam.cowmodel import (
    CODE_AGENT,
    CODE_COW,
    CODE_OBSTACLE,
    CODE_OFFGRID,
    WESTWARD,
    BoardSight,
    CowWeights,
    SectorRule,
    blocked_draw_probabilities,
    blocked_draw_ways,
    cow_vectors,
    direction_indices,
    direction_of,
    predict_directions,
    truncate2,
    weight_tables,
)
from herdteam.errors import ConfigError
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction

S2 = math.sqrt(2.0)


def grids(w: int, h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.zeros((w, h), bool), np.zeros((w, h), bool), np.zeros((w, h), bool))


def small(sight: int = 3, **kw: float) -> CowWeights:
    base = dict(agent=-200.0, cow_attract=5.0, cow_scare=-5.0, empty=1.0, obstacle=-1.0)
    base.update(kw)
    return CowWeights(**base, sight=sight, private=3 if sight >= 3 else 1)  # type: ignore[arg-type]


def test_figure2_worked_example() -> None:
    # Scenario document Fig. 2: tree NW, agent NE, all else empty; w(empty)=1, w(tree)=-1,
    # w(agent)=-2. The document's sum is (1/sqrt2) * (-1, 5): angle 258 degrees, south.
    obst, agents, cows = grids(3, 3)
    obst[0, 0] = True  # north-west of (1, 1): smaller x and smaller y
    agents[2, 0] = True  # north-east
    w = CowWeights(
        agent=-2.0,
        cow_attract=1.0,
        cow_scare=-1.0,
        empty=1.0,
        obstacle=-1.0,
        sight=3,
        private=1,
        strict=False,
    )
    v = cow_vectors([[1, 1]], obst, agents, cows, w)[0]
    assert v == pytest.approx([-1 / S2, 5 / S2])
    angle = math.degrees(math.atan2(-v[1], v[0])) % 360
    assert int(angle) == 258
    assert direction_of(v) is Direction.SOUTH


def test_agent_north_pushes_south() -> None:
    obst, agents, cows = grids(5, 5)
    agents[2, 1] = True
    v = cow_vectors([[2, 2]], obst, agents, cows, small())[0]
    # -200 * (0, -1) for the agent, and the seven empty neighbours sum to -(0, -1).
    assert v == pytest.approx([0.0, 201.0])
    assert direction_of(v) is Direction.SOUTH


@pytest.mark.parametrize(("dx", "expected_x"), [(1, -6.0), (2, 4.0)])
def test_near_cows_repel_far_cows_attract(dx: int, expected_x: float) -> None:
    obst, agents, cows = grids(9, 9)
    cows[4, 4] = True
    cows[4 + dx, 4] = True
    v = cow_vectors([[4, 4]], obst, agents, cows, small(sight=5))[0]
    # other cow: -5 (near) or +5 (far) times (1, 0); its cell is not empty: -1 * (1, 0).
    assert v == pytest.approx([expected_x, 0.0])


def test_obstacle_and_off_grid_cells() -> None:
    obst, agents, cows = grids(5, 5)
    obst[3, 2] = True
    v = cow_vectors([[2, 2]], obst, agents, cows, small())[0]
    assert v == pytest.approx([-2.0, 0.0])
    # In the corner only three neighbours exist: (1,0) + (0,1) + (1,1)/sqrt2.
    obst[:] = False
    v = cow_vectors([[0, 0]], obst, agents, cows, small())[0]
    assert v == pytest.approx([1 + 1 / S2, 1 + 1 / S2])
    assert direction_of(v) is Direction.SOUTHEAST


def test_agent_weight_beats_cow_in_same_cell_and_own_cell_ignored() -> None:
    obst, agents, cows = grids(5, 5)
    agents[3, 2] = True
    cows[3, 2] = True
    agents[2, 2] = True  # an agent on the cow's own cell does not count
    v = cow_vectors([[2, 2]], obst, agents, cows, small())[0]
    assert v == pytest.approx([-201.0, 0.0])


def reference_vector(pos: tuple[int, int], obst, agents, cows, w: CowWeights) -> np.ndarray:
    """Straight per-cell loop, as the server's calcVec/weight."""
    x, y = pos
    r, pr = w.radius, w.private_radius
    v = np.zeros(2)
    for i in range(-r, r + 1):
        for j in range(-r, r + 1):
            cx, cy = x + i, y + j
            if (i, j) == (0, 0) or not (0 <= cx < obst.shape[0] and 0 <= cy < obst.shape[1]):
                continue
            if agents[cx, cy]:
                weight = w.agent
            elif cows[cx, cy]:
                weight = w.cow_scare if max(abs(i), abs(j)) <= pr else w.cow_attract
            elif obst[cx, cy]:
                weight = w.obstacle
            else:
                weight = w.empty
            v += weight * np.array([i, j]) / math.hypot(i, j)
    return v


def test_vectorised_matches_reference_loop_on_random_boards() -> None:
    rng = np.random.default_rng(11)
    w = CowWeights()
    for _ in range(20):
        obst = rng.random((30, 25)) < 0.15
        agents = rng.random((30, 25)) < 0.03
        cows = rng.random((30, 25)) < 0.2
        pos = np.argwhere(cows)[:15]
        got = cow_vectors(pos, obst, agents, cows, w)
        want = np.array([reference_vector(tuple(p), obst, agents, cows, w) for p in pos])
        np.testing.assert_allclose(got, want, atol=1e-9)


@pytest.mark.parametrize(
    ("vector", "expected"),
    [
        ((1.0, 0.0), Direction.EAST),
        ((0.0, -1.0), Direction.NORTH),  # smaller y is north
        ((0.0, 1.0), Direction.SOUTH),
        ((-1.0, 0.0), Direction.WEST),
        ((1.0, -1.0), Direction.NORTHEAST),
        ((-1.0, -1.0), Direction.NORTHWEST),
        ((-1.0, 1.0), Direction.SOUTHWEST),
        ((1.0, 1.0), Direction.SOUTHEAST),
        ((0.92, -0.38), Direction.EAST),  # 22.44 degrees
        ((0.92, -0.39), Direction.NORTHEAST),  # 22.97 degrees
        ((0.92, 0.39), Direction.SOUTHEAST),  # -22.97 degrees
        ((0.92, 0.38), Direction.EAST),  # -22.44 degrees
        ((0.005, 0.005), Direction.SKIP),
        ((0.0099, 0.0), Direction.SKIP),
        ((0.01, 0.0), Direction.EAST),
        ((0.0, 0.0), Direction.SKIP),
    ],
)
def test_sectors(vector: tuple[float, float], expected: Direction) -> None:
    assert direction_of(vector) is expected


def test_document_sector_boundaries_are_half_open() -> None:
    # Exactly -22.5 degrees (337.5) is east; exactly 22.5 is northeast. With tan(22.5) =
    # sqrt2 - 1 = 0.4142..., (1.0, -0.41) is just under and stays east after truncation.
    docs = SectorRule.DOCUMENTS
    assert direction_of((100.0, 41.42), docs) is Direction.EAST  # 337.5 + a hair
    assert direction_of((1.0, -0.41), docs) is Direction.EAST
    assert direction_of((1.0, -0.42), docs) is Direction.NORTHEAST


def test_truncation_before_the_angle_in_the_documents_rule_only() -> None:
    # Raw angle 22.71 degrees would be northeast; truncated (0.92, -0.38) is 22.44: east.
    assert math.degrees(math.atan2(0.389, 0.929)) > 22.5
    assert direction_of((0.929, -0.389), SectorRule.DOCUMENTS) is Direction.EAST
    # The real server cuts nothing: sin = 0.389 / 1.0071 = 0.3862 > 0.382683 -> diagonal.
    assert direction_of((0.929, -0.389), SectorRule.SERVER) is Direction.NORTHEAST
    np.testing.assert_array_equal(
        truncate2([[0.929, -0.389], [0.29, -0.57]]), [[0.92, -0.38], [0.29, -0.57]]
    )


def test_server_sectors_follow_the_sine_thresholds() -> None:
    # s = |vy| / |v|: <= 0.382683 along x, >= 0.923879 along y, diagonal between; ties of
    # the sign go west and south, as the server's "else" branches do.
    server = SectorRule.SERVER
    lo, hi = 0.382683, 0.923879
    along_x = (math.sqrt(1 - lo**2), -lo)  # s exactly at the low threshold
    assert direction_of(along_x, server) is Direction.EAST
    assert direction_of((-along_x[0], along_x[1]), server) is Direction.WEST
    near = (math.sqrt(1 - (lo + 1e-6) ** 2), -(lo + 1e-6))
    assert direction_of(near, server) is Direction.NORTHEAST
    assert direction_of((math.sqrt(1 - hi**2), hi), server) is Direction.SOUTH
    assert direction_of((0.0, 0.5), server) is Direction.SOUTH
    assert direction_of((0.003, 0.003), server) is Direction.SKIP  # |v| < 0.01
    assert direction_of((-0.5, 0.5), server) is Direction.SOUTHWEST


def test_direction_indices_index_all_directions() -> None:
    idx = direction_indices([[1, 0], [0, -1], [0, 0]])
    assert [ALL_DIRECTIONS[i] for i in idx] == [Direction.EAST, Direction.NORTH, Direction.SKIP]


def test_predict_directions_from_beliefs() -> None:
    obst, agents, cows = grids(10, 10)
    cows[5, 5] = cows[2, 2] = True
    agents[4, 5] = True  # west of the first cow
    agents[2, 3] = True  # south of the second
    assert predict_directions([[5, 5], [2, 2]], obst, agents, cows, small()) == [
        Direction.EAST,
        Direction.NORTH,
    ]


def test_default_weights_are_the_observed_server() -> None:
    w = CowWeights()
    assert (w.agent, w.cow_attract, w.cow_scare, w.empty, w.obstacle) == (-200, 5, -5, 1, -1)
    assert (w.sight, w.private, w.radius, w.private_radius) == (9, 3, 4, 1)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"agent": 200.0}, "agent"),
        ({"agent": -50.0}, "agent"),
        ({"cow_attract": -5.0}, "cow_attract"),
        ({"cow_attract": 11.0}, "cow_attract"),
        ({"cow_scare": 5.0}, "cow_scare"),
        ({"cow_scare": -11.0}, "cow_scare"),
        ({"empty": 0.0}, "empty"),
        ({"empty": 2.0}, "obstacle"),  # tree must be -empty
        ({"obstacle": 1.0, "empty": -1.0}, "empty"),
        ({"sight": 8}, "sight"),
        ({"private": 0}, "private"),
        ({"private": 11}, "private"),
    ],
)
def test_weight_validation_names_the_field(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        CowWeights(**kwargs)  # type: ignore[arg-type]


def test_non_strict_relaxes_ranges_but_not_signs() -> None:
    w = CowWeights(agent=-1000.0, cow_attract=50.0, cow_scare=-0.5, strict=False)
    assert w.agent == -1000.0
    with pytest.raises(ConfigError, match="agent"):
        CowWeights(agent=5.0, strict=False)
    with pytest.raises(ConfigError, match="cow_scare"):
        CowWeights(cow_scare=1.0, strict=False)


def test_board_sight_accepts_weights_or_kernel() -> None:
    from herdteam.cowmodel import (
        CODE_AGENT,
        CODE_COW,
        CODE_OBSTACLE,
        CODE_OFFGRID,
        BoardSight,
        vectors_from_codes,
        weight_tables,
    )

    w = CowWeights()
    rng = np.random.default_rng(2)
    codes = (rng.random((20, 20)) < 0.2).astype(np.uint8) * CODE_COW
    padded = np.pad(codes, 5, constant_values=CODE_OFFGRID)
    far, near = weight_tables(
        w,
        size=16,
        agent_bits=CODE_AGENT,
        cow_bits=CODE_COW,
        obstacle_bits=CODE_OBSTACLE,
        offgrid_bits=CODE_OFFGRID,
    )
    xs, ys = np.array([0, 5, 19]), np.array([0, 7, 19])
    a = vectors_from_codes(padded, 5, xs, ys, w.kernel, far, near)
    b = BoardSight(padded, 5, w, far, near).vectors(xs, ys)
    c = cow_vectors(np.stack([xs, ys], 1), codes * 0, codes * 0, codes, w)
    np.testing.assert_allclose(a, b)
    np.testing.assert_allclose(a, c)  # same board given as grids
    with pytest.raises(ValueError):
        BoardSight(padded, 3, w, far, near)  # pad smaller than the sight radius


def test_sectors_match_the_degree_definition_on_many_vectors() -> None:
    rng = np.random.default_rng(0)
    v = np.round(rng.uniform(-3, 3, (20_000, 2)), 2)
    v[:50] = 0.0
    got = direction_indices(v)
    angle = np.degrees(np.arctan2(-v[:, 1], v[:, 0])) % 360  # y grows south
    want = np.floor((angle + 22.5) / 45).astype(int) % 8 + 1  # sector from east, CCW
    want[(v == 0).all(axis=1)] = 0
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("west_bug", [False, True])
def test_the_blocked_draw_is_uniform_over_free_neighbours_and_staying(west_bug: bool) -> None:
    """Every mask of free neighbours: each free one and staying equally likely; with the
    server's west bug a westward draw stays. In counts and in probabilities, any shape."""
    free = (np.arange(256)[:, None] >> np.arange(8) & 1).astype(bool)
    ways, total = blocked_draw_ways(free, west_bug)
    probs = blocked_draw_probabilities(free, west_bug)
    assert (total == free.sum(axis=1) + 1).all() and (ways.sum(axis=1) == total).all()
    assert np.allclose(probs.sum(axis=1), 1.0)
    assert np.allclose(probs, ways / total[:, None], rtol=0.0, atol=1e-15)
    assert np.array_equal(probs, ways * (1.0 / total)[:, None])  # the simulator's bits
    west = WESTWARD[1:]
    moves = free & ~west if west_bug else free
    assert np.array_equal(ways[:, 1:], moves.astype(int))
    assert (ways[:, 0] == 1 + (free & west).sum(axis=1) * west_bug).all()
    case = np.array([[1, 0, 0, 1, 1, 0, 0, 0]], dtype=bool)  # east, northwest, west free
    assert blocked_draw_probabilities(case, True).tolist() == [
        [0.75, 0.25, 0, 0, 0, 0, 0, 0, 0]
    ]  # fmt: skip
    stacked = blocked_draw_probabilities(free.reshape(16, 16, 8), west_bug)
    assert np.array_equal(stacked.reshape(256, 9), probs)
    with pytest.raises(ValueError, match="8 neighbours"):
        blocked_draw_ways(np.ones((3, 9), dtype=bool), west_bug)


def test_board_sight_gives_the_same_bits_for_many_cows_in_blocks() -> None:
    """Thousands of cows (a batch of games) are computed in blocks: the same bits as one
    cow at a time."""
    gen = np.random.default_rng(4)
    w = CowWeights()
    kinds = np.array([0, CODE_OBSTACLE, CODE_COW, CODE_AGENT], dtype=np.uint8)
    codes = gen.choice(kinds, size=(60, 50), p=[0.8, 0.05, 0.1, 0.05])
    padded = np.pad(codes, 4, constant_values=CODE_OFFGRID)
    far, near = weight_tables(
        w, size=16, agent_bits=CODE_AGENT, cow_bits=CODE_COW, obstacle_bits=CODE_OBSTACLE,
        offgrid_bits=CODE_OFFGRID,
    )  # fmt: skip
    sight = BoardSight(padded, 4, w, far, near)
    xs, ys = gen.integers(0, 60, 1000), gen.integers(0, 50, 1000)
    many = sight.coefficients(xs, ys)
    one = np.concatenate([sight.coefficients(xs[i : i + 1], ys[i : i + 1]) for i in range(1000)])
    assert many.tobytes() == one.tobytes()
