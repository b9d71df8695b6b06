"""Compiled kernels: the ``fast`` extra (numba), beside the numpy code that gives the same
results.

Only where a benchmark shows the array code is not enough (docs/benchmarks.md, "Compiled
kernels"): a breadth-first search over a whole 100x100 map costs one whole-array numpy pass
per layer, 140 layers deep, a few milliseconds, where the queue of a compiled search visits
each cell once; the contest mapper's push gains are some forty small numpy calls per agent
and step, and the mapper round them (each agent's feasible moves, its cows' coefficients on
the board as the earlier agents left it) a fifth of the contest team's step. The search
counts in integers; the push gains and the mapper repeat the numpy path's float operations
in its order (no fast-math: no reordering, no fused multiply-add), and the cows'
coefficients are sums of integers below 2^53, exact in any order, so all give the numpy
path's results bit for bit (tests/test_kernels.py compares them).

Without numba, or with ``HERDTEAM_NUMBA=0`` in the environment, every kernel is ``None``
and the callers take their numpy path. The kernels compile when this module is imported
(with the team's code, before a game starts: about a second the first time, then read
from numba's cache next to this file, or in ``NUMBA_CACHE_DIR``, in about 0.3 s).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

#: the environment variable that turns the kernels off ("0")
SWITCH = "HERDTEAM_NUMBA"

# herdteam.numerics' fixed point, as compile-time constants of the kernels
_FIXED_UNITS = float(2**20)
_INT64_MAX = np.iinfo(np.int64).max
_INT64_MIN = np.iinfo(np.int64).min
# the compiled _push_gains and _sight_coefficients, which the compiled _contest_moves
# calls (numba resolves them as globals when it compiles; set by _compiled)
_push_gains_compiled: Any = None
_sight_compiled: Any = None


def _numba_jit() -> Callable[..., Any] | None:
    if os.environ.get(SWITCH, "1") == "0":
        return None
    try:
        from numba import njit  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        return None
    return njit(cache=True, nogil=True)  # type: ignore[no-any-return, unused-ignore]


def _layered_bfs(
    passable: npt.NDArray[np.bool_],
    sources: npt.NDArray[np.bool_],
    stop_x: int,
    stop_y: int,
    unreached: int,
) -> npt.NDArray[np.int32]:
    """8-connected BFS step counts from every ``sources`` cell over ``passable`` cells,
    layer by layer; with ``stop_x >= 0`` it stops after the layer that reaches
    (stop_x, stop_y), the cells beyond left ``unreached``: the numpy dilation's results
    (``herdteam.tactics.navigation.multi_source_field``)."""
    w, h = passable.shape
    dist = np.full((w, h), unreached, dtype=np.int32)
    queue = np.empty(w * h, dtype=np.int64)
    n = 0
    for x in range(w):
        for y in range(h):
            if sources[x, y]:
                dist[x, y] = 0
                queue[n] = x * h + y
                n += 1
    start, layer = 0, 0
    while start < n:
        layer += 1
        end = n
        for i in range(start, end):
            cx, cy = queue[i] // h, queue[i] % h
            for dx in range(-1, 2):
                for dy in range(-1, 2):
                    nx, ny = cx + dx, cy + dy
                    inside = 0 <= nx < w and 0 <= ny < h
                    if inside and passable[nx, ny] and dist[nx, ny] == unreached:
                        dist[nx, ny] = layer
                        queue[n] = nx * h + ny
                        n += 1
        start = end
        if stop_x >= 0 and dist[stop_x, stop_y] != unreached:
            break
    return dist


def _push_gains(
    c: npt.NDArray[np.float64],
    stay: npt.NDArray[np.bool_],
    base: npt.NDArray[np.float64],
    scales: npt.NDArray[np.float64],
    sector: npt.NDArray[np.float64],
    table: npt.NDArray[np.intp],
    steps: npt.NDArray[np.int64],
    f_cow: npt.NDArray[np.int64],
    f_here: int,
    f_cand: npt.NDArray[np.int64],
    codes: npt.NDArray[np.uint8],
    blocking: int,
    pot: npt.NDArray[np.float64],
    max_gain: float,
    ways: npt.NDArray[np.intp],
    totals: npt.NDArray[np.intp],
    due: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """``herdteam.tactics.push.push_gains`` after the cows' coefficients ``c`` (n, k, 2G):
    per cow and candidate the cow model's vector (the groups summed in order), the
    server's sector (``sector``: sin 22.5, sin 67.5, the smallest positive float, the
    shortest vector that moves; ``table``: the sector per code), the cell it walks to or
    its blocked draw (``ways``, ``totals`` per free-neighbour code), the gain clipped to
    ``max_gain``, summed over the cows weighted by ``due``: the numpy path's operations in
    its order, so the same bits."""
    n, k = c.shape[0], c.shape[1]
    groups = scales.shape[0]
    sin_low, sin_high, tiny, min_length = sector[0], sector[1], sector[2], sector[3]
    out = np.zeros(k, dtype=np.float64)
    g_nb = np.empty(9, dtype=np.float64)
    terms = np.empty(8, dtype=np.float64)
    for i in range(n):
        fc = f_cow[i]
        p = pot[fc]
        for j in range(k):
            coef = base[i] if stay[j] else c[i, j]
            vx = coef[0] * scales[0]
            vy = coef[1] * scales[0]
            for g in range(1, groups):
                vx += coef[2 * g] * scales[g]
                vy += coef[2 * g + 1] * scales[g]
            hyp = np.sqrt(vx * vx + vy * vy)
            idx = 0
            if not hyp < min_length:
                sin = abs(vy) / max(hyp, tiny)
                code = int(vx > 0) + (int(vy < 0) << 1) + 8
                code -= int(sin <= sin_low) << 3
                code -= int(sin >= sin_high) << 2
                idx = table[code]
            gain = 0.0
            if idx != 0:
                target = fc + steps[idx]
                taken = ((codes[target] & blocking) != 0 and target != f_here) or (
                    target == f_cand[j]
                )
                if not taken:
                    gain = min(max(p - pot[target], -max_gain), max_gain)
                else:
                    free = 0
                    for m in range(1, 9):
                        nb = fc + steps[m]
                        ok = ((codes[nb] & blocking) == 0 or nb == f_here) and nb != f_cand[j]
                        free |= int(ok) << (m - 1)
                        g_nb[m] = min(max(p - pot[nb], -max_gain), max_gain)
                    for m in range(8):
                        terms[m] = ways[free, m + 1] * g_nb[m + 1]
                    # numpy's pairwise sum of eight
                    total = ((terms[0] + terms[1]) + (terms[2] + terms[3])) + (
                        (terms[4] + terms[5]) + (terms[6] + terms[7])
                    )
                    gain = total / totals[free]
            out[j] += due[i] * gain
    return out


def _sight_coefficients(
    codes: npt.NDArray[np.uint8],
    cell: int,
    offsets: npt.NDArray[np.intp],
    near_add: npt.NDArray[np.intp],
    table: npt.NDArray[np.float64],
    coefficients: npt.NDArray[np.float64],
    out: npt.NDArray[np.float64],
) -> None:
    """``herdteam.cowmodel.BoardSight.coefficients`` of the cow on flat ``cell`` into
    ``out``: integer-valued weights times integer coefficients, every partial sum below
    2^53 (the sight checks it: ``BoardSight.exact``), so the sum is exact in any order."""
    out[:] = 0.0
    for j in range(len(offsets)):
        w = table[codes[cell + offsets[j]] + near_add[j]]
        if w != 0.0:
            for c in range(out.shape[0]):
                out[c] += w * coefficients[j, c]


def _contest_moves(
    codes: npt.NDArray[np.uint8],
    rows: int,
    pad: int,
    no_go: npt.NDArray[np.bool_],
    offsets_x: npt.NDArray[np.int64],
    offsets_y: npt.NDArray[np.int64],
    xs: npt.NDArray[np.int64],
    ys: npt.NDArray[np.int64],
    roam: npt.NDArray[np.bool_],
    intent_x: npt.NDArray[np.float64],
    intent_y: npt.NDArray[np.float64],
    intent_weight: npt.NDArray[np.float64],
    cows: npt.NDArray[np.int64],
    due: npt.NDArray[np.float64],
    sight_offsets: npt.NDArray[np.intp],
    near_add: npt.NDArray[np.intp],
    weight_table: npt.NDArray[np.float64],
    coefficients: npt.NDArray[np.float64],
    pull: npt.NDArray[np.float64],
    pull_reach: int,
    near_reach: int,
    scales: npt.NDArray[np.float64],
    sector: npt.NDArray[np.float64],
    sector_table: npt.NDArray[np.intp],
    blocking: int,
    agent_bit: int,
    pot: npt.NDArray[np.float64],
    max_gain: float,
    ways: npt.NDArray[np.intp],
    totals: npt.NDArray[np.intp],
) -> npt.NDArray[np.int64]:
    """``herdteam.learning.contestmap.contest_moves`` for agents ``xs, ys`` in order: the
    feasible moves (skip always; no cell blocked at the step's start or taken by an
    earlier agent; no ``no_go`` cell unless the agent ``roam``s), the intent's distance
    cost, the push gains of the cows within the cow sight + 1 (:func:`_push_gains` after
    their coefficients on the board as the earlier agents left it), the best score in
    fixed point (the first of equal ones); ``codes`` (the game's padded board, flat)
    follows the agents' moves as the numpy path's does. The numpy path's operations in
    its order, so the same moves."""
    steps = offsets_x * rows + offsets_y
    blocks = np.empty(len(codes), dtype=np.bool_)
    for i in range(len(codes)):
        blocks[i] = (codes[i] & blocking) != 0
    groups2 = coefficients.shape[1]
    reach = pull_reach
    out = np.zeros(len(xs), dtype=np.int64)
    moves = np.empty(9, dtype=np.int64)
    score = np.empty(9, dtype=np.float64)
    near = np.empty(len(cows), dtype=np.int64)
    for a in range(len(xs)):
        x, y = xs[a], ys[a]
        here = (x + pad) * rows + y + pad
        k = 0
        for d in range(9):
            t = here + steps[d]
            # a cell not blocked is on the map (the padding is off-grid, so blocked)
            ok = d == 0 or not blocks[t]
            if ok and d and not roam[a]:
                ok = not no_go[x + offsets_x[d], y + offsets_y[d]]
            if ok:
                moves[k] = d
                k += 1
        for j in range(k):
            dx = float(x + offsets_x[moves[j]]) - intent_x[a]
            dy = float(y + offsets_y[moves[j]]) - intent_y[a]
            score[j] = -intent_weight[a] * np.sqrt(dx * dx + dy * dy)
        n = 0
        for i in range(len(cows)):
            if abs(cows[i, 0] - x) <= near_reach and abs(cows[i, 1] - y) <= near_reach:
                near[n] = i
                n += 1
        if n:
            base = np.empty((n, groups2), dtype=np.float64)
            c = np.empty((n, k, groups2), dtype=np.float64)
            stay = np.zeros(k, dtype=np.bool_)
            f_cow = np.empty(n, dtype=np.int64)
            f_cand = np.empty(k, dtype=np.int64)
            due_near = np.empty(n, dtype=np.float64)
            for j in range(k):
                stay[j] = moves[j] == 0
                f_cand[j] = here + steps[moves[j]]
            for q in range(n):
                i = near[q]
                cx, cy = cows[i, 0], cows[i, 1]
                f_cow[q] = (cx + pad) * rows + cy + pad
                due_near[q] = due[i]
                _sight_compiled(
                    codes, f_cow[q], sight_offsets, near_add, weight_table, coefficients, base[q]
                )
                ox, oy = x - cx + reach, y - cy + reach
                for j in range(k):
                    kx = x + offsets_x[moves[j]] - cx + reach
                    ky = y + offsets_y[moves[j]] - cy + reach
                    for g in range(groups2):
                        c[q, j, g] = (base[q, g] - pull[ox, oy, g]) + pull[kx, ky, g]
            gains = _push_gains_compiled(
                c, stay, base, scales, sector, sector_table, steps, f_cow, here, f_cand,
                codes, blocking, pot, max_gain, ways, totals, due_near,
            )  # fmt: skip
            for j in range(k):
                score[j] += gains[j]
        best, top = 0, 0
        for j in range(k):
            v = score[j]
            if v != v or v == np.inf:
                f = _INT64_MAX
            elif v == -np.inf:
                f = _INT64_MIN
            else:
                f = int(np.floor(v * _FIXED_UNITS + 0.5))
            if j == 0 or f > top:
                best, top = moves[j], f
        out[a] = best
        if best:
            to = here + steps[best]
            blocks[to] = True
            codes[here] &= ~agent_bit & 0xFF
            codes[to] |= agent_bit
    return out


def _frozen(a: npt.NDArray[Any]) -> npt.NDArray[Any]:
    a.flags.writeable = False
    return a


def _warm_push_gains(fn: Callable[..., Any]) -> None:
    """One call with the argument types of ``herdteam.tactics.push.push_gains``, read-only
    where its arrays are (the sight kernel's scales, the cow model's tables): numba
    compiles once per set of types and flags, and a second set would compile inside a
    game's first decision (tests/test_kernels.py plays a game and counts them)."""
    f, i = np.zeros, np.int64
    fn(f((1, 2, 2)), np.zeros(2, dtype=np.bool_), f((1, 2)), _frozen(np.ones(1)),
       _frozen(np.ones(4)), _frozen(np.zeros(12, dtype=np.intp)), np.zeros(9, dtype=i),
       np.zeros(1, dtype=i), 0, np.zeros(2, dtype=i), np.zeros(1, dtype=np.uint8), 1, f(1), 3.0,
       _frozen(np.zeros((256, 9), dtype=np.intp)), _frozen(np.ones(256, dtype=np.intp)),
       np.ones(1))


def _warm_contest_moves(fn: Callable[..., Any]) -> None:
    """One call with the argument types of ``herdteam.learning.contestmap``'s compiled
    mapper (see :func:`_warm_push_gains`): one agent beside one cow on a 7x7 board."""
    f, i, b, p = np.zeros, np.int64, np.bool_, np.intp
    fn(np.zeros(49, dtype=np.uint8), 7, 1, np.zeros((5, 5), dtype=b), _frozen(np.zeros(9, dtype=i)),
       _frozen(np.zeros(9, dtype=i)), np.array([3], dtype=i), np.array([3], dtype=i),
       np.zeros(1, dtype=b), f(1), f(1), f(1), np.array([[3, 4]], dtype=i), np.ones(1),
       _frozen(np.zeros(1, dtype=p)), _frozen(np.zeros(1, dtype=p)), _frozen(f(1)),
       _frozen(f((1, 2))), _frozen(f((5, 5, 2))), 2, 1, _frozen(np.ones(1)),
       _frozen(np.ones(4)), _frozen(np.zeros(12, dtype=p)), 1, 2, f(49), 3.0,
       _frozen(np.zeros((256, 9), dtype=p)), _frozen(np.ones(256, dtype=p)))  # fmt: skip


Kernels = tuple[Callable[..., Any], Callable[..., Any], Callable[..., Any]]


def _compiled() -> Kernels | None:
    """The compiled kernels, compiled (or read from the cache) now, at import, before any
    game: not inside the first decision of a live game, whose budget it would take. A
    numba that cannot compile them (a version that does not fit the numpy) leaves the
    numpy path, with a warning."""
    global _push_gains_compiled, _sight_compiled
    jit = _numba_jit()
    if jit is None:
        return None
    try:
        bfs, gains = jit(_layered_bfs), jit(_push_gains)
        bfs(np.ones((2, 2), dtype=np.bool_), np.eye(2, dtype=np.bool_), -1, -1, 0)
        _warm_push_gains(gains)
        # the mapper calls these two; numba reads them as globals when it compiles it
        _push_gains_compiled, _sight_compiled = gains, jit(_sight_coefficients)
        moves = jit(_contest_moves)
        _warm_contest_moves(moves)
    except Exception as exc:  # numba's errors have no common base class of their own
        warnings.warn(f"herdteam: numba kernels off, numpy path instead ({exc})", stacklevel=2)
        return None
    return bfs, gains, moves


_KERNELS = _compiled()
#: the compiled :func:`_layered_bfs`, or None (no numba, or switched off)
layered_bfs: Callable[..., npt.NDArray[np.int32]] | None = _KERNELS[0] if _KERNELS else None
#: the compiled :func:`_push_gains`, or None
push_gains: Callable[..., npt.NDArray[np.float64]] | None = _KERNELS[1] if _KERNELS else None
#: the compiled :func:`_contest_moves`, or None
contest_moves: Callable[..., npt.NDArray[np.int64]] | None = _KERNELS[2] if _KERNELS else None

__all__ = ["SWITCH", "contest_moves", "layered_bfs", "push_gains"]
