"""Random maps for the fake server: obstacles, two corrals, cows and agent starts.

A generated map guarantees what the experiments need: no cow or agent on an obstacle or on
each other, corrals free of obstacles, and every corral, cow and start cell in one
8-connected region of non-obstacle cells (checked with a flood fill), so every cow can in
principle be herded into either corral. Generation is a pure function of the spec and the
``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np
import numpy.typing as npt

from fake_massim.config import MAX_GRID, Cell, Rect, TeamConfig, WorldConfig, default_accounts
from herdteam.errors import ConfigError

BoolGrid = npt.NDArray[np.bool_]

_NEIGHBOURS = tuple((dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy)
_MAX_ATTEMPTS = 200


class CorralPlacement(Enum):
    """Where the two corrals go.

    ``OPPOSITE_CORNERS`` scales the 2008 contest map: team 0's corral in the south-west
    corner, team 1's in the north-east one (``stable1`` x0-14/y55-69 and ``stable2``
    x55-69/y0-14 on the 70x70 map). ``RANDOM`` puts them anywhere, not overlapping.
    """

    OPPOSITE_CORNERS = "opposite_corners"
    RANDOM = "random"


@dataclass(frozen=True, slots=True)
class RandomMapSpec:
    width: int
    height: int
    cows: int
    obstacles: int
    team_sizes: tuple[int, ...] = (6,)
    corral_width: int = 20
    corral_height: int = 20
    placement: CorralPlacement = CorralPlacement.OPPOSITE_CORNERS

    def check(self) -> None:
        for name, lo, hi in (("width", 1, MAX_GRID), ("height", 1, MAX_GRID)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ConfigError(f"map.{name}: must be an int in [{lo}, {hi}], got {value!r}")
        for name in ("cows", "obstacles"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ConfigError(f"map.{name}: must be a non-negative int, got {value!r}")
        for name, limit in (("corral_width", self.width), ("corral_height", self.height)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= limit:
                raise ConfigError(f"map.{name}: must be an int in [1, {limit}], got {value!r}")
        if not 1 <= len(self.team_sizes) <= 2 or any(n < 1 for n in self.team_sizes):
            raise ConfigError(f"teams: need one or two non-empty teams, got {self.team_sizes}")


@dataclass(frozen=True, slots=True)
class GeneratedMap:
    obstacles: tuple[Cell, ...]
    corrals: tuple[Rect, Rect]
    cows: tuple[Cell, ...]
    starts: tuple[tuple[Cell, ...], ...]  # one tuple of start cells per team


def corner_corrals(width: int, height: int, cw: int, ch: int) -> tuple[Rect, Rect]:
    """South-west corral for team 0, north-east for team 1 (the 2008 map's layout)."""
    if 2 * cw > width and 2 * ch > height:
        raise ConfigError(
            f"map.corral_width: two {cw}x{ch} corrals do not fit apart on {width}x{height}"
        )
    return (
        Rect(0, height - ch, cw - 1, height - 1),
        Rect(width - cw, 0, width - 1, ch - 1),
    )


def random_corrals(
    width: int, height: int, cw: int, ch: int, rng: np.random.Generator
) -> tuple[Rect, Rect]:
    for _ in range(_MAX_ATTEMPTS):
        rects = []
        for _ in range(2):
            x0 = int(rng.integers(0, width - cw + 1))
            y0 = int(rng.integers(0, height - ch + 1))
            rects.append(Rect(x0, y0, x0 + cw - 1, y0 + ch - 1))
        if not rects[0].overlaps(rects[1]):
            return rects[0], rects[1]
    raise ConfigError(f"map.corral_width: cannot place two {cw}x{ch} corrals on {width}x{height}")


def reachable_from(blocked: BoolGrid, start: Cell) -> BoolGrid:
    """Cells reachable from ``start`` by 8-neighbour moves through unblocked cells.

    Diagonal moves between two obstacles are allowed, as the server only checks the
    target cell.
    """
    width, height = blocked.shape
    seen = np.zeros_like(blocked)
    if blocked[start]:
        return seen
    seen[start] = True
    todo = deque([start])
    while todo:
        x, y = todo.popleft()
        for dx, dy in _NEIGHBOURS:
            nx, ny = x + dx, y + dy
            if 0 <= nx < width and 0 <= ny < height and not seen[nx, ny] and not blocked[nx, ny]:
                seen[nx, ny] = True
                todo.append((nx, ny))
    return seen


def corral_mask(width: int, height: int, corrals: tuple[Rect, ...]) -> BoolGrid:
    mask = np.zeros((width, height), dtype=bool)
    for r in corrals:
        mask[r.x0 : r.x1 + 1, r.y0 : r.y1 + 1] = True
    return mask


def _pick(cells: npt.NDArray[np.intp], n: int, rng: np.random.Generator) -> list[Cell]:
    chosen = rng.choice(len(cells), size=n, replace=False)
    return [(int(cells[i, 0]), int(cells[i, 1])) for i in chosen]


def generate_map(
    spec: RandomMapSpec, rng: np.random.Generator, corrals: tuple[Rect, Rect] | None = None
) -> GeneratedMap:
    """A random map for ``spec``; explicit ``corrals`` override the spec's placement."""
    spec.check()
    w, h = spec.width, spec.height
    if corrals is None:
        if spec.placement is CorralPlacement.OPPOSITE_CORNERS:
            corrals = corner_corrals(w, h, spec.corral_width, spec.corral_height)
        else:
            corrals = random_corrals(w, h, spec.corral_width, spec.corral_height, rng)
    in_corral = corral_mask(w, h, corrals)
    outside = np.argwhere(~in_corral)
    n_agents = sum(spec.team_sizes)
    if spec.obstacles + spec.cows + n_agents > len(outside):
        raise ConfigError(
            f"map.cows: {spec.cows} cows, {spec.obstacles} obstacles and {n_agents} agents do "
            f"not fit in the {len(outside)} cells outside the corrals"
        )
    for _ in range(_MAX_ATTEMPTS):
        blocked = np.zeros((w, h), dtype=bool)
        obstacles = _pick(outside, spec.obstacles, rng)
        for cell in obstacles:
            blocked[cell] = True
        region = reachable_from(blocked, (corrals[0].x0, corrals[0].y0))
        if not region[corrals[1].x0, corrals[1].y0]:
            continue
        free = np.argwhere(region & ~in_corral)
        if len(free) < spec.cows + n_agents:
            continue
        placed = _pick(free, spec.cows + n_agents, rng)
        cows, rest = placed[: spec.cows], placed[spec.cows :]
        starts = []
        for size in spec.team_sizes:
            starts.append(tuple(rest[:size]))
            rest = rest[size:]
        return GeneratedMap(tuple(obstacles), corrals, tuple(cows), tuple(starts))
    raise ConfigError(
        f"map.obstacles: {spec.obstacles} obstacles keep cutting the corrals apart "
        f"(tried {_MAX_ATTEMPTS} maps)"
    )


__all__ = [
    "CorralPlacement",
    "GeneratedMap",
    "RandomMapSpec",
    "corner_corrals",
    "corral_mask",
    "generate_map",
    "random_corrals",
    "reachable_from",
]


def small_world(
    seed: int,
    *,
    size: int = 30,
    cows: int = 20,
    obstacles: int = 10,
    corral: int = 6,
    steps: int = 1000,
    team: str = "herdteam",
) -> WorldConfig:
    """A small one-team world (corral in the south-west corner, the 2008 layout)."""
    spec = RandomMapSpec(size, size, cows, obstacles, (6,), corral, corral)
    rng = np.random.default_rng([seed, 7])
    far = Rect(size - 2, 0, size - 1, 1)  # unused second corral, tucked in a corner
    home = Rect(0, size - corral, corral - 1, size - 1)
    gen = generate_map(spec, rng, corrals=(home, far))
    return WorldConfig(
        width=size,
        height=size,
        obstacles=gen.obstacles,
        corrals=gen.corrals,
        teams=(TeamConfig(team, default_accounts(team, 6), gen.starts[0]),),
        cows=gen.cows,
        steps=steps,
        seed=seed,
        name=f"small{seed}",
    )
