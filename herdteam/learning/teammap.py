"""The learning team's pooled map knowledge and its step board, for G games at once.

:class:`TeamMaps` is :class:`~herdteam.teamview.TeamView`'s bookkeeping as arrays with the
game first: the obstacles ever seen, the step each cell was last seen (-1: never), and the
cows remembered by key with the step of their last sighting; a remembered cow is forgotten
when its remembered cell is seen again without it.

:class:`StepBoard` is the step's cow-algorithm code board of every game (known obstacles,
every cow sighting, our agents and the enemies seen), padded by the cow's sight radius and
stacked along x, game after game, into one 2-D array: a cow model query
(:class:`~herdteam.cowmodel.BoardSight`) and a move's blocking test then serve all games
in one call, and a game's padding keeps its windows off its neighbours.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from herdteam import kernels
from herdteam.cowmodel import (
    CODE_AGENT,
    CODE_COW,
    CODE_OBSTACLE,
    CODE_OFFGRID,
    DIRECTION_OFFSETS,
    BoardSight,
    CowWeights,
    SightKernel,
    weight_tables,
)
from herdteam.learning.teamobs import TeamObservation

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

BLOCKING = np.uint8(CODE_OBSTACLE | CODE_COW | CODE_AGENT | CODE_OFFGRID)


class TeamMaps:
    """Pooled map knowledge of G games (see the module text)."""

    def __init__(self, games: int, width: int, height: int, cows: int = 64) -> None:
        self.width, self.height = width, height
        self.obstacles: BoolArray = np.zeros((games, width, height), dtype=np.bool_)
        self.last_seen = np.full((games, width, height), -1, dtype=np.int32)
        self.cow_xy = np.zeros((games, cows, 2), dtype=np.int64)
        self.cow_step = np.full((games, cows), -1, dtype=np.int64)
        self.ever: BoolArray = np.zeros((games, cows), dtype=np.bool_)  # cows ever seen
        self.step = -1
        # which cells an update saw, and saw a cow on: the update's number stamped on two
        # grids kept across updates (no fresh grids a step)
        self._stamp = 0
        self._seen_in = np.zeros((games, width, height), dtype=np.int32)
        self._cow_in = np.zeros((games, width, height), dtype=np.int32)

    @property
    def games(self) -> int:
        return int(self.obstacles.shape[0])

    def ensure_cows(self, n: int) -> None:
        """Room for ``n`` cow keys (live play sees new ids as it goes)."""
        have = self.cow_step.shape[1]
        if n <= have:
            return
        g = self.games
        self.cow_xy = np.concatenate([self.cow_xy, np.zeros((g, n - have, 2), np.int64)], 1)
        self.cow_step = np.concatenate([self.cow_step, np.full((g, n - have), -1, np.int64)], 1)
        self.ever = np.concatenate([self.ever, np.zeros((g, n - have), np.bool_)], 1)

    def window_cells(self, obs: TeamObservation) -> tuple[IntArray, BoolArray]:
        """Flat (game, x, y) index of every cell perceived this step, and whether it
        holds an obstacle."""
        r = obs.sight // 2
        span = np.arange(obs.sight) - r
        x = obs.pos[:, :, 0, None, None] + span[:, None]  # (G, N, L, 1)
        y = obs.pos[:, :, 1, None, None] + span[None, :]  # (G, N, 1, L)
        games = np.arange(obs.games)[:, None, None, None] * (self.width * self.height)
        flat = games + x * self.height + y  # (G, N, L, L); off-grid cells are not seen
        keep = obs.seen & obs.present[:, :, None, None]
        return flat[keep], obs.obstacles[keep]

    def update(self, obs: TeamObservation) -> None:
        """Fold one step's observation in."""
        self.ensure_cows(obs.cows)
        self.step = step = obs.step
        self._stamp += 1
        stamp = self._stamp
        if kernels.fold_maps is not None:  # the same maps (integers), compiled
            arg = kernels.argument
            kernels.fold_maps(
                arg(obs.seen, np.bool_), arg(obs.obstacles, np.bool_), arg(obs.present, np.bool_),
                arg(obs.pos, np.int64), arg(obs.cow_seen, np.bool_), arg(obs.cow_xy, np.int64),
                step, stamp, self.last_seen, self.obstacles, self._seen_in, self._cow_in,
                self.cow_xy, self.cow_step, self.ever,
            )  # fmt: skip
            return
        cells, obst = self.window_cells(obs)
        self.last_seen.reshape(-1)[cells] = step
        self.obstacles.reshape(-1)[cells[obst]] = True
        self._seen_in.reshape(-1)[cells] = stamp
        sighted = obs.team_cows()
        sg, sc = np.nonzero(sighted)
        area = self.width * self.height
        xy = obs.cow_xy[sg, sc]
        self._cow_in.reshape(-1)[sg * area + xy[:, 0] * self.height + xy[:, 1]] = stamp
        # Remembered cows not re-seen whose cell was seen empty of cows have moved on.
        c = obs.cows
        old_g, old_c = np.nonzero((self.cow_step[:, :c] >= 0) & ~sighted)
        old = self.cow_xy[old_g, old_c]
        at = old_g * area + old[:, 0] * self.height + old[:, 1]
        stale = (self._seen_in.reshape(-1)[at] == stamp) & (self._cow_in.reshape(-1)[at] != stamp)
        self.cow_step[old_g[stale], old_c[stale]] = -1
        self.cow_xy[sg, sc] = xy
        self.cow_step[sg, sc] = step
        self.ever[sg, sc] = True

    def remembered(self, max_age: int) -> BoolArray:
        """(G, C): cows remembered, last seen at most ``max_age`` steps ago."""
        s = self.cow_step
        out: BoolArray = (s >= 0) & (self.step - s <= max_age)
        return out


