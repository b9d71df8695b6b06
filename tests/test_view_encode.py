"""The page's position stream: varints and per-step deltas decode back to the positions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from herdteam.errors import RecordingError
from herdteam.view.encode import (
    _unpack_varints,
    decode_positions,
    encode_positions,
    pack_varints,
    stream_values,
)


def test_varints_are_leb128() -> None:
    values = np.array([0, 1, 127, 128, 300, 16383, 16384, 2**21, 2**28 + 5, 2**35 - 1])
    data = pack_varints(values)
    assert data[:4] == bytes([0, 1, 127, 0x80 | 0]) and data[4] == 1  # 128 = 0x80 0x01
    assert data[5:7] == bytes([0xAC, 0x02])  # 300
    assert _unpack_varints(data) == values.tolist()
    with pytest.raises(ValueError):
        pack_varints(np.array([-1]))


def test_one_step_moves_cost_one_value_and_jumps_two() -> None:
    pos = np.full((3, 4, 2), -1, dtype=np.int16)
    pos[:, 0] = [(2, 2), (3, 2), (3, 2)]  # moves east, then stays
    pos[:, 2] = [(5, 5), (5, 5), (0, 9)]  # stays, then jumps
    pos[2, 3] = (1, 1)  # appears
    w = 10
    values = stream_values(pos, w).tolist()
    # frame 0: cells 1+y*w+x, 0 = not shown; frame 1: one change, entity 0 east (gap 0,
    # code 0); frame 2: two changes, entity 2 (gap 2 -> 2*9+8) jumps to cell 91, entity 3
    # (gap 0 -> 8) appears at cell 12
    assert values == [23, 0, 56, 0, 1, 0, 2, 26, 91, 8, 12]
    assert (decode_positions(encode_positions(pos, w), 3, 4, w) == pos).all()


@st.composite
def _trajectories(draw: st.DrawFn) -> tuple[np.ndarray, int]:
    frames = draw(st.integers(1, 30))
    entities = draw(st.integers(1, 12))
    width = draw(st.integers(1, 150))
    height = draw(st.integers(1, 150))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    pos = np.empty((frames, entities, 2), dtype=np.int16)
    pos[0, :, 0] = rng.integers(0, width, entities)
    pos[0, :, 1] = rng.integers(0, height, entities)
    for t in range(1, frames):
        step = rng.integers(-1, 2, (entities, 2))
        step[rng.random(entities) < 0.6] = 0  # most stay
        pos[t] = pos[t - 1] + step
        pos[t, :, 0] = np.clip(pos[t, :, 0], 0, width - 1)
        pos[t, :, 1] = np.clip(pos[t, :, 1], 0, height - 1)
        jump = rng.random(entities) < 0.1
        pos[t, jump, 0] = rng.integers(0, width, int(jump.sum()))
        pos[t, jump, 1] = rng.integers(0, height, int(jump.sum()))
    hidden = rng.random((frames, entities)) < 0.15
    pos[hidden] = -1
    return pos, width


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_trajectories())
def test_the_stream_decodes_to_the_positions(case: tuple[np.ndarray, int]) -> None:
    pos, width = case
    frames, entities = pos.shape[:2]
    data = encode_positions(pos, width)
    assert (decode_positions(data, frames, entities, width) == pos).all()


def test_a_damaged_stream_is_a_recording_error() -> None:
    pos = np.zeros((4, 3, 2), dtype=np.int16)
    pos[1:, 0] = (1, 0)
    data = encode_positions(pos, 5)
    with pytest.raises(RecordingError, match="ends"):
        decode_positions(data[:-1] + bytes([0x80]), 4, 3, 5)
    with pytest.raises(RecordingError, match="early"):
        decode_positions(data[:-2], 4, 3, 5)
    with pytest.raises(RecordingError, match="trailing"):
        decode_positions(data + bytes([0]), 4, 3, 5)
    # frame 0: one entity at cell 1; frame 1: one change, 5 entities on (gap 5)
    with pytest.raises(RecordingError, match="entity"):
        decode_positions(pack_varints(np.array([1, 1, 5 * 9])), 2, 1, 5)


def test_a_long_game_costs_a_few_dozen_bytes_a_step() -> None:
    """2008-map-like: 112 entities, about 35 of them moving one cell a step."""
    rng = np.random.default_rng(0)
    frames, entities = 2000, 112
    moves = rng.integers(-1, 2, (frames, entities, 2))
    moves[rng.random((frames, entities)) < 0.7] = 0
    pos = (np.cumsum(moves, axis=0) + 1000).astype(np.int16) % 70
    data = encode_positions(pos, 70)
    assert (decode_positions(data, frames, entities, 70) == pos).all()
    assert len(data) / frames < 45
