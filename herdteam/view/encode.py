"""The page's compact encoding of a game: positions as per-step deltas in varints.

Entities are the agents, then the cows (``Game.positions``). A cell is coded as
``1 + y * width + x``, and 0 means "not shown". The stream is a sequence of unsigned
LEB128 varints:

- frame 0: one cell code per entity;
- every later frame: the number ``n`` of entities that changed, then ``n`` codes
  ``gap * 9 + k``, where ``gap`` is the number of unchanged entities skipped since the
  previous change in this frame, and ``k`` is 0..7 for a one-cell move (east, northeast,
  north, northwest, west, southwest, south, southeast), or 8 for "jumps": a cell code
  follows.

Agents and cows move at most one cell a step and most do not move, so a step of the 2008
map (12 agents, 100 cows) costs about 36 bytes. The encoder is vectorised with numpy.
"""

from __future__ import annotations

import base64
from typing import Any

import numpy as np
import numpy.typing as npt

from herdteam.errors import RecordingError
from herdteam.view.game import ABSENT, UNKNOWN_SCORE, Game, PosArray
from herdteam.view.palette import cell_size

STREAM_VERSION = 1
#: (dx, dy) of move codes 0..7
MOVE_OFFSETS: tuple[tuple[int, int], ...] = (
    (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1),
)  # fmt: skip
JUMP = 8
_LUT = np.full(9, -1, dtype=np.int64)
for _k, (_dx, _dy) in enumerate(MOVE_OFFSETS):
    _LUT[(_dx + 1) * 3 + (_dy + 1)] = _k

U32 = npt.NDArray[np.uint32]


def _cell_codes(pos: npt.NDArray[np.int16], width: int) -> npt.NDArray[np.int64]:
    x = pos[..., 0].astype(np.int64)
    y = pos[..., 1].astype(np.int64)
    return np.where(x == ABSENT, 0, 1 + y * width + x)


def stream_values(pos: PosArray, width: int) -> npt.NDArray[np.int64]:
    """The integers of the stream, before varint packing."""
    frames, entities = pos.shape[0], pos.shape[1]
    initial = _cell_codes(pos[0], width)
    if frames == 1:
        return initial
    prev, cur = pos[:-1], pos[1:]
    t_idx, e_idx = np.nonzero((prev != cur).any(axis=2))
    a, b = prev[t_idx, e_idx].astype(np.int64), cur[t_idx, e_idx].astype(np.int64)
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    shown = (a[:, 0] != ABSENT) & (b[:, 0] != ABSENT)
    small = shown & (np.abs(dx) <= 1) & (np.abs(dy) <= 1)
    k = np.where(small, _LUT[np.clip((dx + 1) * 3 + (dy + 1), 0, 8)], JUMP)
    starts = np.ones(len(t_idx), dtype=np.bool_)
    starts[1:] = t_idx[1:] != t_idx[:-1]
    prev_e = np.empty_like(e_idx)
    prev_e[0:1] = -1
    prev_e[1:] = e_idx[:-1]
    prev_e[starts] = -1
    codes = (e_idx - prev_e - 1) * 9 + k
    jumps = k == JUMP
    per_change = 1 + jumps.astype(np.int64)
    before = np.cumsum(per_change) - per_change  # values of earlier changes
    steps = frames - 1
    step_values = np.bincount(t_idx, weights=per_change, minlength=steps).astype(np.int64)
    step_before = np.cumsum(step_values) - step_values
    out = np.empty(entities + steps + int(per_change.sum()), dtype=np.int64)
    out[:entities] = initial
    out[entities + step_before + np.arange(steps)] = np.bincount(t_idx, minlength=steps)
    code_at = entities + before + t_idx + 1
    out[code_at] = codes
    out[code_at[jumps] + 1] = _cell_codes(b[jumps].astype(np.int16), width)
    return out


