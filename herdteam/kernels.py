"""Compiled kernels: the ``fast`` extra (numba), beside the numpy code that gives the same
results.

Only where a benchmark shows the array code is not enough (docs/benchmarks.md, "Compiled
kernels"): a breadth-first search over a whole 100x100 map costs one whole-array numpy pass
per layer, 140 layers deep, a few milliseconds; the queue of a compiled search visits each
cell once. Every kernel here works in integers, so its results are the numpy path's bit for
bit (tests/test_kernels.py compares them on random grids).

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


def _compiled() -> Callable[..., npt.NDArray[np.int32]] | None:
    """The compiled :func:`_layered_bfs`, compiled (or read from the cache) now, at import,
    before any game: not inside the first decision of a live game, whose budget it would
    take. A numba that cannot compile it (a version that does not fit the numpy) leaves
    the numpy path, with a warning."""
    jit = _numba_jit()
    if jit is None:
        return None
    try:
        bfs: Callable[..., npt.NDArray[np.int32]] = jit(_layered_bfs)
        bfs(np.ones((2, 2), dtype=np.bool_), np.eye(2, dtype=np.bool_), -1, -1, 0)
    except Exception as exc:  # numba's errors have no common base class of their own
        warnings.warn(f"herdteam: numba kernels off, numpy path instead ({exc})", stacklevel=2)
        return None
    return bfs


#: the compiled :func:`_layered_bfs`, or None (no numba, or switched off)
layered_bfs = _compiled()

__all__ = ["SWITCH", "layered_bfs"]