class StepBoard:
    """Every game's cow-algorithm board of the step, stacked along x (module text)."""

    def __init__(self, games: int, width: int, height: int, weights: CowWeights) -> None:
        r = weights.radius
        self.pad = r
        self.width, self.height = width, height
        self.stride = width + 2 * r  # x extent of one game's block
        self.codes = np.full((games * self.stride, height + 2 * r), CODE_OFFGRID, np.uint8)
        self._blocks = self.codes.reshape(games, self.stride, height + 2 * r)
        self._inner = self._blocks[:, r : r + width, r : r + height]
        far, near = weight_tables(
            weights,
            size=16,
            agent_bits=CODE_AGENT,
            cow_bits=CODE_COW,
            obstacle_bits=CODE_OBSTACLE,
            offgrid_bits=CODE_OFFGRID,
        )
        self.sight = BoardSight(self.codes, r, weights, far, near)

    @property
    def kernel(self) -> SightKernel:
        return self.sight.kernel

    def update(
        self,
        obstacles: BoolArray,
        cows: tuple[IntArray, IntArray, IntArray],
        agents: tuple[IntArray, IntArray, IntArray],
    ) -> None:
        """Obstacles (G, W, H), then cows and agents as (game, x, y) index arrays
        (off-grid cells ignored)."""
        inner = self._inner
        np.multiply(obstacles, np.uint8(CODE_OBSTACLE), out=inner, casting="unsafe")
        for (g, x, y), code in ((cows, CODE_COW), (agents, CODE_AGENT)):
            ok = (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
            inner[g[ok], x[ok], y[ok]] |= np.uint8(code)

    def rows(self, games: IntArray, cells: IntArray) -> tuple[IntArray, IntArray]:
        """Stacked-board (row, column) of game cells ``cells`` (n, 2) of ``games`` (n,)."""
        r = self.pad
        return games * self.stride + r + cells[:, 0], r + cells[:, 1]

    def coefficients(self, games: IntArray, cells: IntArray) -> FloatArray:
        """The cow model's integer coefficients (n, 2G') of cows at ``cells`` of ``games``."""
        # BoardSight takes grid cells of an unpadded board: a game's block begins at its
        # stride, and the sight adds the padding
        xs = (games * self.stride + cells[:, 0]).astype(np.intp)
        return self.sight.coefficients(xs, cells[:, 1].astype(np.intp))

    def free_moves(self, games: IntArray, cells: IntArray) -> BoolArray:
        """(n, 9): may an agent at ``cells`` of ``games`` take each move of
        ``ALL_DIRECTIONS``? Skip always; a move only into a cell with no known obstacle,
        cow, agent or off-grid padding on this step's board."""
        xs, ys = self.rows(games, cells)
        tx = xs[:, None] + DIRECTION_OFFSETS[None, :, 0]
        ty = ys[:, None] + DIRECTION_OFFSETS[None, :, 1]
        free: BoolArray = (self.codes[tx, ty] & BLOCKING) == 0
        free[:, 0] = True
        return free

    def game_codes(self, g: int) -> npt.NDArray[np.uint8]:
        """Game ``g``'s padded block (a view)."""
        block: npt.NDArray[np.uint8] = self._blocks[g]
        return block
