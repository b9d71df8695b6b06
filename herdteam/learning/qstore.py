"""The team's Q-tables and own-visit counts, G games at once, with Eq. 5 built in.

Every agent keeps one (S, A) table per behaviour, ``Q[b, s, a]``, and counts ``M[b, s, a]``
of its *own* updates of each pair (the weights of Eq. 5). After the coordinator's merge
(Algorithm 1, every step) all agents hold the same merged table, so with transfer on (and
no gate) the store keeps **one** table per game, ``q`` (G, B, S, A), and the agents'
counts ``m`` (G, N, B, S, A). An agent's Q-learning step updates its copy of a cell; the
merge of that cell is then, exactly,

    Q(s, a) = (sum over updaters i of Q_i M_i + Q_old * sum over the others of M_j) / sum M

since every agent that did not update the cell still holds the merged value ``Q_old``.
Without transfer, or with the confidence gate (``transfer_gate``: an agent adopts a merged
value only while it visited the cell fewer than ``gate`` times, so the tables part), the
store keeps one table per agent, ``q`` (G, N, B, S, A).

The Q-learning step is the standard one-step rule,
``Q(s, a) <- Q(s, a) + alpha * (r + gamma * V(s') - Q(s, a))``, V(s') = max_a Q(s', a).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
CountArray = npt.NDArray[np.int32]


@dataclass(frozen=True, slots=True)
class Cells:
    """Cells of the store to update: one row per updating agent (its game, index in the
    game, behaviour, state, action), each agent at most once."""

    game: IntArray
    agent: IntArray
    behaviour: IntArray
    state: IntArray
    action: IntArray


class QStore:
    """Q-tables and counts of N agents in each of G games (see the module text)."""

    def __init__(
        self, games: int, agents: int, shape: tuple[int, int, int], shared: bool, gate: int = 0
    ) -> None:
        if shared and gate:
            raise ValueError("a gated merge keeps one table per agent (shared=False)")
        self.games, self.agents, self.shape = games, agents, shape
        self.shared = shared
        self.gate = gate
        q_shape = (games, *shape) if shared else (games, agents, *shape)
        self.q: FloatArray = np.zeros(q_shape, dtype=np.float64)
        self.m: CountArray = np.zeros((games, agents, *shape), dtype=np.int32)

    # --- reading ------------------------------------------------------------------------

    def rows(
        self, game: IntArray, agent: IntArray, behaviour: IntArray, state: IntArray
    ) -> FloatArray:
        """(n, A) the action values of each (game, agent, behaviour, state)."""
        if self.shared:
            out: FloatArray = self.q[game, behaviour, state]
        else:
            out = self.q[game, agent, behaviour, state]
        return out

    def values(
        self, game: IntArray, agent: IntArray, behaviour: IntArray, state: IntArray
    ) -> FloatArray:
        """V(s) of Eq. 2 for each row: the best action value."""
        out: FloatArray = self.rows(game, agent, behaviour, state).max(axis=1)
        return out

    def agent_tables(self, g: int) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """Game ``g``'s per-agent stacks (N, B, S, A) of Q and M (the file format's)."""
        q = self.q[g]
        if self.shared:
            q = np.broadcast_to(q, (self.agents, *self.shape))
        return np.array(q, dtype=np.float64), self.m[g].astype(np.int64)

    # --- writing ------------------------------------------------------------------------

    def load(self, g: int, q: FloatArray, m: npt.NDArray[np.int64], transfer: bool) -> None:
        """Game ``g`` starts from per-agent stacks (N, B, S, A); with transfer on, one full
        Eq. 5 over them first (cells nobody visited keep the first agent's value)."""
        self.m[g] = m
        if transfer:
            w = m.astype(np.float64)
            total = w.sum(axis=0)
            merged = np.where(
                total > 0, (q * w).sum(axis=0) / np.where(total > 0, total, 1.0), q[0]
            )
            if self.shared:
                self.q[g] = merged
            else:
                adopt = m < self.gate if self.gate else np.ones(m.shape, dtype=np.bool_)
                self.q[g] = np.where(adopt, merged[None], q)
        elif self.shared:
            self.q[g] = q[0]
        else:
            self.q[g] = q

    def learn(self, cells: Cells, target: FloatArray, alpha: float, transfer: bool) -> None:
        """One Q-learning step per row towards ``target`` (r + gamma V(s')), the counts,
        and with ``transfer`` the Eq. 5 merge of every cell touched."""
        if not len(cells.game):
            return
        _, s_n, a_n = self.shape
        cell = (cells.behaviour * s_n + cells.state) * a_n + cells.action
        counts = self.m.reshape(self.games, self.agents, -1)
        counts[cells.game, cells.agent, cell] += 1
        if self.shared:
            self._learn_shared(cells.game, cells.agent, cell, target, alpha)
            return
        table = self.q.reshape(self.games, self.agents, -1)
        old = table[cells.game, cells.agent, cell]
        table[cells.game, cells.agent, cell] = old + alpha * (target - old)
        if transfer:
            self._merge_gated(cells.game, cell)

    def _learn_shared(
        self, game: IntArray, agent: IntArray, cell: IntArray, target: FloatArray, alpha: float
    ) -> None:
        table = self.q.reshape(self.games, -1)
        counts = self.m.reshape(self.games, self.agents, -1)
        old = table[game, cell]
        new = old + alpha * (target - old)
        mine = counts[game, agent, cell].astype(np.float64)
        key = game * table.shape[1] + cell
        cells, slot = np.unique(key, return_inverse=True)
        slot = slot.reshape(-1)
        ug, uc = cells // table.shape[1], cells % table.shape[1]
        total = counts[ug, :, uc].sum(axis=1).astype(np.float64)  # every agent's count
        weighted = np.zeros(len(cells))
        np.add.at(weighted, slot, new * mine)
        theirs = total - np.bincount(slot, weights=mine, minlength=len(cells))
        table[ug, uc] = (weighted + table[ug, uc] * theirs) / total

    def _merge_gated(self, game: IntArray, cell: IntArray) -> None:
        """Eq. 5 over every agent's value of each touched cell; the agents that visited
        the cell fewer than ``gate`` times (all, without a gate) adopt it."""
        table = self.q.reshape(self.games, self.agents, -1)
        counts = self.m.reshape(self.games, self.agents, -1)
        size = table.shape[2]
        cells = np.unique(game * size + cell)
        ug, uc = cells // size, cells % size
        q = table[ug, :, uc]  # (U, N)
        m = counts[ug, :, uc].astype(np.float64)
        merged = (q * m).sum(axis=1) / m.sum(axis=1)
        adopt = counts[ug, :, uc] < self.gate if self.gate else np.ones(q.shape, np.bool_)
        table[ug, :, uc] = np.where(adopt, merged[:, None], q)
