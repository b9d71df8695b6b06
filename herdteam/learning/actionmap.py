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

import math
from collections.abc import Sequence
from dataclasses import dataclass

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
    vectors_from_codes,
    weight_tables,
)
from herdteam.learning.herd import Herd
from herdteam.protocol.messages import Direction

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
# Cows move on one step in three: a predicted cow move shifts the herd by a third of it.
_COW_MOVE_SHARE = 1.0 / 3.0


@dataclass(frozen=True, slots=True)
class Frame:
    """The herd frame of one agent: unit ``forward`` and unit ``inward`` (x, y)."""

    forward: tuple[float, float]
    inward: tuple[float, float]

    def world(self, rel: int) -> tuple[float, float]:
        """World unit vector of a relative action (0, 0 for skip)."""
        if rel == REL_SKIP:
            return (0.0, 0.0)
        theta = math.radians(45.0 * (rel - 1))
        c, s = math.cos(theta), math.sin(theta)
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
        theta = math.degrees(math.atan2(i, f)) % 360.0
        return math.floor((theta + 22.5) / 45.0) % 8 + 1


def frame_for(
    agent: tuple[float, float], gcm: tuple[float, float], target: tuple[float, float]
) -> Frame:
    fx, fy = target[0] - gcm[0], target[1] - gcm[1]
    n = math.hypot(fx, fy)
    if n == 0.0:
        # Herd on the target: any forward will do; use "away from the agent".
        fx, fy = gcm[0] - agent[0], gcm[1] - agent[1]
        n = math.hypot(fx, fy)
        if n == 0.0:
            fx, fy, n = 1.0, 0.0, 1.0
    fx, fy = fx / n, fy / n
    px, py = -fy, fx
    side = (agent[0] - gcm[0]) * px + (agent[1] - gcm[1]) * py
    sign = -1.0 if side > 0 else 1.0  # inward points back across the axis
    return Frame((fx, fy), (sign * px, sign * py))


class CowBoard:
    """The team's belief of the board as cow-algorithm codes, padded, built once a step."""

    def __init__(
        self,
        weights: CowWeights,
        obstacles: npt.NDArray[np.bool_],
        cow_cells: Sequence[tuple[int, int]],
        agent_cells: Sequence[tuple[int, int]],
    ) -> None:
        self.weights = weights
        self.kernel = weights.kernel
        r = self.kernel.radius
        self.pad = r
        w, h = obstacles.shape
        codes = np.full((w + 2 * r, h + 2 * r), CODE_OFFGRID, dtype=np.uint8)
        inner = codes[r : r + w, r : r + h]
        inner[...] = obstacles.astype(np.uint8) * CODE_OBSTACLE
        for cells, code in ((cow_cells, CODE_COW), (agent_cells, CODE_AGENT)):
            if len(cells):
                arr = np.asarray(cells, dtype=np.intp).reshape(-1, 2)
                ok = (arr[:, 0] >= 0) & (arr[:, 0] < w) & (arr[:, 1] >= 0) & (arr[:, 1] < h)
                arr = arr[ok]
                inner[arr[:, 0], arr[:, 1]] |= np.uint8(code)
        self.codes = codes
        self.far, self.near = weight_tables(
            weights,
            size=16,
            agent_bits=CODE_AGENT,
            cow_bits=CODE_COW,
            obstacle_bits=CODE_OBSTACLE,
            offgrid_bits=CODE_OFFGRID,
        )

    def vectors(self, positions: npt.NDArray[np.int64]) -> FloatArray:
        xs = positions[:, 0].astype(np.intp)
        ys = positions[:, 1].astype(np.intp)
        return vectors_from_codes(self.codes, self.pad, xs, ys, self.kernel, self.far, self.near)


