"""Building an agent's :class:`~herdteam.protocol.messages.Perception` from the board.

The view is the ``line_of_sight`` square around the agent clipped to the grid (off-grid
cells are omitted, as the real server does), in the server's order: x outer from posx-r to
posx+r, y inner from posy-r to posy+r. With the board indexed ``[x, y]`` that order is just
a C-order ravel of the clipped window, so a perception costs a slice, one table look-up and
a few small array operations, no per-cell Python.

A distorted cell holds exactly ``Content.UNKNOWN`` (the agent's own cell can be hit too)
and hides its cow from ``cows``.

:class:`BatchViewer` gives what every agent of a batch of games perceives as arrays
(:class:`BatchObservation`): the same cells, cows and agents as the perceptions, for the
same fog draws, with the sight square unclipped (off-grid cells are False).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fake_massim import board as B
from fake_massim.config import WorldConfig
from herdteam.protocol.messages import Content, Perception

_UNKNOWN = np.uint8(Content.UNKNOWN)
_COW = np.uint8(Content.COW)
Axis = npt.NDArray[np.int16]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]


def _frozen(arr: npt.NDArray[np.generic]) -> None:
    arr.flags.writeable = False


class PerceptionBuilder:
    """Caches the per-team content tables and the coordinate axes of clipped windows."""

    def __init__(self, config: WorldConfig, pad: int) -> None:
        self.width, self.height = config.width, config.height
        self.radius = config.line_of_sight // 2
        self.pad = pad
        self.tables = (B.content_table(0), B.content_table(1))
        self._xs: dict[tuple[int, int, int], Axis] = {}
        self._ys: dict[tuple[int, int, int], Axis] = {}
        self._axes: dict[tuple[int, int, int, int], tuple[Axis, Axis]] = {}

    def _window_axes(self, x0: int, x1: int, y0: int, y1: int) -> tuple[Axis, Axis]:
        """Both coordinate axes of a clipped window, one look-up per perception."""
        key = (x0, x1, y0, y1)
        got = self._axes.get(key)
        if got is None:
            got = self._axes[key] = (
                self._axis_x(x0, x1, y1 - y0),
                self._axis_y(y0, y1, x1 - x0),
            )
        return got

    def _axis_x(self, x0: int, x1: int, ny: int) -> Axis:
        key = (x0, x1, ny)
        arr = self._xs.get(key)
        if arr is None:
            arr = np.repeat(np.arange(x0, x1, dtype=np.int16), ny)
            _frozen(arr)
            self._xs[key] = arr
        return arr

    def _axis_y(self, y0: int, y1: int, nx: int) -> Axis:
        key = (y0, y1, nx)
        arr = self._ys.get(key)
        if arr is None:
            arr = np.tile(np.arange(y0, y1, dtype=np.int16), nx)
            _frozen(arr)
            self._ys[key] = arr
        return arr

    def build(
        self,
        board: npt.NDArray[np.uint8],
        cow_at: npt.NDArray[np.int32],
        cow_ids: tuple[str, ...],
        team: int,
        x: int,
        y: int,
        *,
        step: int,
        deadline: int,
        score: int,
        fog: npt.NDArray[np.bool_] | None,
    ) -> Perception:
        r, p = self.radius, self.pad
        x0, x1 = max(0, x - r), min(self.width, x + r + 1)
        y0, y1 = max(0, y - r), min(self.height, y + r + 1)
        window = board[x0 + p : x1 + p, y0 + p : y1 + p]
        contents = self.tables[team].take(window).ravel()  # take: a fresh C-order array
        got = self._axes.get((x0, x1, y0, y1))
        xs, ys = got if got is not None else self._window_axes(x0, x1, y0, y1)
        if fog is not None:
            hidden = fog[x0 - x + r : x1 - x + r, y0 - y + r : y1 - y + r].ravel()
            contents[hidden] = _UNKNOWN
        seen = (contents & _COW).nonzero()[0]
        cows: tuple[tuple[str, int, int], ...] = ()
        if len(seen):
            ids = cow_at[x0:x1, y0:y1].ravel()[seen].tolist()
            cows = tuple(
                zip(
                    list(map(cow_ids.__getitem__, ids)),
                    xs[seen].tolist(),
                    ys[seen].tolist(),
                    strict=True,
                )
            )
        contents.flags.writeable = False
        return Perception(step, str(step + 1), deadline, x, y, score, xs, ys, contents, cows)


@dataclass(frozen=True, slots=True, eq=False)
class BatchObservation:
    """What every agent of G games perceives at one step; arrays with the game first,
    read-only copies. An agent's window is its ``line_of_sight`` square (side L) with its
    origin at ``window_origin`` = its cell - L // 2; ``visible`` marks the window's cells
    inside the grid and not distorted this step, ``obstacles`` the visible obstacles. An
    agent sees a cow that is alive, shown on the board (not hidden by a twin) and on a
    visible cell of its window; it sees an agent (itself too) on a visible cell."""

    step: int
    agent_pos: IntArray  # (G, N, 2)
    window_origin: IntArray  # (G, N, 2)
    cows_seen: BoolArray  # (G, N, C)
    agents_seen: BoolArray  # (G, N, N)
    visible: BoolArray  # (G, N, L, L), [x, y] from the window origin
    obstacles: BoolArray  # (G, N, L, L)
    cow_pos: IntArray  # (G, C, 2)
    scores: npt.NDArray[np.int64]  # (G, 2)


class BatchViewer:
    """Builds :class:`BatchObservation` from a batch's padded boards (G, W+2p, H+2p)."""

    def __init__(self, config: WorldConfig, pad: int) -> None:
        self.width, self.height = config.width, config.height
        self.side = config.line_of_sight
        self.radius = config.line_of_sight // 2
        self.pad = pad
        self._span = np.arange(self.side, dtype=np.intp) - self.radius

    def observe(
        self,
        boards: npt.NDArray[np.uint8],
        cow_at: npt.NDArray[np.int32],
        cow_pos: IntArray,
        cow_alive: BoolArray,
        agent_pos: IntArray,
        fog: BoolArray | None,
        *,
        step: int,
        scores: npt.NDArray[np.int64],
    ) -> BatchObservation:
        n_games, n_agents = agent_pos.shape[:2]
        games = np.arange(n_games, dtype=np.intp)
        wx = agent_pos[:, :, 0, None] + self._span  # (G, N, L)
        wy = agent_pos[:, :, 1, None] + self._span
        in_x = (wx >= 0) & (wx < self.width)
        in_y = (wy >= 0) & (wy < self.height)
        visible = in_x[..., :, None] & in_y[..., None, :]
        if fog is not None:
            visible &= ~fog
        p, rows = self.pad, boards.shape[2]
        bx = np.clip(wx + p, 0, boards.shape[1] - 1)[..., :, None]
        by = np.clip(wy + p, 0, rows - 1)[..., None, :]
        start = games * (boards.shape[1] * rows)
        codes = boards.reshape(-1)[start[:, None, None, None] + bx * rows + by]
        obstacles = visible & ((codes & B.OBSTACLE) != 0)
        ids = np.arange(cow_pos.shape[1], dtype=np.intp)
        shown = cow_alive & (cow_at[games[:, None], cow_pos[..., 0], cow_pos[..., 1]] == ids)
        everyone = np.ones((n_games, n_agents), dtype=np.bool_)
        out = BatchObservation(
            step=step,
            agent_pos=agent_pos.copy(),
            window_origin=agent_pos - self.radius,
            cows_seen=self._sees(agent_pos, cow_pos, shown, fog),
            agents_seen=self._sees(agent_pos, agent_pos, everyone, fog),
            visible=visible,
            obstacles=obstacles,
            cow_pos=cow_pos.copy(),
            scores=scores.copy(),
        )
        for arr in (out.agent_pos, out.window_origin, out.cows_seen, out.agents_seen,
                    out.visible, out.obstacles, out.cow_pos, out.scores):  # fmt: skip
            _frozen(arr)
        return out

    def _sees(
        self, agent_pos: IntArray, things: IntArray, shown: BoolArray, fog: BoolArray | None
    ) -> BoolArray:
        """(G, N, K): which of the things (G, K, 2) each agent sees."""
        r = self.radius
        # In int16 (cells < MAX_GRID): the (G, N, K) temporaries stay small and fast.
        t16, a16 = things.astype(np.int16), agent_pos.astype(np.int16)
        dx = t16[:, None, :, 0] - a16[:, :, None, 0]  # (G, N, K)
        dy = t16[:, None, :, 1] - a16[:, :, None, 1]
        seen: BoolArray = (np.abs(dx) <= r) & (np.abs(dy) <= r) & shown[:, None, :]
        if fog is not None:
            g, i, k = seen.nonzero()  # look up the fog of the window cells only
            seen[g, i, k] = ~fog[g, i, dx[g, i, k] + r, dy[g, i, k] + r]
        return seen


__all__ = ["BatchObservation", "BatchViewer", "PerceptionBuilder"]
