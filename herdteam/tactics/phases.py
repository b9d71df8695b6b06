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
    """The phase of every cow the team has seen move (one tracker per team and simulation)."""

    def __init__(self, period: int = 3) -> None:
        if period < 1:
            raise ValueError(f"a cow period must be positive, got {period}")
        self.period = period
        self._last: dict[str, tuple[int, int, int]] = {}  # id -> (step, x, y) last seen
        self._residue: dict[str, int] = {}  # id -> perception step % period after a move

    def update(self, step: int, perceptions: Mapping[str, Perception]) -> None:
        """Fold in the cows the team sees at perception ``step``."""
        self.observe(step, (c for p in perceptions.values() for c in p.cows))

    def observe(self, step: int, cows: Iterable[tuple[str, int, int]]) -> None:
        last, residue, r = self._last, self._residue, step % self.period
        for cid, x, y in cows:
            prev = last.get(cid)
            if prev is not None and prev[0] == step - 1 and (prev[1] != x or prev[2] != y):
                residue[cid] = r
            last[cid] = (step, x, y)

    def known(self, cow: str) -> bool:
        return cow in self._residue

    def due_next(self, cow: str, step: int) -> bool | None:
        """Does ``cow`` move between perceptions ``step`` and ``step + 1``? None: unknown."""
        r = self._residue.get(cow)
        if r is None:
            return None
        return r == (step + 1) % self.period

    def due_weights(self, cows: Sequence[str], step: int, not_due: float = 0.0) -> FloatArray:
        """Per cow: 1 if it moves in the coming step, ``not_due`` if it does not, and the
        prior ``1 / period`` if its phase is unknown."""
        prior = 1.0 / self.period
        nxt = (step + 1) % self.period
        get = self._residue.get
        out = [prior if (r := get(c)) is None else (1.0 if r == nxt else not_due) for c in cows]
        return np.asarray(out, dtype=np.float64)
