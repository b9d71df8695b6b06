"""What an agent without a herd does (outside the paper's six behaviours).

The paper's behaviours only apply to an agent that sees a herd. An agent that sees no cows
(outside its own corral) heads for the nearest cow the *team* remembers (TeamView) that no
herd-holding ally is already next to; with no such cow it explores: it heads for the
centre of the coarse block of the map seen least recently (ties: nearest), so the team
sweeps the map. Targets are kept for a few steps to avoid dithering.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from herdteam import numerics
from herdteam.protocol.messages import Direction
from herdteam.tactics.corral import Corral
from herdteam.tactics.navigation import greedy_step
from herdteam.teamview import TeamView

BLOCK = 10
KEEP_TARGET_STEPS = 15
COW_MAX_AGE = 40
CLAIM_RADIUS = 6


@dataclass(frozen=True, slots=True)
class ExploreTarget:
    x: float
    y: float
    chosen_step: int
    is_cow: bool


def least_recent_block(
    view: TeamView, pos: tuple[int, int], block: int = BLOCK
) -> tuple[float, float]:
    """Centre of the block with the oldest ``last_seen`` (never seen counts as oldest);
    ties go to the nearest block."""
    w, h = view.width, view.height
    nbx, nby = math.ceil(w / block), math.ceil(h / block)
    pad = np.full((nbx * block, nby * block), np.iinfo(np.int32).max, dtype=np.int64)
    pad[:w, :h] = view.last_seen
    ages = pad.reshape(nbx, block, nby, block).min(axis=(1, 3))
    cx = (np.arange(nbx) * block + block / 2.0).clip(0, w - 1)
    cy = (np.arange(nby) * block + block / 2.0).clip(0, h - 1)
    dist = numerics.hypot_np(cx[:, None] - pos[0], cy[None, :] - pos[1])
    # Oldest first; distance breaks ties (scaled below one step of age).
    score = ages.astype(np.float64) + dist / (2.0 * (w + h))
    i, j = np.unravel_index(int(np.argmin(numerics.fixed_np(score))), score.shape)
    return (float(cx[i]), float(cy[j]))


class Explorer:
    """Per-agent exploration state."""

    def __init__(self) -> None:
        self.target: ExploreTarget | None = None

    def choose_target(
        self,
        view: TeamView,
        pos: tuple[int, int],
        corral: Corral,
        claimed: Sequence[tuple[int, int]],
    ) -> ExploreTarget:
        cows = view.cow_positions(max_age=COW_MAX_AGE)
        if len(cows):
            c = corral
            outside = ~(
                (cows[:, 0] >= c.x0)
                & (cows[:, 0] <= c.x1)
                & (cows[:, 1] >= c.y0)
                & (cows[:, 1] <= c.y1)
            )
            cows = cows[outside]
            if len(cows) and len(claimed):
                cl = np.asarray(claimed, dtype=np.int64).reshape(-1, 2)
                cheb = np.abs(cows[:, None, :] - cl[None, :, :]).max(axis=2)
                cows = cows[(cheb > CLAIM_RADIUS).all(axis=1)]
            if len(cows):
                d = numerics.hypot_np(cows[:, 0] - pos[0], cows[:, 1] - pos[1])
                k = int(np.argmin(numerics.fixed_np(d)))
                return ExploreTarget(float(cows[k, 0]), float(cows[k, 1]), view.step, True)
        x, y = least_recent_block(view, pos)
        return ExploreTarget(x, y, view.step, False)

    def action(
        self,
        view: TeamView,
        pos: tuple[int, int],
        corral: Corral,
        claimed: Sequence[tuple[int, int]],
        is_blocked: Callable[[int, int], bool],
        rng: np.random.Generator,
    ) -> Direction:
        t = self.target
        stale = t is None or view.step - t.chosen_step >= KEEP_TARGET_STEPS
        near = t is not None and numerics.fixed_dist((t.x, t.y), pos) <= numerics.fixed(2.0)
        if not stale and near:
            stale = True
        if stale:
            t = self.choose_target(view, pos, corral, claimed)
            self.target = t
        assert t is not None
        return greedy_step(pos, (t.x, t.y), is_blocked, rng)


# --- team exploration: several agents, claimed cows, map partitions ----------------------


def nearest_unclaimed_cow(
    view: TeamView,
    pos: tuple[int, int],
    corral: Corral,
    others: Sequence[tuple[float, float]],
    max_age: int = COW_MAX_AGE,
    radius: int = CLAIM_RADIUS,
) -> tuple[float, float] | None:
    """The remembered cow (seen within ``max_age`` steps, outside ``corral``) nearest to
    ``pos`` that is farther than ``radius`` (Chebyshev) from every point of ``others``
    (herds being worked, other agents' targets); None if there is none."""
    cows = view.cow_positions(max_age=max_age)
    if not len(cows):
        return None
    cows = cows[~corral.holds(cows)]
    if len(cows) and others:
        cl = np.asarray(others, dtype=np.float64).reshape(-1, 2)
        cheb = np.abs(cows[:, None, :] - cl[None, :, :]).max(axis=2)
        cows = cows[(cheb > radius).all(axis=1)]
    if not len(cows):
        return None
    d = numerics.hypot_np(cows[:, 0] - pos[0], cows[:, 1] - pos[1])
    k = int(np.argmin(numerics.fixed_np(d)))
    return (float(cows[k, 0]), float(cows[k, 1]))


class BlockMap:
    """The map cut into ``block``-sized squares for exploring: which square was seen
    least recently. The corral's cells and known obstacles count as just seen (nobody
    needs to look there)."""

    def __init__(self, width: int, height: int, corral: Corral, block: int = BLOCK) -> None:
        self.width, self.height, self.corral, self.block = width, height, corral, block
        self.shape = (math.ceil(width / block), math.ceil(height / block))
        self.cx = (np.arange(self.shape[0]) * block + block / 2.0).clip(0, width - 1)
        self.cy = (np.arange(self.shape[1]) * block + block / 2.0).clip(0, height - 1)

    def oldest(
        self,
        view: TeamView,
        pos: tuple[int, int],
        taken: Sequence[tuple[float, float]] = (),
        region: tuple[float, float, float, float] | None = None,
    ) -> tuple[float, float]:
        """Centre of the square seen least recently (ties: nearest ``pos``), skipping the
        squares of ``taken`` points and, with ``region`` (x0, y0, x1, y1), the squares
        whose centre lies outside it (unless that leaves none)."""
        w, h, c, b = self.width, self.height, self.corral, self.block
        nbx, nby = self.shape
        pad = np.full((nbx * b, nby * b), np.iinfo(np.int32).max, dtype=np.int64)
        pad[:w, :h] = view.last_seen
        pad[c.x0 : c.x1 + 1, c.y0 : c.y1 + 1] = view.step
        pad[:w, :h][view.obstacles] = view.step
        ages = pad.reshape(nbx, b, nby, b).min(axis=(1, 3)).astype(np.float64)
        cx, cy = self.cx, self.cy
        for tx, ty in taken:
            ix = numerics.fixed_np(np.abs(cx - tx)).argmin()
            iy = numerics.fixed_np(np.abs(cy - ty)).argmin()
            ages[ix, iy] = np.inf
        if region is not None:
            x0, y0, x1, y1 = region
            outside = ~(((cx >= x0) & (cx <= x1))[:, None] & ((cy >= y0) & (cy <= y1))[None, :])
            if (~outside & np.isfinite(ages)).any():
                ages[outside] = np.inf
        dist = numerics.hypot_np(cx[:, None] - pos[0], cy[None, :] - pos[1])
        score = ages + dist / (2.0 * (w + h))
        i, j = np.unravel_index(int(np.argmin(numerics.fixed_np(score))), score.shape)
        return (float(cx[i]), float(cy[j]))


def strips(width: int, height: int, n: int) -> list[tuple[float, float, float, float]]:
    """The map cut into ``n`` equal strips across its longer side, as (x0, y0, x1, y1)."""
    n = max(1, n)
    out = []
    for k in range(n):
        if width >= height:
            out.append((width * k / n, 0.0, width * (k + 1) / n - 1.0, height - 1.0))
        else:
            out.append((0.0, height * k / n, width - 1.0, height * (k + 1) / n - 1.0))
    return out
