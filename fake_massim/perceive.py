"""Building an agent's :class:`~herdteam.protocol.messages.Perception` from the board.

The view is the ``line_of_sight`` square around the agent clipped to the grid (off-grid
cells are omitted, as the real server does), in the server's order: x outer from posx-r to
posx+r, y inner from posy-r to posy+r. With the board indexed ``[x, y]`` that order is just
a C-order ravel of the clipped window, so a perception costs a slice, one table look-up and
a few small array operations, no per-cell Python.

A distorted cell holds exactly ``Content.UNKNOWN`` (the agent's own cell can be hit too)
and hides its cow from ``cows``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fake_massim import board as B
from fake_massim.config import WorldConfig
from herdteam.protocol.messages import Content, Perception

_UNKNOWN = np.uint8(Content.UNKNOWN)
_COW = np.uint8(Content.COW)
Axis = npt.NDArray[np.int16]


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


__all__ = ["PerceptionBuilder"]
