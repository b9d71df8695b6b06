"""Compiled kernels: the ``fast`` extra (numba), beside the numpy code that gives the same
results.

Only where a benchmark shows the array code is not enough (docs/benchmarks.md, "Compiled
kernels"): a breadth-first search over a whole 100x100 map costs one whole-array numpy
pass per layer, where a compiled queue visits each cell once; elsewhere a step of the
team is a few hundred small numpy calls on arrays of six to a few hundred elements, whose
fixed cost a loop does not pay: the contest mapper with its push gains, the paper's
action mapper, the cows' clusters, the team's herds and maps, the learning core's
classification and action choice, atan2.

The same results: integers where the numpy path counts (the search, the clusters, the
herds, the maps); the cows' coefficients are sums of integers below 2^53, exact in any
order; every float operation in the numpy path's order (no fast-math: no reordering, no
fused multiply-add), compared in the same fixed point (tests/test_kernels.py compares
every kernel with its numpy path). Each caller checks ``herdteam.numerics.perturbed()``
where its results are floats and takes the numpy path inside the determinism tests'
other rounding.

Without numba, or with ``HERDTEAM_NUMBA=0`` in the environment, every kernel is ``None``
and the callers take their numpy path. The kernels compile when this module is imported
(with the team's code, before a game starts, never inside a live decision: about 20 s the
first time on a slow machine, then read from numba's cache next to this file, or in
``NUMBA_CACHE_DIR``, in under 2 s).

One module, for all its length: numba's cache is kept per source file and checked
against that file only, so a kernel calling a helper of another file would keep its
compiled copy of the old helper after that file changed (an upgrade, an edit). Here a
change anywhere recompiles everything.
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

#: The cow model's tables as the mappers' kernels read them
#: (``herdteam.cowmodel.compiled_tables``): the sight square's flat offsets, each cell's
#: near/far addend, the weight table, the sight kernel's coefficients, the agent's pull
#: per offset, the kernel's scales, the server's sector constants and its sector table.
CowTables = tuple[Any, Any, Any, Any, Any, Any, Any, Any]

# herdteam.numerics' fixed point, as compile-time constants of the kernels
_FIXED_UNITS = float(2**20)
_FIXED_UNITS_INT = 2**20
_INT64_MAX = np.iinfo(np.int64).max
_INT64_MIN = np.iinfo(np.int64).min
# the compiled helpers the kernels call (numba resolves them as globals when it compiles
# a kernel; set by _compiled before it compiles the kernels)
_push_gains_compiled: Any = None
_sight_compiled: Any = None
_vector_compiled: Any = None
_sector_compiled: Any = None
_atan2_compiled: Any = None
_fixed_compiled: Any = None
_find_compiled: Any = None
_cluster_compiled: Any = None
_relative_compiled: Any = None
_chosen_compiled: Any = None
_leaders_compiled: Any = None
_shapes_compiled: Any = None
_cow_moves_compiled: Any = None


def argument(a: npt.ArrayLike, dtype: type) -> npt.NDArray[Any]:
    """``a`` as the kernels were compiled to take arrays (numba compiles once per dtype,
    layout and writability): C-contiguous, writable, of ``dtype``; a copy only where
    needed."""
    out: npt.NDArray[Any] = np.ascontiguousarray(a, dtype=dtype)
    return out if out.flags.writeable else out.copy()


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


def _vector(coef: npt.NDArray[np.float64], scales: npt.NDArray[np.float64]) -> tuple[float, float]:
    """A cow's weighted vector from its integer coefficients (``SightKernel.combine``: the
    groups summed in order)."""
    vx = coef[0] * scales[0]
    vy = coef[1] * scales[0]
    for g in range(1, scales.shape[0]):
        vx += coef[2 * g] * scales[g]
        vy += coef[2 * g + 1] * scales[g]
    return vx, vy


def _sector(
    vx: float, vy: float, sector: npt.NDArray[np.float64], table: npt.NDArray[np.intp]
) -> int:
    """The move a cow makes for its vector (``herdteam.cowmodel.direction_indices``):
    ``sector`` holds sin 22.5, sin 67.5, the smallest positive float and the shortest
    vector that moves; ``table`` the sector per code."""
    hyp = np.sqrt(vx * vx + vy * vy)
    if hyp < sector[3]:
        return 0
    sin = abs(vy) / max(hyp, sector[2])
    code = int(vx > 0) + (int(vy < 0) << 1) + 8
    code -= int(sin <= sector[0]) << 3
    code -= int(sin >= sector[1]) << 2
    return int(table[code])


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
    out = np.zeros(k, dtype=np.float64)
    g_nb = np.empty(9, dtype=np.float64)
    terms = np.empty(8, dtype=np.float64)
    for i in range(n):
        fc = f_cow[i]
        p = pot[fc]
        for j in range(k):
            vx, vy = _vector_compiled(base[i] if stay[j] else c[i, j], scales)
            idx = _sector_compiled(vx, vy, sector, table)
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
    codes: npt.NDArray[np.uint8], cell: int, model: CowTables, out: npt.NDArray[np.float64]
) -> None:
    """``herdteam.cowmodel.BoardSight.coefficients`` of the cow on flat ``cell`` into
    ``out``: integer-valued weights times integer coefficients, every partial sum below
    2^53 (the sight checks it: ``BoardSight.exact``), so the sum is exact in any order."""
    offsets, near_add, table, coefficients = model[0], model[1], model[2], model[3]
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
    model: CowTables,
    pull_reach: int,
    near_reach: int,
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
    pull, scales, sector, sector_table = model[4], model[5], model[6], model[7]
    groups2 = pull.shape[2]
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
                _sight_compiled(codes, f_cow[q], model, base[q])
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
            f = _fixed_compiled(score[j])
            if j == 0 or f > top:
                best, top = moves[j], f
        out[a] = best
        if best:
            to = here + steps[best]
            blocks[to] = True
            codes[here] &= ~agent_bit & 0xFF
            codes[to] |= agent_bit
    return out


def _atan2(y: float, x: float, c: npt.NDArray[np.float64]) -> float:
    """``herdteam.numerics.atan2`` (Cephes' atan, the same operations in the same order;
    ``c``: ``numerics.atan_constants()``)."""
    if x == 0.0:
        if y == 0.0:
            return 0.0
        return c[13] if y > 0.0 else -c[13]
    t = abs(y) / abs(x)
    if t > c[10]:
        z, add, more = -1.0 / t, c[13], c[11]
    elif t <= 0.66:
        z, add, more = t, 0.0, 0.0
    else:
        z, add, more = (t - 1.0) / (t + 1.0), c[14], 0.5 * c[11]
    zz = z * z
    p = (((c[0] * zz + c[1]) * zz + c[2]) * zz + c[3]) * zz + c[4]
    q = ((((zz + c[5]) * zz + c[6]) * zz + c[7]) * zz + c[8]) * zz
    q += c[9]
    a = z * (zz * p / q) + z
    if add != 0.0:
        a = add + (a + more)
    if x < 0.0:
        a = c[12] - a
    if y != 0.0:
        return a if y > 0.0 else -a
    return a if x > 0.0 else c[12]


def _fixed(v: float) -> int:
    """``herdteam.numerics.fixed_np`` of one value (+inf and NaN the largest int64, -inf
    the smallest)."""
    if v != v or v == np.inf:
        return _INT64_MAX
    if v == -np.inf:
        return _INT64_MIN
    return int(np.floor(v * _FIXED_UNITS + 0.5))


def _cow_moves(
    bo: npt.NDArray[np.float64],
    gx: int,
    gy: int,
    dx: float,
    dy: float,
    model: CowTables,
    reach: int,
    r: int,
    pull_weight: float,
    offsets_x: npt.NDArray[np.int64],
    offsets_y: npt.NDArray[np.int64],
    moved: npt.NDArray[np.int64],
) -> None:
    """One cow's predicted move for each of a request's ten candidates, added to
    ``moved`` (10, 2): ``bo`` its coefficients on the board with the agent on its cell
    (``gx, gy`` from the cow), less the agent's pull (changed in place); the compass moves
    move the agent's pull in the integer coefficients, the continuous move (candidate 0,
    ``dx, dy`` from the cow) adds a float pull of ``pull_weight``."""
    pull, scales, sector, sector_table = model[4], model[5], model[6], model[7]
    groups2 = pull.shape[2]
    coeff = np.empty(groups2, dtype=np.float64)
    for q in range(groups2):
        bo[q] -= pull[gx + reach, gy + reach, q]  # the board without the agent
    for d in range(9):
        for q in range(groups2):
            coeff[q] = pull[gx + offsets_x[d] + reach, gy + offsets_y[d] + reach, q] + bo[q]
        vx, vy = _vector_compiled(coeff, scales)
        idx = _sector_compiled(vx, vy, sector, sector_table)
        moved[d + 1, 0] += offsets_x[idx]
        moved[d + 1, 1] += offsets_y[idx]
    length = np.sqrt(dx * dx + dy * dy)
    nx, ny = 0.0, 0.0
    if not (abs(dx) > r or abs(dy) > r or not length > 1e-9):
        nx = pull_weight * dx / max(length, 1e-9)
        ny = pull_weight * dy / max(length, 1e-9)
    bx, by = _vector_compiled(bo, scales)
    idx = _sector_compiled(nx + bx, ny + by, sector, sector_table)
    moved[0, 0] += offsets_x[idx]
    moved[0, 1] += offsets_y[idx]


def _map_moves(
    codes: npt.NDArray[np.uint8],
    rows: int,
    pad: int,
    stride: int,
    game: npt.NDArray[np.int64],
    agent: npt.NDArray[np.int64],
    gcm: npt.NDArray[np.float64],
    target: npt.NDArray[np.float64],
    member: npt.NDArray[np.bool_],
    cow_xy: npt.NDArray[np.int64],
    ideal: npt.NDArray[np.float64],
    offsets_x: npt.NDArray[np.int64],
    offsets_y: npt.NDArray[np.int64],
    model: CowTables,
    pull_reach: int,
    sight_radius: int,
    pull_weight: float,
    blocking: int,
    atan: npt.NDArray[np.float64],
    move_share: float,
) -> npt.NDArray[np.int64]:
    """``herdteam.learning.mapper.map_moves`` (the paper's action mapper, Section 3.3)
    for every request: the herd's predicted shift per candidate (its cows within the cow
    sight + 1 of the agent, each cow's move for the agent on the candidate's cell, in the
    cow model's integer coefficients; candidate 0, the continuous move, with a float
    pull), the changes of (D_at, D_ac, alpha) against the continuous move's, the
    cheapest feasible compass move in fixed point (the first of equal ones). The numpy
    path's operations in its order, so the same moves."""
    n = len(game)
    pull = model[4]
    groups2 = pull.shape[2]
    r, reach, half_pi = sight_radius, pull_reach, atan[13]
    out = np.zeros(n, dtype=np.int64)
    bo = np.empty(groups2, dtype=np.float64)
    cand = np.empty((10, 2), dtype=np.float64)
    feats = np.empty((3, 10), dtype=np.float64)
    for i in range(n):
        g, ax, ay = game[i], agent[i, 0], agent[i, 1]
        cand[0, 0], cand[0, 1] = float(ax) + ideal[i, 0], float(ay) + ideal[i, 1]
        for d in range(9):
            cand[d + 1, 0] = float(ax + offsets_x[d])
            cand[d + 1, 1] = float(ay + offsets_y[d])
        moved = np.zeros((10, 2), dtype=np.int64)
        size = 0
        for c in range(member.shape[1]):
            if not member[i, c]:
                continue
            size += 1
            px, py = cow_xy[g, c, 0], cow_xy[g, c, 1]
            gx, gy = ax - px, ay - py
            if abs(gx) > r + 1 or abs(gy) > r + 1:
                continue
            cell = (g * stride + px + pad) * rows + py + pad
            _sight_compiled(codes, cell, model, bo)
            _cow_moves_compiled(bo, gx, gy, cand[0, 0] - px, cand[0, 1] - py, model,
                                reach, r, pull_weight, offsets_x, offsets_y, moved)  # fmt: skip
        share = move_share / float(size)
        tx, ty = target[i, 0], target[i, 1]
        for d in range(10):
            hx = gcm[i, 0] + float(moved[d, 0] - moved[1, 0]) * share
            hy = gcm[i, 1] + float(moved[d, 1] - moved[1, 1]) * share
            v0x, v0y = cand[d, 0] - tx, cand[d, 1] - ty
            vax, vay = cand[d, 0] - hx, cand[d, 1] - hy
            vtx, vty = tx - hx, ty - hy
            feats[0, d] = np.sqrt(v0x * v0x + v0y * v0y)
            feats[1, d] = np.sqrt(vax * vax + vay * vay)
            length = np.sqrt(vtx * vtx + vty * vty)
            cross = vax * vty - vay * vtx
            dot = vax * vtx + vay * vty
            if feats[1, d] * length > 0:
                feats[2, d] = _atan2_compiled(abs(cross), dot, atan)
            else:
                feats[2, d] = half_pi
        arc = max(1.0, feats[1, 0])
        best, top = 0, 0
        for d in range(9):
            t = (g * stride + pad + ax + offsets_x[d]) * rows + pad + ay + offsets_y[d]
            if d and (codes[t] & blocking) != 0:
                f = _INT64_MAX
            else:
                e0 = feats[0, d + 1] - feats[0, 0]
                e1 = feats[1, d + 1] - feats[1, 0]
                e2 = (feats[2, d + 1] - feats[2, 0]) * arc
                f = _fixed_compiled(e0 * e0 + e1 * e1 + e2 * e2)
            if d == 0 or f < top:
                best, top = d, f
        out[i] = best
    return out


