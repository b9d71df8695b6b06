"""Model-predictive pushing: how far each move of an agent would bring the cows near it.

The cows follow a known algorithm (:mod:`herdteam.cowmodel`), so an agent can predict, for
every move it may make, where each cow near it goes in the coming step, and score the move
by the cows' progress on a *potential* over the grid (:class:`CorralPotential`): outside
the corral the BFS distance into it (round walls and fences, through the cells not known
to be obstacles), inside minus the cell's depth (capped), so a cow that walks deeper in
scores and a cow that walks out costs. The prediction (:func:`push_gains`):

- each cow's weighted vector on the team's board, with the agent taken off its cell and
  put on the candidate cell (the cows decide after the agents moved);
- a cow whose wanted cell is taken draws uniformly among its free neighbours and staying;
  under the real server's rules (``west_bug``) a drawn westward move leaves it where it is
  (docs/fidelity.md, "What the misspelt escapes do to the game");
- each cow weighs by how likely it moves in the coming step (:mod:`herdteam.tactics.phases`).

Cells are ``[x, y]``; boards are the padded cow-algorithm code boards of
:class:`herdteam.learning.actionmap.CowBoard` (anything with ``codes``, ``pad`` and
``vectors``).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

from herdteam.cowmodel import (
    CODE_AGENT,
    CODE_COW,
    CODE_OBSTACLE,
    CODE_OFFGRID,
    DIRECTION_OFFSETS,
    CowWeights,
    direction_indices,
)
from herdteam.protocol.messages import ALL_DIRECTIONS
from herdteam.tactics.corral import Corral
from herdteam.tactics.navigation import UNREACHED, BoolGrid, multi_source_field

FloatArray = npt.NDArray[np.float64]
FloatGrid = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

BLOCKING = np.uint8(CODE_OBSTACLE | CODE_COW | CODE_AGENT | CODE_OFFGRID)
#: A cow's progress per move is clipped to this many cells (unreachable cells carry
#: their Chebyshev distance plus 10,000; a step onto them must not dominate).
MAX_GAIN = 3.0
DEPTH_CAP = 6  # deeper than this a cow in the corral stays by itself (measured)
FIELD_REFRESH = 10  # steps between recomputations while new obstacles are being seen
_NEIGHBOURS = DIRECTION_OFFSETS[1:]
_WESTWARD = np.array(["WEST" in d.name for d in ALL_DIRECTIONS[1:]], dtype=np.bool_)


class CodeBoard(Protocol):
    """A padded cow-algorithm code board (``CowBoard``)."""

    codes: npt.NDArray[np.uint8]
    pad: int

    def vectors(self, positions: IntArray) -> FloatArray: ...


class CorralPotential:
    """The potential cows are pushed down: distance into the corral, minus depth inside.

    Outside: 8-connected BFS steps to the nearest corral cell over the cells not known to
    be obstacles (unknown counts as free); cells it cannot reach get their Chebyshev
    distance plus 10,000. Inside: minus the cell's depth, the BFS steps from the free
    cells just outside the corral (so on a fenced corral the depth grows from its open
    side), capped at ``depth_cap``. Recomputed when new obstacles were seen, at most every
    ``FIELD_REFRESH`` steps.
    """

    def __init__(self, corral: Corral, width: int, height: int, depth_cap: int = DEPTH_CAP):
        self.corral = corral
        self.width, self.height = width, height
        self.depth_cap = depth_cap
        self.inside = np.zeros((width, height), dtype=np.bool_)
        self.inside[corral.x0 : corral.x1 + 1, corral.y0 : corral.y1 + 1] = True
        self.distance = np.zeros((width, height), dtype=np.int32)  # outside: BFS steps
        self.depth = np.zeros((width, height), dtype=np.int32)  # inside: BFS depth
        self.values: FloatGrid = np.zeros((width, height), dtype=np.float64)
        self._obstacles = -1
        self._step = -(10**9)

    def update(self, obstacles: BoolGrid, step: int) -> FloatGrid:
        """The potential for the team's current map (recomputed only when due)."""
        n = int(obstacles.sum())
        if n == self._obstacles or (self._obstacles >= 0 and step - self._step < FIELD_REFRESH):
            return self.values
        self._obstacles, self._step = n, step
        free = ~obstacles
        field = multi_source_field(free, self.inside)
        if (field == UNREACHED).any():
            c = self.corral
            xs = np.arange(self.width)[:, None]
            ys = np.arange(self.height)[None, :]
            dx = np.maximum(np.maximum(c.x0 - xs, xs - c.x1), 0)
            dy = np.maximum(np.maximum(c.y0 - ys, ys - c.y1), 0)
            cheb = np.maximum(dx, dy).astype(np.int32) + 10_000
            field = np.where(field == UNREACHED, cheb, field).astype(np.int32)
        self.distance = field
        depth = multi_source_field(free, free & ~self.inside)
        depth = np.where(self.inside, np.minimum(depth, 10_000), 0).astype(np.int32)
        self.depth = depth
        capped = np.minimum(depth, self.depth_cap).astype(np.float64)
        self.values = np.where(self.inside, -capped, field.astype(np.float64))
        return self.values


