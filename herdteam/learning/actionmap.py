"""Action mapper (Fig. 3, Fig. 7): Q-table actions in a shared frame -> compass moves.

Q-table actions must mean the same for every agent (Fig. 7: "northeast" learned by agent A
is useless to agent B elsewhere). They are therefore *relative* actions in the herd's frame:
``forward`` points from the GCM to the target, ``inward`` is perpendicular to it, towards
the herd-target axis from the side the agent is on. The mirror choice matters: the state
(two distances and an unsigned angle) cannot tell the two sides of the axis apart, so the
actions must not either. Nine actions: skip and eight 45-degree headings counted from
forward towards inward (1 forward, 3 inward, 5 back, 7 outward ...).

Mapping (Section 3.3: "the action is considered as the difference between the current state
and the predicted one and the action making the closest changes is selected"): the
intended move ``u`` (a unit vector) and every feasible compass move are run through the
2008 cow algorithm (:mod:`herdteam.cowmodel`) to predict the herd's reaction; each
candidate gives predicted (D_at, D_ac, alpha) and the compass move whose prediction is
closest to the intended one's wins. Distances are compared in cells and the angle as arc
length at the herd distance, so no term dominates by its unit.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.cowmodel import (
    CODE_AGENT,
    CODE_COW,
    CODE_OBSTACLE,
    CODE_OFFGRID,
    DIRECTION_OFFSETS,
    BoardSight,
    CowWeights,
    SightKernel,
    direction_indices,
    pull_coefficients,
    weight_tables,
)
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction
from herdteam.tactics.herd import Herd

FloatArray = npt.NDArray[np.float64]

N_ACTIONS = 9
REL_SKIP = 0
REL_FORWARD = 1
REL_INWARD = 3
REL_BACK = 5
REL_OUTWARD = 7
REL_NAMES = (
    "skip",
    "forward",
    "forward-inward",
    "inward",
    "back-inward",
    "back",
    "back-outward",
    "outward",
    "forward-outward",
)
_BLOCKING = np.uint8(CODE_OBSTACLE | CODE_COW | CODE_AGENT | CODE_OFFGRID)
_SKIP = ALL_DIRECTIONS.index(Direction.SKIP)
# Cows move on one step in three: a predicted cow move shifts the herd by a third of it.
_COW_MOVE_SHARE = 1.0 / 3.0
# (cos, sin) of each relative heading 1..8 (45 degrees apart).
_HEADINGS = tuple(numerics.sincos_deg(45.0 * k)[::-1] for k in range(8))


@dataclass(frozen=True, slots=True)
class Frame:
    """The herd frame of one agent: unit ``forward`` and unit ``inward`` (x, y)."""

    forward: tuple[float, float]
    inward: tuple[float, float]

    def world(self, rel: int) -> tuple[float, float]:
        """World unit vector of a relative action (0, 0 for skip)."""
        if rel == REL_SKIP:
            return (0.0, 0.0)
        c, s = _HEADINGS[rel - 1]
        return (
            c * self.forward[0] + s * self.inward[0],
            c * self.forward[1] + s * self.inward[1],
        )

    def relative_of(self, vx: float, vy: float) -> int:
        """The relative heading (1..8) nearest to a world vector (skip for zero)."""
        f = vx * self.forward[0] + vy * self.forward[1]
        i = vx * self.inward[0] + vy * self.inward[1]
        if f == 0.0 and i == 0.0:
            return REL_SKIP
        theta = (numerics.atan2(i, f) * numerics.DEGREES_PER_RADIAN) % 360.0
        return math.floor((theta + 22.5) / 45.0) % 8 + 1


def frame_for(
    agent: tuple[float, float], gcm: tuple[float, float], target: tuple[float, float]
) -> Frame:
    fx, fy = target[0] - gcm[0], target[1] - gcm[1]
    n = numerics.hypot(fx, fy)
    if n == 0.0:
        # Herd on the target: any forward will do; use "away from the agent".
        fx, fy = gcm[0] - agent[0], gcm[1] - agent[1]
        n = numerics.hypot(fx, fy)
        if n == 0.0:
            fx, fy, n = 1.0, 0.0, 1.0
    # Which side of the axis the agent is on (in fixed point: an agent on the axis in
    # exact arithmetic takes the + side on every machine); inward points back across it.
    side = (agent[1] - gcm[1]) * fx - (agent[0] - gcm[0]) * fy
    sign = -1.0 if numerics.fixed(side) > 0 else 1.0
    fx, fy = fx / n, fy / n
    return Frame((fx, fy), (-sign * fy, sign * fx))


class CowBoard:
    """The team's belief of the board as cow-algorithm codes, padded; one per simulation,
    refreshed in place each step (so the cow-sight window view is made only once)."""

    def __init__(self, weights: CowWeights, width: int, height: int) -> None:
        self.weights = weights
        r = weights.radius
        self.pad = r
        self.codes = np.full((width + 2 * r, height + 2 * r), CODE_OFFGRID, dtype=np.uint8)
        self._inner = self.codes[r : r + width, r : r + height]
        self._inner[...] = 0
        far, near = weight_tables(
            weights,
            size=16,
            agent_bits=CODE_AGENT,
            cow_bits=CODE_COW,
            obstacle_bits=CODE_OBSTACLE,
            offgrid_bits=CODE_OFFGRID,
        )
        self._sight = BoardSight(self.codes, r, weights, far, near)
        # Each move's offset plus the padding, per axis (free_moves asks every step).
        self._move_x = r + DIRECTION_OFFSETS[:, 0]
        self._move_y = r + DIRECTION_OFFSETS[:, 1]

    @classmethod
    def of(
        cls,
        weights: CowWeights,
        obstacles: npt.NDArray[np.bool_],
        cow_cells: Sequence[tuple[int, int]],
        agent_cells: Sequence[tuple[int, int]],
    ) -> CowBoard:
        board = cls(weights, *obstacles.shape)
        board.update(obstacles, cow_cells, agent_cells)
        return board

    def update(
        self,
        obstacles: npt.NDArray[np.bool_],
        cow_cells: Sequence[tuple[int, int]] | npt.NDArray[np.int64],
        agent_cells: Sequence[tuple[int, int]] | npt.NDArray[np.int64],
    ) -> None:
        """Refresh the board: obstacles, then the cows' and agents' cells ((n, 2) arrays
        or sequences of pairs; off-grid cells are ignored)."""
        inner = self._inner
        np.multiply(obstacles, np.uint8(CODE_OBSTACLE), out=inner, casting="unsafe")
        w, h = inner.shape
        for cells, code in ((cow_cells, CODE_COW), (agent_cells, CODE_AGENT)):
            if len(cells):
                arr = np.asarray(cells, dtype=np.intp).reshape(-1, 2)
                ok = (arr[:, 0] >= 0) & (arr[:, 0] < w) & (arr[:, 1] >= 0) & (arr[:, 1] < h)
                arr = arr[ok]
                inner[arr[:, 0], arr[:, 1]] |= np.uint8(code)

    def free_moves(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        """(n, 9): may an agent at each of ``cells`` ((n, 2) x, y) take each move of
        ``ALL_DIRECTIONS``? Skip always; a move only into a cell with no obstacle, cow,
        agent or off-grid padding on this board."""
        xs = cells[:, 0:1] + self._move_x
        ys = cells[:, 1:2] + self._move_y
        free: npt.NDArray[np.bool_] = (self.codes[xs, ys] & _BLOCKING) == 0
        free[:, _SKIP] = True
        return free

    @property
    def kernel(self) -> SightKernel:
        return self._sight.kernel

    @property
    def sight(self) -> BoardSight:
        return self._sight

    def coefficients(self, positions: npt.NDArray[np.int64]) -> FloatArray:
        """The cow model's integer coefficients (n, 2G) of cows at ``positions``
        (:class:`~herdteam.cowmodel.SightKernel`)."""
        xs = positions[:, 0].astype(np.intp)
        ys = positions[:, 1].astype(np.intp)
        return self._sight.coefficients(xs, ys)

    def vectors(self, positions: npt.NDArray[np.int64]) -> FloatArray:
        """Cow-algorithm vectors (n, 2) of cows at ``positions`` on this board."""
        return self._sight.kernel.combine(self.coefficients(positions))


@dataclass(frozen=True, slots=True, eq=False)
class MapRequest:
    """One agent's Q-table action waiting to be mapped (batched over the team per step).

    ``feasible[j]``: may the agent take ``ALL_DIRECTIONS[j]`` (skip is always feasible);
    None: read it off the board :func:`map_actions` gets (a move into a cell the board
    shows an obstacle, cow, agent or off-grid padding in fails).
    """

    rel: int
    frame: Frame
    agent: tuple[int, int]
    gcm: tuple[float, float]
    herd_positions: npt.NDArray[np.int64]
    target: tuple[float, float]
    feasible: tuple[bool, ...] | None = None


def map_actions(
    requests: Sequence[MapRequest], board: CowBoard, weights: CowWeights
) -> list[Direction]:
    """MapAction() of Algorithm 2 line 28 for several agents at once.

    For each request, candidate 0 is the intended continuous move ``agent + u`` and
    candidates 1..9 the compass moves in ``ALL_DIRECTIONS`` order. The herd's reaction is
    predicted for the cows within the agent's influence (Chebyshev <= cow sight + 1): their
    cow-algorithm vector on the current board, minus the agent's current cell, plus the
    agent at the candidate cell. Cows farther away react the same to every candidate and
    are taken as static. A cow moves one step in three, so a predicted cow move shifts the
    GCM by a third of a cell over the herd size.
    """
    out: list[Direction] = [Direction.SKIP] * len(requests)
    todo = [i for i, r in enumerate(requests) if r.rel != REL_SKIP]
    if not todo:
        return out
    reqs = [requests[i] for i in todo]
    n = len(reqs)
    # one flat list (numpy reads it far faster than a list of tuples)
    flat: list[float] = []
    for r in reqs:
        flat.extend((*r.agent, *r.gcm, *r.target, len(r.herd_positions), *r.frame.world(r.rel)))
    rows = np.array(flat, dtype=np.float64).reshape(n, 9)
    agent, gcm, target, size, ideal = (
        rows[:, 0:2],
        rows[:, 2:4],
        rows[:, 4:6],
        rows[:, 6],
        rows[:, 7:9],
    )
    cand = np.empty((n, 10, 2), dtype=np.float64)
    cand[:, 0] = agent + ideal
    np.add(agent[:, None, :], DIRECTION_OFFSETS, out=cand[:, 1:])
    shift = _herd_shift(reqs, agent, cand, board, weights)
    gcm2 = gcm[:, None, :] + shift * (_COW_MOVE_SHARE / size)[:, None, None]
    # Per candidate the vectors target <- candidate, GCM -> candidate and GCM -> target,
    # stacked so that one hypot gives D_at, D_ac and |GCM -> target| (few numpy calls:
    # their per-call cost dominates at this size; every element's arithmetic as before).
    vec = np.empty((3, n, 10, 2), dtype=np.float64)
    np.subtract(cand, target[:, None, :], out=vec[0])
    np.subtract(cand, gcm2, out=vec[1])
    np.subtract(target[:, None, :], gcm2, out=vec[2])
    va, vt = vec[1], vec[2]
    feats = numerics.hypot_np(vec[..., 0], vec[..., 1])  # D_at, D_ac, |vt|
    d_ac = feats[1]
    den = d_ac * feats[2]
    # Angle differences as arc length at the herd distance: cells, like the distances.
    arc = np.maximum(1.0, d_ac[:, :1])
    # The angle at the GCM (a right angle where a vector is zero) replaces |vt|.
    angle = numerics.angle_at_np(va[..., 0], va[..., 1], vt[..., 0], vt[..., 1])
    feats[2] = np.where(den > 0, angle, numerics.HALF_PI)
    # cost = dD_at^2 + dD_ac^2 + (d angle * arc)^2 against candidate 0, summed in that order
    diff = feats[:, :, 1:] - feats[:, :, :1]
    diff[2] *= arc
    diff *= diff
    cost = diff[0] + diff[1] + diff[2]
    feasible = board.free_moves(rows[:, 0:2].astype(np.intp))
    for k, r in enumerate(reqs):
        if r.feasible is not None:
            feasible[k] = r.feasible
    # In fixed point (numerics.fixed): candidates equal in exact arithmetic tie exactly,
    # and a tie goes to the first in ALL_DIRECTIONS order (skip first).
    score = np.where(feasible, numerics.fixed_np(cost), np.iinfo(np.int64).max)
    best = score.argmin(axis=1).tolist()
    for k, i in enumerate(todo):
        out[i] = ALL_DIRECTIONS[best[k]]
    return out


def _herd_shift(
    reqs: Sequence[MapRequest],
    agent: FloatArray,
    cand: FloatArray,
    board: CowBoard,
    weights: CowWeights,
) -> FloatArray:
    """(n, 10, 2) summed predicted cow displacement (cells) of each agent's herd.

    A cow's vector for a candidate is its board vector, minus the agent's pull from the
    agent's cell, plus the pull from the candidate cell. For the nine compass candidates
    both pulls sit at integer offsets, so they are added in the cow model's integer
    coefficients (:func:`~herdteam.cowmodel.pull_coefficients`): exact, and equal
    predictions tie exactly. Only candidate 0, the continuous move, adds a float pull.
    """
    n = len(reqs)
    r = weights.radius
    pos = np.concatenate([q.herd_positions for q in reqs])
    owner = np.arange(n).repeat([len(q.herd_positions) for q in reqs])
    cells = agent.astype(np.int64)  # the agents' cells (integers held as floats)
    gap = cells[owner] - pos  # agent - cow, integers
    near = np.flatnonzero((np.abs(gap) <= r + 1).all(axis=1))
    shift = np.zeros((n, 10, 2), dtype=np.float64)
    if not len(near):
        return shift
    pos, owner, gap = pos[near], owner[near], gap[near]
    m = len(pos)
    kernel = board.kernel
    reach = r + 2
    dw = weights.agent - weights.empty
    pull = pull_coefficients(kernel, dw, reach)
    side = 2 * reach + 1
    flat_pull = pull.reshape(side * side, -1)
    at = (gap[:, 0] + reach) * side + gap[:, 1] + reach  # the agent's offset in the table
    bo = board.coefficients(pos) - flat_pull[at]  # the board without the agent
    coeff = flat_pull.take(at[:, None] + _pull_steps(side), axis=0)  # (m, 9, 2G)
    coeff += bo[:, None, :]  # candidate 1 (skip) gets the board as it is
    v = np.empty((m, 10, 2), dtype=np.float64)
    v[:, 1:] = kernel.combine(coeff.reshape(m * 9, -1)).reshape(m, 9, 2)
    # candidate 0, the continuous move: the cow model's own formula at its real offset
    d_new = cand[owner, 0] - pos
    n_new = numerics.hypot_np(d_new[:, 0], d_new[:, 1])
    a_new = np.abs(d_new)
    out = (a_new[:, 0] > r) | (a_new[:, 1] > r) | ~(n_new > 1e-9)
    new0 = dw * d_new / np.maximum(n_new, 1e-9)[:, None]
    new0[out] = 0.0
    np.add(new0, kernel.combine(bo), out=v[:, 0])
    idx = direction_indices(v.reshape(-1, 2))
    # Per (agent, candidate), how many of its cows go each way; then the summed
    # displacement (integers) relative to skip.
    slot = (owner[:, None] * 10 + _CANDIDATES) * N_ACTIONS
    counts = np.bincount((slot.reshape(-1) + idx), minlength=n * 10 * N_ACTIONS)
    counts = counts.reshape(n * 10, N_ACTIONS)
    ox, oy = DIRECTION_OFFSETS[:, 0], DIRECTION_OFFSETS[:, 1]
    moved = np.stack([(counts * ox).sum(axis=1), (counts * oy).sum(axis=1)], axis=1)
    moved = moved.reshape(n, 10, 2)
    shift[...] = moved - moved[:, 1:2]
    return shift


_CANDIDATES = np.arange(10, dtype=np.intp)


@functools.lru_cache(maxsize=8)
def _pull_steps(side: int) -> npt.NDArray[np.intp]:
    """The flat index step of each move of ``ALL_DIRECTIONS`` in a pull table of ``side``."""
    steps = (DIRECTION_OFFSETS[:, 0] * side + DIRECTION_OFFSETS[:, 1]).astype(np.intp)
    steps.flags.writeable = False
    return steps


def map_action(
    rel: int,
    frame: Frame,
    agent: tuple[int, int],
    herd: Herd,
    target: tuple[float, float],
    board: CowBoard,
    moves: Sequence[Direction],
    weights: CowWeights,
) -> Direction:
    """One agent's MapAction(); ``moves`` are the feasible compass moves."""
    ok = set(moves) | {Direction.SKIP}
    req = MapRequest(
        rel, frame, agent, herd.gcm, herd.positions, target, tuple(d in ok for d in ALL_DIRECTIONS)
    )
    return map_actions([req], board, weights)[0]