def _find(parent: npt.NDArray[np.int64], i: int) -> int:
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        parent[i], i = root, parent[i]
    return root


def _cluster_labels(pos: npt.NDArray[np.int64], threshold: int) -> npt.NDArray[np.int64]:
    """``herdteam.tactics.herd.cluster_labels``: each cow's component under Chebyshev
    distance <= ``threshold``, labelled by its smallest index (a union-find whose roots
    are the smallest index; cows found through a grid of cell lists, each pair once)."""
    n = len(pos)
    parent = np.arange(n, dtype=np.int64)
    if n <= 1:
        return parent
    t = threshold
    x0, y0 = pos[:, 0].min() - t, pos[:, 1].min() - t
    w, h = pos[:, 0].max() - x0 + t + 1, pos[:, 1].max() - y0 + t + 1
    head = np.full(w * h, -1, dtype=np.int64)
    chain = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        cell = (pos[i, 0] - x0) * h + pos[i, 1] - y0
        chain[i], head[cell] = head[cell], i
    for i in range(n):
        cx, cy = pos[i, 0] - x0, pos[i, 1] - y0
        for dx in range(-t, t + 1):
            for dy in range(-t, t + 1):
                j = head[(cx + dx) * h + cy + dy]
                while j >= 0:
                    if j < i:
                        a, b = _find_compiled(parent, i), _find_compiled(parent, j)
                        if a != b:
                            parent[max(a, b)] = min(a, b)
                    j = chain[j]
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i] = _find_compiled(parent, i)
    return out


