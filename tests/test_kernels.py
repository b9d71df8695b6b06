"""The compiled kernels (the ``fast`` extra) give the numpy path's results bit for bit, and
the switch turns them off."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from herdteam import kernels
from herdteam.tactics import navigation
from herdteam.tactics.navigation import UNREACHED, dilation_field, distance_field

needs_numba = pytest.mark.skipif(
    kernels.layered_bfs is None,
    reason="numba is not installed (the 'fast' extra) or HERDTEAM_NUMBA=0",
)


def _grids(seed: int, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    passable = rng.random((w, h)) > rng.uniform(0.05, 0.5)
    sources = rng.random((w, h)) < rng.uniform(0.0, 0.02)
    return passable, sources


@needs_numba
@pytest.mark.parametrize("seed", range(12))
def test_the_compiled_search_gives_the_dilation_s_counts(seed: int) -> None:
    w, h = [(100, 100), (70, 70), (13, 29), (1, 1)][seed % 4]
    passable, sources = _grids(seed, w, h)
    got = navigation.multi_source_field(passable, sources)
    want = dilation_field(passable, sources)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    assert (got < UNREACHED).sum() > sources.sum() or not passable.any() or not sources.any()
    # stopping at a cell: the layer that reaches it is complete, the rest unreached
    rng = np.random.default_rng(seed + 100)
    for _ in range(5):
        stop = (int(rng.integers(w)), int(rng.integers(h)))
        got = navigation.multi_source_field(passable, sources, stop)
        assert np.array_equal(got, dilation_field(passable, sources, stop)), stop


@needs_numba
def test_the_compiled_search_stops_as_the_dilation_does_at_a_source_and_off_the_map() -> None:
    passable = np.ones((9, 9), dtype=np.bool_)
    passable[4, :] = False  # a wall the search does not cross
    field = distance_field(passable, (2, 2), stop_at=(2, 2))  # the goal: one layer still
    assert np.array_equal(field, dilation_field(passable, field == 0, (2, 2)))
    assert int(field[3, 3]) == 1 and int(field[0, 0]) == UNREACHED
    assert int(distance_field(passable, (2, 2))[8, 8]) == UNREACHED
    assert np.array_equal(distance_field(passable, (20, 20)), np.full((9, 9), UNREACHED))


def test_the_switch_turns_the_kernels_off() -> None:
    env = {**os.environ, kernels.SWITCH: "0"}
    code = "from herdteam import kernels; print(kernels.layered_bfs is None)"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "True"


def test_a_numba_that_cannot_compile_leaves_the_numpy_path_with_a_warning(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def broken_jit(fn: object) -> object:
        raise RuntimeError("this numba does not fit this numpy")

    monkeypatch.setattr(kernels, "_numba_jit", lambda: broken_jit)
    with pytest.warns(UserWarning, match="numba kernels off, numpy path instead"):
        assert kernels._compiled() is None
