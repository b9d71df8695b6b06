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
  (docs/fidelity.md, "What the misspelt escapes do to the game"): the simulator's own
  draw, :func:`herdteam.cowmodel.blocked_draw_ways`;
- each cow weighs by how likely it moves in the coming step (:mod:`herdteam.tactics.phases`).

Cells are ``[x, y]``; boards are the padded cow-algorithm code boards of
:class:`herdteam.learning.actionmap.CowBoard` (anything with ``codes``, ``pad`` and
``coefficients``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics
from herdteam.cowmodel import (
    CODE_AGENT,
    CODE_COW,
    CODE_OBSTACLE,
    CODE_OFFGRID,
    DIRECTION_OFFSETS,
    BoardSight,
    CowWeights,
    SightKernel,
    blocked_draw_tables,
    blocked_draw_ways,
    direction_indices,
    pull_coefficients,
    server_sector_tables,
)
from herdteam.tactics.corral import Corral, fill_unreached
from herdteam.tactics.navigation import BoolGrid, multi_source_field

FloatArray = npt.NDArray[np.float64]
FloatGrid = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

BLOCKING = np.uint8(CODE_OBSTACLE | CODE_COW | CODE_AGENT | CODE_OFFGRID)
#: A cow's progress per move is clipped to this many cells (unreachable cells carry
#: their Chebyshev distance plus 10,000; a step onto them must not dominate).
MAX_GAIN = 3.0
DEPTH_CAP = 6  # deeper than this a cow in the corral stays by itself (measured)
FIELD_REFRESH = 10  # steps between recomputations while new obstacles are being seen
ENEMY_PENALTY = 10.0  # added to the enemy corral's cells: a cow walking in is a loss


class CodeBoard(Protocol):
    """A padded cow-algorithm code board (``CowBoard``)."""

    codes: npt.NDArray[np.uint8]
    pad: int

    @property
    def kernel(self) -> SightKernel: ...

    @property
    def sight(self) -> BoardSight:
        """The board's cow sight (its tables, for a compiled caller)."""
        ...

    def coefficients(self, positions: IntArray) -> FloatArray: ...


class CorralPotential:
    """The potential cows are pushed down: distance into the corral, minus depth inside.

    Outside: 8-connected BFS steps to the nearest corral cell over the cells not known to
    be obstacles (unknown counts as free); cells it cannot reach get their Chebyshev
    distance plus 10,000. Inside: minus the cell's depth, the BFS steps from the free
    cells just outside the corral (so on a fenced corral the depth grows from its open
    side), capped at ``depth_cap``. Recomputed when new obstacles were seen, at most every
    ``FIELD_REFRESH`` steps. With an ``enemy`` corral set (:meth:`set_enemy`), its cells
    carry ``ENEMY_PENALTY`` more, so pushing a cow into the opponent's corral costs.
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
        self._padded: PaddedPotential | None = None
        self.enemy: Corral | None = None

    def set_enemy(self, enemy: Corral | None) -> None:
        """The opponent's corral (estimated); the next :meth:`update` recomputes."""
        if enemy != self.enemy:
            self.enemy = enemy
            self._obstacles = -1

    def update(self, obstacles: BoolGrid, step: int) -> FloatGrid:
        """The potential for the team's current map (recomputed only when due)."""
        n = int(obstacles.sum())
        if n == self._obstacles or (self._obstacles >= 0 and step - self._step < FIELD_REFRESH):
            return self.values
        self._obstacles, self._step = n, step
        free = ~obstacles
        field = fill_unreached(multi_source_field(free, self.inside), self.corral)
        self.distance = field
        depth = multi_source_field(free, free & ~self.inside)
        depth = np.where(self.inside, np.minimum(depth, 10_000), 0).astype(np.int32)
        self.depth = depth
        capped = np.minimum(depth, self.depth_cap).astype(np.float64)
        self.values = np.where(self.inside, -capped, field.astype(np.float64))
        e = self.enemy
        if e is not None:
            self.values[e.x0 : e.x1 + 1, e.y0 : e.y1 + 1] += ENEMY_PENALTY
        self._padded = None
        return self.values

    def padded(self, pad: int) -> PaddedPotential:
        """The current values padded for :func:`push_gains` (kept until they change)."""
        got = self._padded
        if got is None or got.pad != pad:
            got = self._padded = PaddedPotential.of(self.values, pad)
        return got


@dataclass(frozen=True, slots=True, eq=False)
class PaddedPotential:
    """A potential padded like a code board (``pad`` cells of 0 round it), flattened in
    the board's order, so a cell's potential and code share one flat index."""

    values: FloatArray  # flat
    pad: int
    rows: int  # the padded grid's second dimension (flat index = x * rows + y)

    @classmethod
    def of(cls, potential: FloatGrid, pad: int) -> PaddedPotential:
        padded = np.pad(potential, pad)
        return cls(padded.ravel(), pad, padded.shape[1])


def push_gains(
    board: CodeBoard,
    potential: PaddedPotential,
    cows: IntArray,
    due: FloatArray,
    agent: tuple[int, int],
    candidates: IntArray,
    weights: CowWeights,
    west_bug: bool = True,
) -> FloatArray:
    """Expected potential drop (summed over ``cows``, weighted by ``due``) per candidate.

    ``board`` shows the agent on its cell ``agent``; ``candidates`` (k, 2) are the cells
    it may end the step on (its own cell for skip); ``cows`` lie within cow sight + 1 of
    ``agent``. Returns (k,) floats: for each candidate, the sum over cows of ``due *
    (potential now - expected potential after the cow's move)``, clipped per cow to
    ``MAX_GAIN`` cells.
    """
    k = len(candidates)
    if not len(cows):
        return np.zeros(k)
    if potential.pad != board.pad:
        raise ValueError(f"potential padded by {potential.pad}, board by {board.pad}")
    kernel = board.kernel
    reach = weights.radius + 2
    pull = pull_coefficients(kernel, weights.agent - weights.empty, reach)
    cows = np.asarray(cows, dtype=np.int64)
    cand = np.asarray(candidates, dtype=np.int64)
    here = np.asarray(agent, dtype=np.int64)
    base = board.coefficients(cows)
    # The agent's pull leaves its cell and appears on the candidate's (offsets by table),
    # in the integer coefficients of the cow model: equal predictions tie exactly.
    off0 = here - cows + reach
    offk = cand[None, :, :] - cows[:, None, :] + reach
    c = (base - pull[off0[:, 0], off0[:, 1]])[:, None, :] + pull[offk[..., 0], offk[..., 1]]
    stay = (cand == here).all(axis=1)
    # cells as flat indices into the padded board and potential
    rows, pad = potential.rows, potential.pad
    steps = (DIRECTION_OFFSETS[:, 0] * rows + DIRECTION_OFFSETS[:, 1]).astype(np.int64)
    f_cow = (cows[:, 0] + pad) * rows + cows[:, 1] + pad
    f_here = int((here[0] + pad) * rows + here[1] + pad)
    f_cand = (cand[:, 0] + pad) * rows + cand[:, 1] + pad
    codes = board.codes.ravel()
    pot = potential.values
    if kernels.push_gains is not None and not numerics.perturbed():
        sector, table = server_sector_tables()
        ways, totals = blocked_draw_tables(west_bug)
        out_fast: FloatArray = kernels.push_gains(
            np.ascontiguousarray(c), stay, np.ascontiguousarray(base),
            np.ascontiguousarray(kernel.scales), sector, table, steps, f_cow, f_here, f_cand,
            codes, int(BLOCKING), pot, MAX_GAIN, ways, totals,
            np.ascontiguousarray(due, dtype=np.float64),
        )  # fmt: skip
        return out_fast
    c[:, stay] = base[:, None, :]
    v = kernel.combine(c.reshape(-1, c.shape[2]))
    n = len(cows)
    idx = direction_indices(v).reshape(n, k)
    target = f_cow[:, None] + steps[idx]  # (n, k) flat
    taken = ((codes[target] & BLOCKING) != 0) & (target != f_here) | (target == f_cand[None, :])
    blocked = (idx != 0) & taken
    p_cow = pot[f_cow]
    gain = np.minimum(np.maximum(p_cow[:, None] - pot[target], -MAX_GAIN), MAX_GAIN)
    gain[idx == 0] = 0.0
    if blocked.any():
        nb = f_cow[:, None] + steps[None, 1:]  # (n, 8)
        free0 = ((codes[nb] & BLOCKING) == 0) | (nb == f_here)
        free = free0[:, None, :] & (nb[:, None, :] != f_cand[None, :, None])  # (n, k, 8)
        g_nb = np.minimum(np.maximum(p_cow[:, None] - pot[nb], -MAX_GAIN), MAX_GAIN)
        # The draw's outcomes in whole counts (staying gains 0): the expectation divides once.
        ways, total = blocked_draw_ways(free, west_bug)
        drawn = (ways[..., 1:] * g_nb[:, None, :]).sum(axis=2) / total
        gain = np.where(blocked, drawn, gain)
    # Summed over the cows in their order (a fixed-order reduction, not a BLAS product).
    out: FloatArray = (np.asarray(due, dtype=np.float64)[:, None] * gain).sum(axis=0)
    return out