def pack_varints(values: npt.NDArray[np.int64]) -> bytes:
    """Unsigned LEB128, vectorised: 7 bits a byte, high bit set on all but the last."""
    v = values.astype(np.uint64)
    if (values < 0).any() or (v >= 1 << 35).any():
        raise ValueError("varint out of range")
    nbytes = np.ones(len(v), dtype=np.int64)
    for shift in (7, 14, 21, 28):
        nbytes += v >= (1 << shift)
    offset = np.cumsum(nbytes) - nbytes
    out = np.zeros(int(nbytes.sum()), dtype=np.uint8)
    for i in range(5):
        has = nbytes > i
        byte = (v[has] >> np.uint64(7 * i)) & np.uint64(127)
        more = (nbytes[has] > i + 1).astype(np.uint64) << np.uint64(7)
        out[offset[has] + i] = (byte | more).astype(np.uint8)
    return out.tobytes()


def encode_positions(pos: PosArray, width: int) -> bytes:
    return pack_varints(stream_values(pos, width))


def decode_positions(data: bytes, frames: int, entities: int, width: int) -> PosArray:
    """The inverse of :func:`encode_positions` (the page's decoder, in Python, for tests
    and tools). Raises RecordingError on a stream that does not fit."""
    values = _unpack_varints(data)
    out = np.full((frames, entities, 2), ABSENT, dtype=np.int16)
    cur = np.full((entities, 2), ABSENT, dtype=np.int16)
    i = 0

    def take() -> int:
        nonlocal i
        if i >= len(values):
            raise RecordingError("position stream ends early")
        i += 1
        return values[i - 1]

    def place(e: int, code: int) -> None:
        cur[e] = (ABSENT, ABSENT) if code == 0 else ((code - 1) % width, (code - 1) // width)

    for e in range(entities):
        place(e, take())
    out[0] = cur
    for t in range(1, frames):
        e = -1
        for _ in range(take()):
            gap, k = divmod(take(), 9)
            e += gap + 1
            if not 0 <= e < entities:
                raise RecordingError("position stream names an entity that does not exist")
            if k == JUMP:
                place(e, take())
            else:
                cur[e] += MOVE_OFFSETS[k]
        out[t] = cur
    if i != len(values):
        raise RecordingError("position stream has trailing data")
    return out


def _unpack_varints(data: bytes) -> list[int]:
    values, v, shift = [], 0, 0
    for byte in data:
        v |= (byte & 127) << shift
        if byte & 128:
            shift += 7
        else:
            values.append(v)
            v, shift = 0, 0
    if shift:
        raise RecordingError("position stream ends inside a number")
    return values


def _score_changes(scores: npt.NDArray[np.int32]) -> list[list[int | None]]:
    """[frame, ours, theirs] where either changes (None: unknown)."""
    changed = np.ones(len(scores), dtype=np.bool_)
    changed[1:] = (scores[1:] != scores[:-1]).any(axis=1)
    out: list[list[int | None]] = []
    for t in np.nonzero(changed)[0].tolist():
        row = [None if s == UNKNOWN_SCORE else int(s) for s in scores[t].tolist()]
        out.append([t, *row])
    return out


def game_json(game: Game) -> dict[str, Any]:
    """Everything the page needs, JSON-ready; positions as the base64 varint stream."""
    w = game.width
    stream = encode_positions(game.positions(), w)
    seen = None
    if game.first_seen is not None:
        seen = game.first_seen.reshape(-1).tolist()
    return {
        "version": STREAM_VERSION,
        "title": game.title,
        "kind": game.kind.value,
        "width": w,
        "height": game.height,
        "cell": cell_size(w, game.height),
        "frames": game.frames,
        "simulations": game.simulations,
        "teams": list(game.teams),
        "corrals": [None if r is None else [r.x0, r.y0, r.x1, r.y1] for r in game.corrals],
        "obstacles": [y * w + x for x, y in game.obstacles],
        "agents": [{"name": a.name, "team": a.team} for a in game.agents],
        "cows": list(game.cow_ids),
        "stream": base64.b64encode(stream).decode("ascii"),
        "scores": _score_changes(game.scores),
        "seen": seen,
        "behaviours": list(game.behaviours),
        "roles": list(game.roles),
        # [step, slot, behaviour, target x, target y, herd, role]; -1: none
        "notes": [
            [n.step, n.slot, n.behaviour, *(n.target or (-1, -1)), list(n.herd), n.role]
            for n in game.notes
        ],
    }
