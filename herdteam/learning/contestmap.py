"""The contest mode's action mapper (Fig. 3's unit, model-predictive).

The paper maps a Q-table action (a relative heading in the herd's frame) to the compass
move whose predicted effect on the herd's state is closest to the intended one's (Section
3.3, :mod:`herdteam.learning.actionmap`). In a contest the cows' reaction is what wins, so
the contest mapper turns the prediction round: among an agent's feasible moves it takes
the one that maximises

    push gain (:func:`herdteam.tactics.push.push_gains`) - weight * |move's cell - intent|

where the push gain is the predicted progress, down the corral potential, of every cow
the team sees near the agent (cows in the corral included, so a move that would scare
them out costs), each weighted by whether it moves in the coming step; and the intent is
the cell the Q-table's relative action points to (or, for an agent walking to a herd or
exploring, the next cell of its way). Where no cow reacts to the agent, the intent alone
decides: the Q-table positions the agent, the cow model pushes.

Agents decide one after the other; each sees the earlier ones on their new cells (the
cows decide after all agents moved) and never takes a cell an earlier one takes. A move
is feasible when its cell is free at the start of the step (obstacle, cow, agent and
off-grid block: the server checks moves against the board before anyone moves) and not
``no_go`` (the corral's inside beyond the depth agents may walk).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics
from herdteam.cowmodel import (
    CODE_AGENT,
    DIRECTION_OFFSETS,
    DIRECTION_XS,
    DIRECTION_YS,
    CowWeights,
    blocked_draw_tables,
    compiled_tables,
)
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction
from herdteam.tactics.push import BLOCKING, MAX_GAIN, CodeBoard, PaddedPotential, push_gains

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolGrid = npt.NDArray[np.bool_]

_AGENT = np.uint8(CODE_AGENT)
_NOT_AGENT = np.uint8(~CODE_AGENT & 0xFF)


@dataclass(frozen=True, slots=True)
class Intent:
    """Where an agent means to be after the step (a point, not necessarily a cell), and
    how much that counts against the cows' progress, per cell of distance."""

    point: tuple[float, float]
    weight: float


@dataclass(slots=True)
class PushScene:
    """What every agent's decision reads in one step."""

    board: CodeBoard  # cows, agents (ours and enemies), obstacles; updated as agents decide
    potential: PaddedPotential  # the corral potential, padded like the board
    cows: IntArray  # (n, 2) every cow the team sees, corral ones included
    due: FloatArray  # (n,) how likely each moves in the coming step
    no_go: BoolGrid  # cells agents must not walk into
    weights: CowWeights
    west_bug: bool


def contest_moves(
    order: Sequence[str],
    positions: Mapping[str, tuple[int, int]],
    intents: Mapping[str, Intent],
    scene: PushScene,
    roam: frozenset[str] = frozenset(),
) -> dict[str, Direction]:
    """One move per agent of ``order`` (decided in that order; see the module text); the
    agents in ``roam`` ignore ``no_go`` (the corral's guards)."""
    fast = _compiled_moves(order, positions, intents, scene, roam)
    if fast is not None:
        return fast
    board = scene.board
    pad = board.pad
    rows = board.codes.shape[1]
    # What blocks a move: the board at the start of the step (the server checks moves
    # before anyone moves), no-go cells, and cells earlier agents take.
    blocks = ((board.codes & BLOCKING) != 0).ravel()
    no_go = np.pad(scene.no_go, pad).ravel()
    steps = DIRECTION_OFFSETS[:, 0] * rows + DIRECTION_OFFSETS[:, 1]
    flat = board.codes.reshape(-1)  # a view: the cow model sees agents as they move
    reach = scene.weights.radius + 1
    out: dict[str, Direction] = {}
    for name in order:
        x, y = positions[name]
        here = (x + pad) * rows + y + pad
        ok = ~blocks[here + steps]
        if name not in roam:
            ok &= ~no_go[here + steps]
        ok[0] = True  # skip
        moves = np.flatnonzero(ok)
        cells = DIRECTION_OFFSETS[moves] + np.array([x, y], dtype=np.intp)
        intent = intents[name]
        px, py = intent.point
        score = -intent.weight * numerics.hypot_np(cells[:, 0] - px, cells[:, 1] - py)
        if len(scene.cows):
            near = (np.abs(scene.cows - (x, y)) <= reach).all(axis=1)
            if near.any():
                score += push_gains(
                    board,
                    scene.potential,
                    scene.cows[near],
                    scene.due[near],
                    (x, y),
                    cells,
                    scene.weights,
                    scene.west_bug,
                )
        # Compared in fixed point: moves equal in exact arithmetic tie, and the first
        # (ALL_DIRECTIONS order, skip first) wins.
        best = int(moves[int(np.argmax(numerics.fixed_np(score)))])
        out[name] = ALL_DIRECTIONS[best]
        if best:
            to = here + int(steps[best])
            blocks[to] = True
            flat[here] &= _NOT_AGENT
            flat[to] |= _AGENT
    return out


def _compiled_moves(
    order: Sequence[str],
    positions: Mapping[str, tuple[int, int]],
    intents: Mapping[str, Intent],
    scene: PushScene,
    roam: frozenset[str],
) -> dict[str, Direction] | None:
    """:func:`contest_moves` by the compiled kernel of the ``fast`` extra (the same moves,
    tests/test_kernels.py), or None where the numpy path must run: no kernel, the
    determinism tests' other rounding, or a sight whose sums are not exact in any order."""
    board = scene.board
    kernel = kernels.contest_moves
    sight = board.sight
    pot = scene.potential
    rows = board.codes.shape[1]
    if kernel is None or numerics.perturbed() or not sight.exact:
        return None
    if pot.pad != board.pad or pot.rows != rows or not board.codes.flags.c_contiguous:
        return None
    weights = scene.weights
    ways, totals = blocked_draw_tables(scene.west_bug)
    n = len(order)
    xs = np.array([positions[a][0] for a in order], dtype=np.int64)
    ys = np.array([positions[a][1] for a in order], dtype=np.int64)
    point = np.array([intents[a].point for a in order], dtype=np.float64).reshape(n, 2)
    moves = kernel(
        board.codes.reshape(-1), rows, board.pad, kernels.argument(scene.no_go, np.bool_),
        DIRECTION_XS, DIRECTION_YS, xs, ys, np.array([a in roam for a in order], dtype=np.bool_),
        kernels.argument(point[:, 0], np.float64), kernels.argument(point[:, 1], np.float64),
        np.array([intents[a].weight for a in order], dtype=np.float64),
        kernels.argument(np.reshape(scene.cows, (-1, 2)), np.int64),
        kernels.argument(scene.due, np.float64), compiled_tables(sight, weights),
        weights.radius + 2, weights.radius + 1, int(BLOCKING), int(CODE_AGENT), pot.values,
        MAX_GAIN, ways, totals,
    )  # fmt: skip
    return {a: ALL_DIRECTIONS[int(m)] for a, m in zip(order, moves.tolist(), strict=True)}
