"""Compiled kernels: the ``fast`` extra (numba), beside the numpy code that gives the same
results.

Only where a benchmark shows the array code is not enough (docs/benchmarks.md, "Compiled
kernels"): a breadth-first search over a whole 100x100 map costs one whole-array numpy pass
per layer, 140 layers deep, a few milliseconds, where the queue of a compiled search visits
each cell once; the contest mapper's push gains are some forty small numpy calls per agent
and step. The search counts in integers; the push gains repeat the numpy path's float
operations in its order (no fast-math: no reordering, no fused multiply-add), so both give
the numpy path's results bit for bit (tests/test_kernels.py compares them).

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


def _compiled() -> tuple[Callable[..., Any], Callable[..., Any]] | None:
    """The compiled kernels, compiled (or read from the cache) now, at import, before any
    game: not inside the first decision of a live game, whose budget it would take. A
    numba that cannot compile them (a version that does not fit the numpy) leaves the
    numpy path, with a warning."""
    jit = _numba_jit()
    if jit is None:
        return None
    try:
        bfs, gains = jit(_layered_bfs), jit(_push_gains)
        bfs(np.ones((2, 2), dtype=np.bool_), np.eye(2, dtype=np.bool_), -1, -1, 0)
        _warm_push_gains(gains)
    except Exception as exc:  # numba's errors have no common base class of their own
        warnings.warn(f"herdteam: numba kernels off, numpy path instead ({exc})", stacklevel=2)
        return None
    return bfs, gains


_KERNELS = _compiled()
#: the compiled :func:`_layered_bfs`, or None (no numba, or switched off)
layered_bfs: Callable[..., npt.NDArray[np.int32]] | None = _KERNELS[0] if _KERNELS else None
#: the compiled :func:`_push_gains`, or None
push_gains: Callable[..., npt.NDArray[np.float64]] | None = _KERNELS[1] if _KERNELS else None

__all__ = ["SWITCH", "layered_bfs", "push_gains"]
