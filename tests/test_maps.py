"""Random map generation: counts, no overlaps, corrals clear and reachable."""

from __future__ import annotations

import numpy as np
import pytest

from fake_massim.config import Rect
from fake_massim.maps import (
    CorralPlacement,
    RandomMapSpec,
    corner_corrals,
    corral_mask,
    generate_map,
    reachable_from,
)
from herdteam.errors import ConfigError


@pytest.mark.parametrize(
    ("cows", "obstacles", "placement"),
    [(130, 160, CorralPlacement.OPPOSITE_CORNERS), (400, 600, CorralPlacement.RANDOM)],
)
def test_generated_map_invariants(cows: int, obstacles: int, placement: CorralPlacement) -> None:
    spec = RandomMapSpec(100, 100, cows, obstacles, team_sizes=(6, 6), placement=placement)
    m = generate_map(spec, np.random.default_rng(5))
    assert len(m.cows) == cows and len(m.obstacles) == obstacles
    assert [len(s) for s in m.starts] == [6, 6]
    things = list(m.obstacles) + list(m.cows) + [c for s in m.starts for c in s]
    assert len(set(things)) == len(things)  # nothing on anything else
    in_corral = corral_mask(100, 100, m.corrals)
    assert not any(in_corral[c] for c in m.obstacles)
    assert not any(in_corral[c] for c in m.cows)
    blocked = np.zeros((100, 100), bool)
    for c in m.obstacles:
        blocked[c] = True
    region = reachable_from(blocked, m.starts[0][0])
    for r in m.corrals:
        assert region[r.x0 : r.x1 + 1, r.y0 : r.y1 + 1].all()
    assert all(region[c] for c in m.cows)
    assert all(region[c] for s in m.starts for c in s)
    assert all(0 <= x < 100 and 0 <= y < 100 for x, y in things)


def test_corner_corrals_scale_the_2008_map() -> None:
    assert corner_corrals(70, 70, 15, 15) == (Rect(0, 55, 14, 69), Rect(55, 0, 69, 14))
    assert corner_corrals(100, 100, 20, 20) == (Rect(0, 80, 19, 99), Rect(80, 0, 99, 19))


def test_same_seed_same_map() -> None:
    spec = RandomMapSpec(50, 50, 40, 80)
    assert generate_map(spec, np.random.default_rng(1)) == generate_map(
        spec, np.random.default_rng(1)
    )
    assert generate_map(spec, np.random.default_rng(1)) != generate_map(
        spec, np.random.default_rng(2)
    )


def test_flood_fill_respects_walls_but_squeezes_diagonally() -> None:
    blocked = np.zeros((5, 5), bool)
    blocked[2, :] = True  # a full wall at x = 2
    region = reachable_from(blocked, (0, 0))
    assert region[:2].all() and not region[3:].any()
    blocked[2, 2] = False
    assert reachable_from(blocked, (0, 0))[4, 4]
    diag = np.zeros((2, 2), bool)
    diag[1, 0] = diag[0, 1] = True
    assert reachable_from(diag, (0, 0))[1, 1]


def test_walled_off_corral_is_refused() -> None:
    # 3x3 corrals in opposite corners of a 10x10 grid need a diagonal path of four free
    # cells; 80 obstacles in the 82 cells outside leave two, so no map can work and the
    # generator gives up with an error naming the field.
    spec = RandomMapSpec(
        10, 10, cows=0, obstacles=80, team_sizes=(1,), corral_width=3, corral_height=3
    )
    with pytest.raises(ConfigError, match=r"map\.obstacles"):
        generate_map(spec, np.random.default_rng(0))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"width": -5}, "map.width"),
        ({"width": 151}, "map.width"),
        ({"cows": -1}, "map.cows"),
        ({"obstacles": -3}, "map.obstacles"),
        ({"cows": 10_000}, "map.cows"),
        ({"corral_width": 0}, "map.corral_width"),
        ({"corral_width": 60, "corral_height": 60}, "map.corral_width"),
    ],
)
def test_bad_specs_name_the_field(kwargs: dict[str, int], field: str) -> None:
    base = {"width": 100, "height": 100, "cows": 10, "obstacles": 10}
    base.update(kwargs)
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        generate_map(RandomMapSpec(**base), np.random.default_rng(0))  # type: ignore[arg-type]
