"""When each cow moves next: cows move on a fixed phase, one step in three.

The server gives every cow a phase once (docs/fidelity.md, "cow phases") and moves it only in
the steps of that phase, so one observed move tells a cow's phase for the rest of the
simulation: a cow seen on one cell at perception ``k - 1`` and on another at perception
``k`` moves again between perceptions ``k + 2`` and ``k + 3``, ``k + 5`` and ``k + 6`` ...
Whether the server numbers its steps from 0 or 1 does not matter: only the residue of the
perception steps at which moves are seen is used.

A pusher that knows which cows move in the coming step can weigh them fully and the others
not at all (a cow that is not due does not react to where an agent stands now); a cow never
seen moving counts with the prior ``1 / period``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from herdteam.protocol.messages import Perception

FloatArray = npt.NDArray[np.float64]


class PhaseTracker:
    """The phase of every cow the team has seen move (one tracker per team and simulation).

    Cows are the team's integer keys (arrays grown as keys appear): :meth:`observe_keys`
    and :meth:`due_key_weights`. The string-id methods (:meth:`update`, :meth:`due_next`,
    :meth:`due_weights`, :meth:`known`) give ids their own keys first, for callers that
    hold perceptions."""

    def __init__(self, period: int = 3) -> None:
        if period < 1:
            raise ValueError(f"a cow period must be positive, got {period}")
        self.period = period
        self._last_step = np.full(0, -(10**9), dtype=np.int64)
        self._last_xy = np.zeros((0, 2), dtype=np.int64)
        self._residue = np.full(0, -1, dtype=np.int64)  # step % period after a move; -1
        self._ids: dict[str, int] = {}

    def _grow(self, n: int) -> None:
        have = len(self._residue)
        if n <= have:
            return
        size = max(n, 2 * have, 64)
        grow = size - have
        self._last_step = np.concatenate([self._last_step, np.full(grow, -(10**9), np.int64)])
        self._last_xy = np.concatenate([self._last_xy, np.zeros((grow, 2), np.int64)])
        self._residue = np.concatenate([self._residue, np.full(grow, -1, np.int64)])

    def observe_keys(self, step: int, keys: npt.ArrayLike, cells: npt.ArrayLike) -> None:
        """Fold in the cows (keys) the team sees at perception ``step`` on ``cells``."""
        k = np.asarray(keys, dtype=np.int64).reshape(-1)
        xy = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        if not len(k):
            return
        self._grow(int(k.max()) + 1)
        moved = (self._last_step[k] == step - 1) & (self._last_xy[k] != xy).any(axis=1)
        self._residue[k[moved]] = step % self.period
        self._last_step[k] = step
        self._last_xy[k] = xy

    def due_key_weights(self, keys: npt.ArrayLike, step: int, not_due: float = 0.0) -> FloatArray:
        """Per cow: 1 if it moves in the coming step, ``not_due`` if it does not, and the
        prior ``1 / period`` if its phase is unknown."""
        k = np.asarray(keys, dtype=np.int64).reshape(-1)
        self._grow(int(k.max()) + 1 if len(k) else 0)
        r = self._residue[k]
        nxt = (step + 1) % self.period
        out: FloatArray = np.where(r < 0, 1.0 / self.period, np.where(r == nxt, 1.0, not_due))
        return out

    # --- by cow id -----------------------------------------------------------------------

    def _key(self, cow: str) -> int:
        k = self._ids.get(cow)
        if k is None:
            k = self._ids[cow] = len(self._ids)
        return k

    def update(self, step: int, perceptions: Mapping[str, Perception]) -> None:
        """Fold in the cows the team sees at perception ``step``."""
        self.observe(step, (c for p in perceptions.values() for c in p.cows))

    def observe(self, step: int, cows: Iterable[tuple[str, int, int]]) -> None:
        seen = list(cows)
        keys = [self._key(c) for c, _, _ in seen]
        self.observe_keys(step, keys, [(x, y) for _, x, y in seen])

    def known(self, cow: str) -> bool:
        k = self._ids.get(cow)
        return k is not None and k < len(self._residue) and bool(self._residue[k] >= 0)

    def due_next(self, cow: str, step: int) -> bool | None:
        """Does ``cow`` move between perceptions ``step`` and ``step + 1``? None: unknown."""
        if not self.known(cow):
            return None
        return bool(self._residue[self._ids[cow]] == (step + 1) % self.period)

    def due_weights(self, cows: Sequence[str], step: int, not_due: float = 0.0) -> FloatArray:
        """:meth:`due_key_weights` by cow id."""
        return self.due_key_weights([self._key(c) for c in cows], step, not_due)
