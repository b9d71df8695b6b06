"""Agents without a herd: the explorers of every game at once, and the paper's scout.

An explorer (the reference: :class:`herdteam.tactics.explore.Explorer`) keeps a target for
``KEEP_TARGET_STEPS`` steps or until it is within two cells of it, then picks anew: the
remembered cow (seen within ``COW_MAX_AGE`` steps, outside the corral, farther than
``CLAIM_RADIUS`` from every agent holding a herd) nearest to it, else the centre of the
block seen least recently (ties: the nearest). It walks there greedily: the feasible move
ending nearest the target, a random feasible move when none gets closer, skip within half
a cell. Distances are compared in fixed point.

The scout (Algorithm 2 lines 12-18) is one agent per game walking its lap round the
corral; it stays one :class:`~herdteam.tactics.corral.EntranceScout` object per game.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.cowmodel import DIRECTION_OFFSETS
from herdteam.learning.decide import random_index
from herdteam.learning.teammap import BLOCKING, StepBoard, TeamMaps
from herdteam.tactics.explore import BLOCK, CLAIM_RADIUS, COW_MAX_AGE, KEEP_TARGET_STEPS

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

_HALF = numerics.fixed(0.5)
_NEAR = numerics.fixed(2.0)


class Explorers:
    """The exploration targets of K agents (game-major, N per game)."""

    def __init__(self, agents: int) -> None:
        self.target = np.zeros((agents, 2), dtype=np.float64)
        self.chosen = np.full(agents, -(10**9), dtype=np.int64)

    def actions(
        self,
        rows: IntArray,
        agents_per_game: int,
        pos: IntArray,
        maps: TeamMaps,
        board: StepBoard,
        corral: IntArray,
        claimed: tuple[IntArray, IntArray],
        draw: FloatArray,
    ) -> IntArray:
        """Moves (indices into ``ALL_DIRECTIONS``) of the explorers ``rows`` (agent rows
        K) at cells ``pos`` (len(rows), 2); ``claimed``: the (game, cell) of every herd
        holder; ``corral`` (G, 4) x0, y0, x1, y1; ``draw``: one uniform per row."""
        if not len(rows):
            return np.zeros(0, dtype=np.int64)
        game = rows // agents_per_game
        step = maps.step
        t = self.target[rows]
        near = _fixed_dist(t, pos) <= _NEAR
        stale = (step - self.chosen[rows] >= KEEP_TARGET_STEPS) | near
        if stale.any():
            pick = np.flatnonzero(stale)
            self.target[rows[pick]] = choose_targets(game[pick], pos[pick], maps, corral, claimed)
            self.chosen[rows[pick]] = step
        return greedy_moves(board, game, pos, self.target[rows], draw)


def _fixed_dist(a: FloatArray, b: IntArray | FloatArray) -> IntArray:
    d = a - b
    return numerics.fixed_np(numerics.hypot_np(d[:, 0], d[:, 1]))


def choose_targets(
    game: IntArray,
    pos: IntArray,
    maps: TeamMaps,
    corral: IntArray,
    claimed: tuple[IntArray, IntArray],
) -> FloatArray:
    """New targets (n, 2): the nearest unclaimed remembered cow, else the oldest block."""
    out = block_targets(game, pos, maps)
    cows = maps.remembered(COW_MAX_AGE)[game]  # (n, C)
    xy = maps.cow_xy[game]  # (n, C, 2)
    c = corral[game]
    inside = (
        (xy[:, :, 0] >= c[:, None, 0])
        & (xy[:, :, 0] <= c[:, None, 2])
        & (xy[:, :, 1] >= c[:, None, 1])
        & (xy[:, :, 1] <= c[:, None, 3])
    )
    cows &= ~inside
    hg, hxy = claimed
    if len(hg):
        same = game[:, None] == hg[None, :]  # (n, H) holders of the row's game
        cheb = np.abs(xy[:, :, None, :] - hxy[None, None, :, :]).max(axis=3)  # (n, C, H)
        cows &= ~((cheb <= CLAIM_RADIUS) & same[:, None, :]).any(axis=2)
    d = xy - pos[:, None, :]
    dist = numerics.fixed_np(numerics.hypot_np(d[:, :, 0], d[:, :, 1]))
    dist = np.where(cows, dist, np.iinfo(np.int64).max)
    best = dist.argmin(axis=1)
    found = cows.any(axis=1)
    rows = np.flatnonzero(found)
    out[rows] = xy[rows, best[rows]]
    return out


def block_targets(game: IntArray, pos: IntArray, maps: TeamMaps) -> FloatArray:
    """The centre of the block (``BLOCK`` cells square) seen least recently (never seen
    is oldest), ties to the nearest (by a distance term below one step of age)."""
    w, h = maps.width, maps.height
    nbx, nby = math.ceil(w / BLOCK), math.ceil(h / BLOCK)
    pad = np.full((maps.games, nbx * BLOCK, nby * BLOCK), np.iinfo(np.int32).max, np.int64)
    pad[:, :w, :h] = maps.last_seen
    ages = pad.reshape(maps.games, nbx, BLOCK, nby, BLOCK).min(axis=(2, 4))[game]
    cx = (np.arange(nbx) * BLOCK + BLOCK / 2.0).clip(0, w - 1)
    cy = (np.arange(nby) * BLOCK + BLOCK / 2.0).clip(0, h - 1)
    dx = cx[None, :, None] - pos[:, None, None, 0]
    dy = cy[None, None, :] - pos[:, None, None, 1]
    score = ages + numerics.hypot_np(dx, dy) / (2.0 * (w + h))
    flat = numerics.fixed_np(score.reshape(len(game), -1)).argmin(axis=1)
    i, j = np.divmod(flat, nby)
    return np.stack([cx[i], cy[j]], axis=1)


def greedy_moves(
    board: StepBoard, game: IntArray, pos: IntArray, target: FloatArray, draw: FloatArray
) -> IntArray:
    """The greedy step of each row towards its target (module text)."""
    free = board.free_moves(game, pos)[:, 1:]  # the eight moves
    here = _fixed_dist(target, pos)
    cells = pos[:, None, :] + DIRECTION_OFFSETS[None, 1:, :]
    d = target[:, None, :] - cells
    dist = numerics.fixed_np(numerics.hypot_np(d[..., 0], d[..., 1]))
    dist = np.where(free, dist, np.iinfo(np.int64).max)
    best = dist.argmin(axis=1)
    n_free = free.sum(axis=1)
    closer = dist[np.arange(len(game)), best] < here
    pick = random_index(draw, np.maximum(n_free, 1))
    rank = np.cumsum(free, axis=1) - 1
    random_move = np.argmax(free & (rank == pick[:, None]), axis=1)
    move = np.where(closer, best, random_move) + 1
    out: IntArray = np.where((here < _HALF) | (n_free == 0), 0, move)
    return out


def blocked_in(board: StepBoard, g: int) -> Callable[[int, int], bool]:
    """Game ``g``'s "would a move into (x, y) fail?" on this step's board (for the scout)."""
    codes = board.game_codes(g)
    r, w, h = board.pad, board.width, board.height

    def blocked(x: int, y: int) -> bool:
        return not (0 <= x < w and 0 <= y < h) or bool(codes[x + r, y + r] & BLOCKING)

    return blocked