def push_gains(
    board: CodeBoard,
    potential: FloatGrid,
    cows: IntArray,
    due: FloatArray,
    agent: tuple[int, int],
    candidates: IntArray,
    weights: CowWeights,
    west_bug: bool = True,
) -> FloatArray:
    """Expected potential drop (summed over ``cows``, weighted by ``due``) per candidate.

    ``board`` shows the agent on its cell ``agent``; ``candidates`` (k, 2) are the cells
    it may end the step on (its own cell for skip). Returns (k,) floats: for each
    candidate, the sum over cows of ``due * (potential now - expected potential after
    the cow's move)``, clipped per cow to ``MAX_GAIN`` cells.
    """
    k = len(candidates)
    if not len(cows):
        return np.zeros(k)
    r = weights.radius
    dw = weights.agent - weights.empty
    cows = np.asarray(cows, dtype=np.int64)
    cand = np.asarray(candidates, dtype=np.int64)
    here = np.asarray(agent, dtype=np.int64)
    base = board.vectors(cows)
    # The agent's pull leaves its cell and appears on the candidate's.
    d0 = (here - cows).astype(np.float64)
    n0 = np.hypot(d0[:, 0], d0[:, 1])
    see0 = (np.abs(d0).max(axis=1) <= r) & (n0 > 0)
    old = np.where(see0[:, None], -dw * d0 / np.maximum(n0, 1e-9)[:, None], 0.0)
    dk = (cand[None, :, :] - cows[:, None, :]).astype(np.float64)
    nk = np.hypot(dk[..., 0], dk[..., 1])
    seek = (np.abs(dk).max(axis=2) <= r) & (nk > 0)
    new = np.where(seek[..., None], dw * dk / np.maximum(nk, 1e-9)[..., None], 0.0)
    v = base[:, None, :] + old[:, None, :] + new
    stay = (cand == here).all(axis=1)
    v[:, stay] = base[:, None, :]
    n = len(cows)
    idx = direction_indices(v.reshape(-1, 2)).reshape(n, k)
    codes, pad = board.codes, board.pad
    w, h = potential.shape
    target = cows[:, None, :] + DIRECTION_OFFSETS[idx]  # (n, k, 2)
    t_code = codes[target[..., 0] + pad, target[..., 1] + pad]
    on_here = (target == here).all(axis=2)
    on_cand = (target == cand[None, :, :]).all(axis=2)
    taken = ((t_code & BLOCKING) != 0) & ~on_here | on_cand
    blocked = (idx != 0) & taken
    p_cow = potential[cows[:, 0], cows[:, 1]]
    tx = np.clip(target[..., 0], 0, w - 1)
    ty = np.clip(target[..., 1], 0, h - 1)
    g_move = np.clip(p_cow[:, None] - potential[tx, ty], -MAX_GAIN, MAX_GAIN)
    gain = np.where(idx == 0, 0.0, g_move)
    if blocked.any():
        gain = np.where(
            blocked, _blocked_gain(codes, pad, potential, cows, p_cow, here, cand, west_bug), gain
        )
    return np.asarray(due, dtype=np.float64) @ gain


def _blocked_gain(
    codes: npt.NDArray[np.uint8],
    pad: int,
    potential: FloatGrid,
    cows: IntArray,
    p_cow: FloatArray,
    here: IntArray,
    cand: IntArray,
    west_bug: bool,
) -> FloatArray:
    """(n, k) expected potential drop of each cow's blocked draw, per candidate."""
    w, h = potential.shape
    nb = cows[:, None, :] + _NEIGHBOURS[None, :, :]  # (n, 8, 2)
    free0 = (codes[nb[..., 0] + pad, nb[..., 1] + pad] & BLOCKING) == 0
    free0 |= (nb == here).all(axis=2)
    on_cand = (nb[:, None, :, :] == cand[None, :, None, :]).all(axis=3)  # (n, k, 8)
    free = free0[:, None, :] & ~on_cand
    share = 1.0 / (free.sum(axis=2) + 1.0)
    nx, ny = np.clip(nb[..., 0], 0, w - 1), np.clip(nb[..., 1], 0, h - 1)
    g_nb = np.clip(p_cow[:, None] - potential[nx, ny], -MAX_GAIN, MAX_GAIN)
    if west_bug:
        g_nb = np.where(_WESTWARD[None, :], 0.0, g_nb)
    return np.asarray((free * g_nb[:, None, :]).sum(axis=2) * share)