def _predict_features(
    cand: FloatArray,
    agent: tuple[int, int],
    herd: Herd,
    base: FloatArray,
    target: tuple[float, float],
    weights: CowWeights,
) -> FloatArray:
    """(K, 3) predicted (D_at, D_ac, alpha_rad) after the agent goes to each candidate."""
    pos = herd.positions.astype(np.float64)
    r = weights.radius
    ax, ay = agent
    cheb = np.maximum(np.abs(pos[:, 0] - ax), np.abs(pos[:, 1] - ay))
    near = np.flatnonzero(cheb <= r + 1)
    base_idx = direction_indices(base)
    shift_all = DIRECTION_OFFSETS[base_idx].sum(axis=0).astype(np.float64)
    k = len(cand)
    shift = np.broadcast_to(shift_all, (k, 2)).copy()
    if len(near):
        np_ = pos[near]
        dw = weights.agent - weights.empty
        # Leaving the current cell: its agent weight becomes an empty cell's weight.
        d_old = np.array([ax, ay], dtype=np.float64) - np_
        n_old = np.hypot(d_old[:, 0], d_old[:, 1])
        in_old = (np.abs(d_old).max(axis=1) <= r) & (n_old > 0)
        old_term = np.where(
            in_old[:, None], -dw * d_old / np.where(n_old > 0, n_old, 1)[:, None], 0
        )
        d_new = cand[:, None, :] - np_[None, :, :]
        n_new = np.hypot(d_new[..., 0], d_new[..., 1])
        in_new = (np.abs(d_new).max(axis=2) <= r) & (n_new > 1e-9)
        new_term = np.where(
            in_new[..., None], dw * d_new / np.where(n_new > 1e-9, n_new, 1)[..., None], 0
        )
        stay = np.hypot(cand[:, 0] - ax, cand[:, 1] - ay) < 1e-9
        v = base[near][None, :, :] + np.where(stay[:, None, None], 0.0, old_term[None] + new_term)
        idx = direction_indices(v.reshape(-1, 2)).reshape(k, len(near))
        moved = DIRECTION_OFFSETS[idx].sum(axis=1)
        shift += moved - DIRECTION_OFFSETS[base_idx[near]].sum(axis=0)
    gcm = np.asarray(herd.gcm) + shift * (_COW_MOVE_SHARE / herd.size)
    tx, ty = target
    d_at = np.hypot(cand[:, 0] - tx, cand[:, 1] - ty)
    va = cand - gcm
    vt = np.array([tx, ty]) - gcm
    d_ac = np.hypot(va[:, 0], va[:, 1])
    nt = np.hypot(vt[:, 0], vt[:, 1])
    cosang = (va * vt).sum(axis=1) / np.where((d_ac * nt) > 0, d_ac * nt, 1.0)
    ang = np.arccos(np.clip(cosang, -1.0, 1.0))
    return np.stack([d_at, d_ac, ang], axis=1)


def map_action(
    rel: int,
    frame: Frame,
    agent: tuple[int, int],
    herd: Herd,
    target: tuple[float, float],
    base: FloatArray,
    moves: Sequence[Direction],
    weights: CowWeights,
) -> Direction:
    """MapAction() of Algorithm 2 line 28.

    ``base``: the cow-algorithm vectors of ``herd``'s cows on the current board (the agent
    at its current cell), from :meth:`CowBoard.vectors`. ``moves``: feasible compass moves
    (skip is always added).
    """
    if rel == REL_SKIP:
        return Direction.SKIP
    options = [Direction.SKIP, *[m for m in moves if m is not Direction.SKIP]]
    ux, uy = frame.world(rel)
    ax, ay = agent
    cand = np.empty((len(options) + 1, 2), dtype=np.float64)
    cand[0] = (ax + ux, ay + uy)
    for i, m in enumerate(options, start=1):
        cand[i] = (ax + m.dx, ay + m.dy)
    feats = _predict_features(cand, agent, herd, base, target, weights)
    want = feats[0]
    diff = feats[1:] - want
    # Angle difference as arc length at the herd distance: cells, like the other two.
    diff[:, 2] *= max(1.0, float(want[1]))
    cost = (diff * diff).sum(axis=1)
    return options[int(np.argmin(cost))]