def _atan2_array(
    y: npt.NDArray[np.float64], x: npt.NDArray[np.float64], c: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``herdteam.numerics.atan2_np`` of flat arrays (:func:`_atan2` element by element)."""
    out = np.empty(len(y), dtype=np.float64)
    for i in range(len(y)):
        out[i] = _atan2_compiled(y[i], x[i], c)
    return out


def _chosen_clusters(
    visible: npt.NDArray[np.bool_],
    cow_label: npt.NDArray[np.int64],
    cow_xy: npt.NDArray[np.int64],
    agents: npt.NDArray[np.int64],
    able: npt.NDArray[np.bool_],
) -> npt.NDArray[np.int64]:
    """Each able agent's cluster (``cow_label``, -1 for cows nobody sees): the most cows it
    sees, then the nearest centre of them in fixed point, then the lowest label; -1 for
    none (``herdteam.learning.herds.choose_herds``)."""
    g_n, n_n, c_n = visible.shape
    chosen = np.full(g_n * n_n, -1, dtype=np.int64)
    labs = np.empty(c_n, dtype=np.int64)
    cows = np.empty(c_n, dtype=np.int64)
    for k in range(g_n * n_n):
        g, a = k // n_n, k % n_n
        m = 0
        for c in range(c_n):
            if able[g, a] and visible[g, a, c]:
                labs[m], cows[m] = cow_label[g, c], c
                m += 1
        order = np.argsort(labs[:m], kind="mergesort")
        best_count, best_near, start = 0, 0, 0
        while start < m:  # the runs of one label
            lab = labs[order[start]]
            end, sx, sy = start, 0.0, 0.0
            while end < m and labs[order[end]] == lab:
                sx += float(cow_xy[g, cows[order[end]], 0])
                sy += float(cow_xy[g, cows[order[end]], 1])
                end += 1
            seen = end - start
            dx = sx / seen - agents[g, a, 0]
            dy = sy / seen - agents[g, a, 1]
            near = _fixed_compiled(dx * dx + dy * dy)
            if seen > best_count or (seen == best_count and near < best_near):
                chosen[k], best_count, best_near = lab, seen, near
            start = end
    return chosen


def _group_leaders(
    chosen: npt.NDArray[np.int64], agents: npt.NDArray[np.int64], radius: int, cooperate: bool
) -> npt.NDArray[np.int64]:
    """Each agent's group leader, the lowest agent index of its component: allies on the
    same cluster within ``radius`` (Chebyshev) are linked (``herds.groups``); itself
    without ``cooperate``."""
    g_n, n_n = agents.shape[0], agents.shape[1]
    leader = np.empty(g_n * n_n, dtype=np.int64)
    for k in range(g_n * n_n):
        leader[k] = k % n_n
    for g in range(g_n if cooperate else 0):  # min-label propagation: at most N rounds
        for _ in range(n_n):
            changed = False
            for i in range(n_n):
                for j in range(n_n):
                    ki, kj = g * n_n + i, g * n_n + j
                    if chosen[ki] < 0 or chosen[ki] != chosen[kj]:
                        continue
                    gap = max(abs(agents[g, i, 0] - agents[g, j, 0]),
                              abs(agents[g, i, 1] - agents[g, j, 1]))  # fmt: skip
                    if gap <= radius and leader[kj] < leader[ki]:
                        leader[ki] = leader[kj]
                        changed = True
            if not changed:
                break
    return leader


def _herd_shapes(
    member: npt.NDArray[np.bool_], cow_xy: npt.NDArray[np.int64], n_agents: int
) -> tuple[Any, Any, Any]:
    """Centre, radius and size of every agent's herd (``herds.herd_shape``): exact sums
    of integers over the count, the square root of the largest squared distance."""
    k_n, c_n = member.shape
    gcm = np.zeros((k_n, 2), dtype=np.float64)
    far = np.zeros(k_n, dtype=np.float64)
    count = np.zeros(k_n, dtype=np.int64)
    for k in range(k_n):
        g = k // n_agents
        sx, sy = 0.0, 0.0
        for c in range(c_n):
            if member[k, c]:
                sx += float(cow_xy[g, c, 0])
                sy += float(cow_xy[g, c, 1])
                count[k] += 1
        safe = max(count[k], 1)
        gcm[k, 0], gcm[k, 1] = sx / safe, sy / safe
        for c in range(c_n):
            if member[k, c]:
                dx = float(cow_xy[g, c, 0]) - gcm[k, 0]
                dy = float(cow_xy[g, c, 1]) - gcm[k, 1]
                far[k] = max(far[k], dx * dx + dy * dy)
    return gcm, np.sqrt(far), count


def _team_herds(
    visible: npt.NDArray[np.bool_],
    cow_xy: npt.NDArray[np.int64],
    agents: npt.NDArray[np.int64],
    able: npt.NDArray[np.bool_],
    threshold: int,
    width: int,
    cooperate: bool,
    radius: int,
) -> tuple[Any, ...]:
    """``herdteam.learning.herds.team_herds`` (G games of N agents, C cow keys): the team's
    cows clustered per game (labels: the flat index, game-major, of a cluster's first cow;
    the games apart along x), each agent's cluster (:func:`_chosen_clusters`), the groups
    (:func:`_group_leaders`), the herds (a group's union) and their shapes. Returns
    (member, has, label, leader, size, gcm, radius, count) as that function does."""
    g_n, n_n, c_n = visible.shape
    k_n = g_n * n_n
    flat = np.full((g_n, c_n), -1, dtype=np.int64)
    pos = np.empty((g_n * c_n, 2), dtype=np.int64)
    f_n = 0
    for g in range(g_n):
        for c in range(c_n):
            if visible[g, :, c].any():
                flat[g, c] = f_n
                pos[f_n, 0] = cow_xy[g, c, 0] + g * (width + threshold + 1)
                pos[f_n, 1] = cow_xy[g, c, 1]
                f_n += 1
    labels = _cluster_compiled(pos[:f_n].copy(), threshold)
    cow_label = np.full((g_n, c_n), -1, dtype=np.int64)
    for g in range(g_n):
        for c in range(c_n):
            if flat[g, c] >= 0:
                cow_label[g, c] = labels[flat[g, c]]
    chosen = _chosen_compiled(visible, cow_label, cow_xy, agents, able)
    leader = _leaders_compiled(chosen, agents, radius, cooperate)
    # each herd: the cows its group's members chose (alone: its own)
    member = np.zeros((k_n, c_n), dtype=np.bool_)
    size = np.zeros(k_n, dtype=np.int64)
    for k in range(k_n):
        g = k // n_n
        for j in range(g * n_n, (g + 1) * n_n):
            if chosen[k] < 0 or leader[j] != leader[k]:
                continue
            size[k] += 1
            for c in range(c_n):
                if chosen[j] >= 0 and visible[g, j % n_n, c] and cow_label[g, c] == chosen[j]:
                    member[k, c] = True
    gcm, rad, count = _shapes_compiled(member, cow_xy, n_n)
    return member, chosen >= 0, chosen, leader, size, gcm, rad, count


def _classify(
    agent: npt.NDArray[np.float64],
    gcm: npt.NDArray[np.float64],
    target: npt.NDArray[np.float64],
    leader: npt.NDArray[np.int64],
    group: npt.NDArray[np.bool_],
    work: npt.NDArray[np.bool_],
    zone_b: npt.NDArray[np.bool_],
    previous: npt.NDArray[np.int64],
    n_agents: int,
    limits: npt.NDArray[np.float64],
    bins: npt.NDArray[np.int64],
    atan: npt.NDArray[np.float64],
    degrees: float,
) -> tuple[Any, Any, Any, Any]:
    """``herdteam.learning.core.classify`` but for the Q-values (K agent rows, games of
    ``n_agents``): Eq. 3's features (``learning.decide.features``), Eq. 4's sums over each
    agent's group (``core.group_sums``: members in index order), the behaviour with its
    hysteresis (``limits``: the threshold, minus and plus the hysteresis), the state
    (``bins``: d, a, the distance and angle bins) and the herd frame
    (``decide.frames``). Returns (behaviour, state, forward, inward), 0 where not
    ``work``. The numpy path's operations in its order, so the same results."""
    k_n = len(agent)
    feats = np.empty((k_n, 3), dtype=np.float64)
    for k in range(k_n):
        acx, acy = agent[k, 0] - gcm[k, 0], agent[k, 1] - gcm[k, 1]
        tcx, tcy = target[k, 0] - gcm[k, 0], target[k, 1] - gcm[k, 1]
        atx, aty = agent[k, 0] - target[k, 0], agent[k, 1] - target[k, 1]
        feats[k, 0] = np.sqrt(atx * atx + aty * aty)
        feats[k, 1] = np.sqrt(acx * acx + acy * acy)
        if (acx == 0 and acy == 0) or (tcx == 0 and tcy == 0):
            feats[k, 2] = 0.0
        else:
            cross = acx * tcy - acy * tcx
            dot = acx * tcx + acy * tcy
            feats[k, 2] = _atan2_compiled(abs(cross), dot, atan) * degrees
    behaviour = np.zeros(k_n, dtype=np.int64)
    state = np.zeros(k_n, dtype=np.int64)
    forward = np.empty((k_n, 2), dtype=np.float64)
    inward = np.empty((k_n, 2), dtype=np.float64)
    sums = np.empty(3, dtype=np.float64)
    for k in range(k_n):
        g0 = (k // n_agents) * n_agents
        grouped = group[k] and work[k]
        members = 0
        sums[:] = 0.0
        for j in range(g0, g0 + n_agents):
            if (j == k and not grouped) or (
                grouped and group[j] and work[j] and leader[j] == leader[k]
            ):
                members += 1
                for q in range(3):
                    sums[q] += feats[j, q]
        members = max(members, 1)
        kind_prev = previous[k] // 2 if previous[k] >= 0 else -1
        limit = limits[1] if kind_prev == 0 else (limits[2] if kind_prev == 1 else limits[0])
        herding = _fixed_compiled(sums[2] / members) > _fixed_compiled(limit)
        kind = 2 if zone_b[k] else (0 if herding else 1)
        unit = _FIXED_UNITS_INT * members
        bt = min(max(_fixed_compiled(sums[0]) // (unit * bins[0]), 0), bins[2] - 1)
        bc = min(max(_fixed_compiled(sums[1]) // (unit * bins[0]), 0), bins[2] - 1)
        ba = min(max(_fixed_compiled(sums[2]) // (unit * bins[1]), 0), bins[3] - 1)
        if work[k]:
            behaviour[k] = 2 * kind + int(grouped)
            state[k] = (bt * bins[2] + bc) * bins[3] + ba
        fx, fy = target[k, 0] - gcm[k, 0], target[k, 1] - gcm[k, 1]
        n = np.sqrt(fx * fx + fy * fy)
        if n == 0.0:
            fx, fy = gcm[k, 0] - agent[k, 0], gcm[k, 1] - agent[k, 1]
            n = np.sqrt(fx * fx + fy * fy)
        if n == 0.0:
            fx, fy, n = 1.0, 0.0, 1.0
        side = (agent[k, 1] - gcm[k, 1]) * fx - (agent[k, 0] - gcm[k, 0]) * fy
        sign = -1.0 if _fixed_compiled(side) > 0 else 1.0
        forward[k, 0], forward[k, 1] = fx / n, fy / n
        inward[k, 0], inward[k, 1] = -sign * forward[k, 1], sign * forward[k, 0]
    return behaviour, state, forward, inward


def _relative_of(
    vx: float, vy: float, fx: float, fy: float, ix: float, iy: float,
    atan: npt.NDArray[np.float64], degrees: float,
) -> int:
    """``herdteam.learning.decide.relative_of`` of one vector: the relative heading
    (1..8) nearest it in the frame (forward, inward), 0 (skip) for the zero vector."""
    f = vx * fx + vy * fy
    i = vx * ix + vy * iy
    if f == 0.0 and i == 0.0:
        return 0
    # numpy's mod by 360 of an angle in [-180, 180] degrees: fmod leaves it as it is, and
    # a negative one takes the divisor's sign (plus 360)
    theta = _atan2_compiled(i, f, atan) * degrees
    if theta < 0.0:
        theta += 360.0
    return int(np.floor((theta + 22.5) / 45.0)) % 8 + 1


def _select(
    rows: npt.NDArray[np.float64],
    behaviour: npt.NDArray[np.int64],
    coin: npt.NDArray[np.float64],
    draw: npt.NDArray[np.float64],
    epsilon: npt.NDArray[np.float64],
    agent: npt.NDArray[np.float64],
    gcm: npt.NDArray[np.float64],
    radius: npt.NDArray[np.float64],
    forward: npt.NDArray[np.float64],
    inward: npt.NDArray[np.float64],
    heuristics: bool,
    haql: float,
    standoff: float,
    atan: npt.NDArray[np.float64],
    degrees: float,
) -> npt.NDArray[np.int64]:
    """``herdteam.learning.core.select`` (lines 24-28) for every row: the epsilon coin
    (``coin < epsilon``), the Section 3.4 hint (the middle action; for a following agent
    the rotational motion, ``decide.rotational``), exploring by the hint or uniformly
    (``draw``), else greedy over the fixed-point values (HAQL: ``haql`` more on the hint),
    ties by the pick-th of them (``draw``). The numpy path's operations in its order."""
    k_n, a_n = rows.shape
    out = np.zeros(k_n, dtype=np.int64)
    values = np.empty(a_n, dtype=np.int64)
    for k in range(k_n):
        kind = behaviour[k] // 2
        uniform = min(int(draw[k] * a_n), a_n - 1)
        hint = 1  # REL_FORWARD
        if kind == 1:  # following: circle the GCM to the herd's back
            vx, vy = agent[k, 0] - gcm[k, 0], agent[k, 1] - gcm[k, 1]
            dist = np.sqrt(vx * vx + vy * vy)
            bx, by = -forward[k, 0], -forward[k, 1]
            if dist == 0.0:
                wx, wy = bx, by
            else:
                ux, uy = vx / dist, vy / dist
                tx, ty = -uy, ux
                if tx * bx + ty * by < 0:
                    tx, ty = -tx, -ty
                err = min(max(radius[k] + standoff - dist, -2.0), 2.0)
                wx, wy = tx + (0.5 * err) * ux, ty + (0.5 * err) * uy
            hint = _relative_compiled(wx, wy, forward[k, 0], forward[k, 1], inward[k, 0],
                                inward[k, 1], atan, degrees)  # fmt: skip
        if coin[k] < epsilon[k]:
            out[k] = hint if heuristics and kind != 2 else uniform
            continue
        top = _INT64_MIN
        for a in range(a_n):
            v = rows[k, a] + haql if haql > 0.0 and kind != 2 and a == hint else rows[k, a]
            values[a] = _fixed_compiled(v)
            top = max(top, values[a])
        ties = 0
        for a in range(a_n):
            ties += values[a] == top
        pick = min(int(draw[k] * ties), ties - 1)
        for a in range(a_n):
            if values[a] == top:
                if pick == 0:
                    out[k] = a
                    break
                pick -= 1
    return out


def _fold_maps(
    seen: npt.NDArray[np.bool_],
    obstacles_seen: npt.NDArray[np.bool_],
    present: npt.NDArray[np.bool_],
    pos: npt.NDArray[np.int64],
    cow_seen: npt.NDArray[np.bool_],
    cow_cells: npt.NDArray[np.int64],
    step: int,
    stamp: int,
    last_seen: npt.NDArray[np.int32],
    obstacles: npt.NDArray[np.bool_],
    seen_in: npt.NDArray[np.int32],
    cow_in: npt.NDArray[np.int32],
    cow_xy: npt.NDArray[np.int64],
    cow_step: npt.NDArray[np.int64],
    ever: npt.NDArray[np.bool_],
) -> None:
    """``herdteam.learning.teammap.TeamMaps.update`` after its room for the cow keys, in
    place: every window cell an agent perceived is seen at ``step`` (and an obstacle if
    it holds one), stamped ``stamp``; the cows the team sees are where they are now;
    remembered cows not seen again whose cell was seen without a cow are forgotten."""
    g_n, n_n, side = seen.shape[0], seen.shape[1], seen.shape[2]
    width, height = last_seen.shape[1], last_seen.shape[2]
    r = side // 2
    c_n = cow_seen.shape[2]
    for g in range(g_n):
        for a in range(n_n):
            if not present[g, a]:
                continue
            x0, y0 = pos[g, a, 0] - r, pos[g, a, 1] - r
            for i in range(side):
                for j in range(side):
                    x, y = x0 + i, y0 + j
                    # off-grid cells are never seen; the test keeps a slip in bounds
                    if seen[g, a, i, j] and 0 <= x < width and 0 <= y < height:
                        last_seen[g, x, y] = step
                        seen_in[g, x, y] = stamp
                        if obstacles_seen[g, a, i, j]:
                            obstacles[g, x, y] = True
        for c in range(c_n):
            for a in range(n_n):
                if cow_seen[g, a, c]:
                    cow_in[g, cow_cells[g, c, 0], cow_cells[g, c, 1]] = stamp
                    break
        for c in range(c_n):
            sighted = False
            for a in range(n_n):
                sighted = sighted or cow_seen[g, a, c]
            if sighted:
                cow_xy[g, c, 0], cow_xy[g, c, 1] = cow_cells[g, c, 0], cow_cells[g, c, 1]
                cow_step[g, c] = step
                ever[g, c] = True
            elif cow_step[g, c] >= 0:
                x, y = cow_xy[g, c, 0], cow_xy[g, c, 1]
                if seen_in[g, x, y] == stamp and cow_in[g, x, y] != stamp:
                    cow_step[g, c] = -1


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


def _warm_tables() -> CowTables:
    """Tables of :data:`CowTables`' types (all read-only, as the cow model keeps them)."""
    f, p = np.zeros, np.intp
    return (_frozen(np.zeros(1, dtype=p)), _frozen(np.zeros(1, dtype=p)), _frozen(f(1)),
            _frozen(f((1, 2))), _frozen(f((5, 5, 2))), _frozen(np.ones(1)), _frozen(np.ones(4)),
            _frozen(np.zeros(12, dtype=p)))  # fmt: skip


def _warm_contest_moves(fn: Callable[..., Any]) -> None:
    """One call with the argument types of ``herdteam.learning.contestmap``'s compiled
    mapper (see :func:`_warm_push_gains`): one agent beside one cow on a 7x7 board."""
    f, i, b, p = np.zeros, np.int64, np.bool_, np.intp
    fn(np.zeros(49, dtype=np.uint8), 7, 1, np.zeros((5, 5), dtype=b),
       _frozen(np.zeros(9, dtype=i)), _frozen(np.zeros(9, dtype=i)), np.array([3], dtype=i),
       np.array([3], dtype=i),
       np.zeros(1, dtype=b), f(1), f(1), f(1), np.array([[3, 4]], dtype=i), np.ones(1),
       _warm_tables(), 2, 1, 1, 2, f(49), 3.0, _frozen(np.zeros((256, 9), dtype=p)),
       _frozen(np.ones(256, dtype=p)))  # fmt: skip


def _warm_map_moves(fn: Callable[..., Any]) -> None:
    """One call with the argument types of ``herdteam.learning.mapper``'s compiled mapper
    (see :func:`_warm_push_gains`): one agent beside one cow of its herd, one game."""
    f, i, b = np.zeros, np.int64, np.bool_
    fn(np.zeros(49, dtype=np.uint8), 7, 1, 7, np.zeros(1, dtype=i), np.array([[3, 3]], dtype=i),
       f((1, 2)), f((1, 2)), np.ones((1, 1), dtype=b), np.array([[[3, 4]]], dtype=i), f((1, 2)),
       _frozen(np.zeros(9, dtype=i)), _frozen(np.zeros(9, dtype=i)), _warm_tables(), 2, 1,
       -1.0, 1, _frozen(np.ones(15)), 0.5)  # fmt: skip


def _warm_classify(fn: Callable[..., Any]) -> None:
    """One call with the argument types of ``herdteam.learning.core``'s compiled step
    (see :func:`_warm_push_gains`): one agent of one game."""
    f, i, b = np.zeros, np.int64, np.bool_
    fn(f((1, 2)), f((1, 2)), f((1, 2)), np.zeros(1, dtype=i), np.zeros(1, dtype=b),
       np.ones(1, dtype=b), np.zeros(1, dtype=b), np.zeros(1, dtype=i), 1, f(3),
       np.ones(4, dtype=i), _frozen(np.ones(15)), 1.0)  # fmt: skip


def _warm_select(fn: Callable[..., Any]) -> None:
    """One call with the argument types of ``herdteam.learning.core``'s compiled choice
    (see :func:`_warm_push_gains`): one following agent."""
    f = np.zeros
    fn(f((1, 9)), np.full(1, 2, dtype=np.int64), f(1), f(1), f(1), f((1, 2)), f((1, 2)), f(1),
       np.ones((1, 2)), f((1, 2)), True, 0.5, 3.0, _frozen(np.ones(15)), 1.0)  # fmt: skip


def _warm_fold_maps(fn: Callable[..., Any]) -> None:
    """One call with the argument types of ``herdteam.learning.teammap``'s compiled update
    (see :func:`_warm_push_gains`): one agent of one game on a 3x3 map."""
    b, i, i32 = np.bool_, np.int64, np.int32
    fn(np.ones((1, 1, 3, 3), dtype=b), np.zeros((1, 1, 3, 3), dtype=b), np.ones((1, 1), dtype=b),
       np.ones((1, 1, 2), dtype=i), np.ones((1, 1, 1), dtype=b), np.ones((1, 1, 2), dtype=i), 1,
       1, np.zeros((1, 3, 3), dtype=i32), np.zeros((1, 3, 3), dtype=b),
       np.zeros((1, 3, 3), dtype=i32), np.zeros((1, 3, 3), dtype=i32),
       np.zeros((1, 1, 2), dtype=i), np.zeros((1, 1), dtype=i),
       np.zeros((1, 1), dtype=b))  # fmt: skip


Kernels = tuple[Callable[..., Any], ...]


def _compiled() -> Kernels | None:
    """The compiled kernels, compiled (or read from the cache) now, at import, before any
    game: not inside the first decision of a live game, whose budget it would take. A
    numba that cannot compile them (a version that does not fit the numpy) leaves the
    numpy path, with a warning."""
    global _push_gains_compiled, _sight_compiled, _vector_compiled, _sector_compiled
    global _atan2_compiled, _fixed_compiled, _find_compiled, _cluster_compiled
    global _relative_compiled, _chosen_compiled, _leaders_compiled, _shapes_compiled
    global _cow_moves_compiled
    jit = _numba_jit()
    if jit is None:
        return None
    try:
        _vector_compiled, _sector_compiled = jit(_vector), jit(_sector)
        bfs, gains = jit(_layered_bfs), jit(_push_gains)
        bfs(np.ones((2, 2), dtype=np.bool_), np.eye(2, dtype=np.bool_), -1, -1, 0)
        _warm_push_gains(gains)
        # the mappers call these; numba reads them as globals when it compiles them
        _push_gains_compiled, _sight_compiled = gains, jit(_sight_coefficients)
        _atan2_compiled, _fixed_compiled = jit(_atan2), jit(_fixed)
        _cow_moves_compiled = jit(_cow_moves)
        moves, paper_moves = jit(_contest_moves), jit(_map_moves)
        _warm_contest_moves(moves)
        _warm_map_moves(paper_moves)
        _find_compiled, clusters = jit(_find), jit(_cluster_labels)
        clusters(np.zeros((2, 2), dtype=np.int64), 1)
        _chosen_compiled, _leaders_compiled = jit(_chosen_clusters), jit(_group_leaders)
        _cluster_compiled, _shapes_compiled = clusters, jit(_herd_shapes)
        herds = jit(_team_herds)
        herds(np.ones((1, 1, 1), dtype=np.bool_), np.zeros((1, 1, 2), dtype=np.int64),
              np.zeros((1, 1, 2), dtype=np.int64), np.ones((1, 1), dtype=np.bool_), 3, 5, True, 4)
        angles = jit(_atan2_array)
        angles(np.ones(1), np.ones(1), _frozen(np.ones(15)))
        plans = jit(_classify)
        _warm_classify(plans)
        _relative_compiled, choices = jit(_relative_of), jit(_select)
        _warm_select(choices)
        maps = jit(_fold_maps)
        _warm_fold_maps(maps)
    except Exception as exc:  # numba's errors have no common base class of their own
        warnings.warn(f"herdteam: numba kernels off, numpy path instead ({exc})", stacklevel=2)
        return None
    return bfs, gains, moves, paper_moves, clusters, angles, herds, plans, choices, maps


_KERNELS = _compiled()
#: the compiled :func:`_layered_bfs`, or None (no numba, or switched off)
layered_bfs: Callable[..., npt.NDArray[np.int32]] | None = _KERNELS[0] if _KERNELS else None
#: the compiled :func:`_push_gains`, or None
push_gains: Callable[..., npt.NDArray[np.float64]] | None = _KERNELS[1] if _KERNELS else None
#: the compiled :func:`_contest_moves`, or None
contest_moves: Callable[..., npt.NDArray[np.int64]] | None = _KERNELS[2] if _KERNELS else None
#: the compiled :func:`_map_moves`, or None
map_moves: Callable[..., npt.NDArray[np.int64]] | None = _KERNELS[3] if _KERNELS else None

#: the compiled :func:`_cluster_labels`, or None
cluster_labels: Callable[..., npt.NDArray[np.int64]] | None = _KERNELS[4] if _KERNELS else None

#: the compiled :func:`_atan2_array`, or None
atan2: Callable[..., npt.NDArray[np.float64]] | None = _KERNELS[5] if _KERNELS else None

#: the compiled :func:`_classify`, or None
classify: Callable[..., tuple[Any, ...]] | None = _KERNELS[7] if _KERNELS else None
#: the compiled :func:`_fold_maps`, or None
fold_maps: Callable[..., None] | None = _KERNELS[9] if _KERNELS else None
#: the compiled :func:`_select`, or None
select: Callable[..., npt.NDArray[np.int64]] | None = _KERNELS[8] if _KERNELS else None
#: the compiled :func:`_team_herds`, or None
team_herds: Callable[..., tuple[Any, ...]] | None = _KERNELS[6] if _KERNELS else None

__all__ = [
    "SWITCH",
    "argument",
    "atan2",
    "classify",
    "cluster_labels",
    "contest_moves",
    "fold_maps",
    "layered_bfs",
    "map_moves",
    "push_gains",
    "select",
    "team_herds",
]
