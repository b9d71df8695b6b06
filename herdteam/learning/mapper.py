"""The action mapper of Fig. 3 / Section 3.3 for every requesting agent of G games at once.

A Q-table action is a relative heading in the herd's frame; the mapper turns it into the
compass move "making the closest changes" to the herd's state (D_at, D_ac, alpha) that
the intended continuous move would make, predicting each candidate's effect on the herd
with the 2008 cow algorithm. The reference, one request at a time and with the same
arithmetic in the same order, is :func:`herdteam.learning.actionmap.map_actions`; here
the requests carry their game, and the cow model reads the stacked step board
(:class:`~herdteam.learning.teammap.StepBoard`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics
from herdteam.cowmodel import (
    DIRECTION_OFFSETS,
    DIRECTION_XS,
    DIRECTION_YS,
    CowWeights,
    compiled_tables,
    direction_indices,
    pull_coefficients,
)
from herdteam.learning.teammap import BLOCKING, StepBoard

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

N_MOVES = 9
_COW_MOVE_SHARE = 1.0 / 3.0  # cows move one step in three: a third of a predicted move
_CANDIDATES = np.arange(10, dtype=np.int64)


def map_moves(
    board: StepBoard,
    weights: CowWeights,
    game: IntArray,
    agent: IntArray,
    gcm: FloatArray,
    target: FloatArray,
    member: BoolArray,
    cow_xy: IntArray,
    ideal: FloatArray,
) -> IntArray:
    """The compass move (index into ``ALL_DIRECTIONS``) of each request: request r is an
    agent of game ``game[r]`` at cell ``agent[r]`` working the herd ``member[r]`` (cow
    keys; cells ``cow_xy[game[r]]``) with centre ``gcm[r]`` towards ``target[r]``, meaning
    to move by the unit vector ``ideal[r]``."""
    n = len(game)
    if not n:
        return np.zeros(0, dtype=np.int64)
    fast = _compiled_moves(board, weights, game, agent, gcm, target, member, cow_xy, ideal)
    if fast is not None:
        return fast
    af = agent.astype(np.float64)
    cand = np.empty((n, 10, 2), dtype=np.float64)
    cand[:, 0] = af + ideal
    cand[:, 1:] = af[:, None, :] + DIRECTION_OFFSETS[None, :, :]
    size = member.sum(axis=1).astype(np.float64)
    shift = herd_shift(board, weights, game, agent, cand, member, cow_xy)
    gcm2 = gcm[:, None, :] + shift * (_COW_MOVE_SHARE / size)[:, None, None]
    # per candidate: target <- candidate, GCM -> candidate, GCM -> target
    vec = np.empty((3, n, 10, 2), dtype=np.float64)
    np.subtract(cand, target[:, None, :], out=vec[0])
    np.subtract(cand, gcm2, out=vec[1])
    np.subtract(target[:, None, :], gcm2, out=vec[2])
    va, vt = vec[1], vec[2]
    feats = numerics.hypot_np(vec[..., 0], vec[..., 1])  # D_at, D_ac, |vt|
    d_ac = feats[1]
    den = d_ac * feats[2]
    arc = np.maximum(1.0, d_ac[:, :1])  # angles as arc length at the herd distance
    angle = numerics.angle_at_np(va[..., 0], va[..., 1], vt[..., 0], vt[..., 1])
    feats[2] = np.where(den > 0, angle, numerics.HALF_PI)
    diff = feats[:, :, 1:] - feats[:, :, :1]
    diff[2] *= arc
    diff *= diff
    cost = diff[0] + diff[1] + diff[2]
    feasible = board.free_moves(game, agent)
    # fixed point: equal costs tie exactly, and the first move (skip first) wins
    score = np.where(feasible, numerics.fixed_np(cost), np.iinfo(np.int64).max)
    out: IntArray = score.argmin(axis=1)
    return out


def herd_shift(
    board: StepBoard,
    weights: CowWeights,
    game: IntArray,
    agent: IntArray,
    cand: FloatArray,
    member: BoolArray,
    cow_xy: IntArray,
) -> FloatArray:
    """(n, 10, 2) summed predicted displacement of each request's herd cows within the
    agent's influence (Chebyshev <= cow sight + 1), per candidate, relative to skip.

    A cow's vector for a candidate is its board vector minus the agent's pull from its
    cell plus the pull from the candidate's; at integer offsets (the compass moves) the
    pulls are added in the cow model's integer coefficients, so equal predictions tie
    exactly; candidate 0, the continuous move, adds a float pull."""
    n = len(game)
    r = weights.radius
    owner, cow = np.nonzero(member)
    pos = cow_xy[game[owner], cow]
    gap = agent[owner] - pos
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
    at = (gap[:, 0] + reach) * side + gap[:, 1] + reach
    bo = board.coefficients(game[owner], pos) - flat_pull[at]  # the board without the agent
    steps = DIRECTION_OFFSETS[:, 0] * side + DIRECTION_OFFSETS[:, 1]
    coeff = flat_pull.take(at[:, None] + steps, axis=0)  # (m, 9, 2G)
    coeff += bo[:, None, :]  # candidate 1 (skip) gets the board as it is
    v = np.empty((m, 10, 2), dtype=np.float64)
    v[:, 1:] = kernel.combine(coeff.reshape(m * 9, -1)).reshape(m, 9, 2)
    d_new = cand[owner, 0] - pos
    n_new = numerics.hypot_np(d_new[:, 0], d_new[:, 1])
    a_new = np.abs(d_new)
    off = (a_new[:, 0] > r) | (a_new[:, 1] > r) | ~(n_new > 1e-9)
    new0 = dw * d_new / np.maximum(n_new, 1e-9)[:, None]
    new0[off] = 0.0
    np.add(new0, kernel.combine(bo), out=v[:, 0])
    idx = direction_indices(v.reshape(-1, 2))
    slot = (owner[:, None] * 10 + _CANDIDATES) * N_MOVES
    counts = np.bincount(slot.reshape(-1) + idx, minlength=n * 10 * N_MOVES)
    counts = counts.reshape(n * 10, N_MOVES)
    ox, oy = DIRECTION_OFFSETS[:, 0], DIRECTION_OFFSETS[:, 1]
    moved = np.stack([(counts * ox).sum(axis=1), (counts * oy).sum(axis=1)], axis=1)
    moved = moved.reshape(n, 10, 2)
    shift[...] = moved - moved[:, 1:2]
    return shift


def _compiled_moves(
    board: StepBoard,
    weights: CowWeights,
    game: IntArray,
    agent: IntArray,
    gcm: FloatArray,
    target: FloatArray,
    member: BoolArray,
    cow_xy: IntArray,
    ideal: FloatArray,
) -> IntArray | None:
    """:func:`map_moves` by the compiled kernel of the ``fast`` extra (the same moves,
    tests/test_kernels.py), or None where the numpy path must run: no kernel, the
    determinism tests' other rounding, a sight whose sums are not exact in any order, or
    a request with an empty herd."""
    kernel = kernels.map_moves
    sight = board.sight
    if kernel is None or numerics.perturbed() or not sight.exact or not member.any(axis=1).all():
        return None
    reach = weights.radius + 2
    moves: IntArray = kernel(
        board.codes.reshape(-1), board.codes.shape[1], board.pad, board.stride,
        *(kernels.argument(a, np.int64) for a in (game, agent)),
        *(kernels.argument(a, np.float64) for a in (gcm, target)),
        kernels.argument(member, np.bool_), kernels.argument(cow_xy, np.int64),
        kernels.argument(ideal, np.float64), DIRECTION_XS, DIRECTION_YS,
        compiled_tables(sight, weights), reach, weights.radius, weights.agent - weights.empty,
        int(BLOCKING), numerics.ATAN_CONSTANTS, _COW_MOVE_SHARE,
    )  # fmt: skip
    return moves
