"""The coordinator agent (Fig. 2) and its Algorithm 1 (the analyzer unit).

Units of Fig. 2, each a class or method here:

- receiving unit: :meth:`Coordinator.receive` takes every message off the bus and passes
  it to the analyzer;
- analyzer unit: :meth:`Coordinator.analyze` is Algorithm 1's GetMessage (coordinates ->
  choose the agent closest to the corral's middle; entrances -> broadcast; Q-table ->
  knowledge transfer unit, and once all agents reported, broadcast and reset Counter2);
- knowledge transfer unit: :class:`KnowledgeTransferUnit` holds the tables, hands them to
  the conflict manager and sends the merged tables to all agents;
- conflict manager unit: :class:`ConflictManager` is Eq. 5.

Eq. 5 incrementally. After a broadcast every agent holds the merged values (Algorithm 2
line 41), so an (s, a) cell no agent touched since is the same in all tables and Eq. 5
maps it to itself; only the touched cells can change. The conflict manager keeps a mirror
of every agent's Q and own counts M, writes the reported cells into it, and at broadcast
time evaluates Eq. 5 exactly on the touched cells (a gather over the N agents): identical
to the full merge, at a cost of O(N * touched) instead of O(N * 6 * S * 9) per step
(tests/test_learning_transfer.py checks it against ``merge_count_weighted`` step by step).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.learning.messages import (
    AnyMessage,
    Closer,
    Coordinate,
    Entrances,
    MergedQTable,
    MessageBus,
    QTableReport,
)
from herdteam.learning.transfer import merge_count_weighted

FloatArray = npt.NDArray[np.float64]
CountArray = npt.NDArray[np.int64]


class ConflictManager:
    """Eq. 5 per behaviour over the N agents' tables, evaluated where something changed.

    ``gate`` > 0 (``LearningConfig.transfer_gate``, not the paper): the merge is still
    Eq. 5 over the cells reported this round, but only the agents that visited a cell
    fewer than ``gate`` times adopt it; the mirrors follow what each agent does. (With
    the gate, a cell nobody reported is not merged again: after a gated adoption the
    tables differ, so Eq. 5 over all cells would not be a fixed point as it is without.)
    """

    def __init__(self, n_agents: int, shape: tuple[int, int, int], gate: int = 0) -> None:
        self.n_agents = n_agents
        self.gate = gate
        self.shape = shape
        self.q: FloatArray = np.zeros((n_agents, *shape), dtype=np.float64)
        self.m: CountArray = np.zeros((n_agents, *shape), dtype=np.int64)
        self.merged: FloatArray = np.zeros(shape, dtype=np.float64)
        # flat views of the same memory: a cell is one index, b * S * A + s * A + a
        self._qf = self.q.reshape(n_agents, -1)
        self._mf = self.m.reshape(n_agents, -1)
        self._merged_f = self.merged.reshape(-1)
        self._touched: list[int] = []

    def load(self, q: FloatArray, m: CountArray) -> MergedQTable:
        """Start from given per-agent tables: one full Eq. 5 over everything."""
        self.q[...] = q
        self.m[...] = m
        b, s, a = self.shape
        flat_q = self.q.reshape(self.n_agents, b * s, a)
        flat_m = self.m.reshape(self.n_agents, b * s, a)
        self.merged[...] = merge_count_weighted(flat_q, flat_m).reshape(self.shape)
        self._adopt(np.arange(self.merged.size, dtype=np.intp), self._merged_f)
        self._touched.clear()
        bi, si, ai = np.indices(self.shape).reshape(3, -1)
        return MergedQTable(bi, si, ai, self.merged.reshape(-1).copy(), gate=self.gate)

    def record(self, agent: int, report: QTableReport) -> None:
        """Algorithm 1 line 17: fold one agent's changed cells into the tables."""
        q, m = self._qf[agent], self._mf[agent]
        _, s, a = self.shape
        for c in report.cells:
            key = (c.behaviour * s + c.state) * a + c.action
            q[key] = c.q
            m[key] = c.m
            self._touched.append(key)

    def merge(self) -> MergedQTable:
        """Eq. 5 on every cell touched since the last merge; all mirrors adopt the result."""
        if not self._touched:
            e = np.zeros(0, dtype=np.intp)
            return MergedQTable(e, e, e, np.zeros(0), e, self.gate)
        flat = np.array(sorted(set(self._touched)), dtype=np.intp)
        self._touched.clear()
        q = self._qf[:, flat]
        m = self._mf[:, flat]
        total = m.sum(axis=0)
        keep = self._merged_f[flat]
        vals = np.where(total > 0, (q * m).sum(axis=0) / np.where(total > 0, total, 1), keep)
        self._merged_f[flat] = vals
        self._adopt(flat, vals)
        b, s, a = np.unravel_index(flat, self.shape)
        return MergedQTable(b, s, a, vals, flat, self.gate)

    def _adopt(self, flat: npt.NDArray[np.intp], vals: FloatArray) -> None:
        """The mirrors take the merged values as the agents do (Algorithm 2 line 41)."""
        if self.gate > 0:
            q = self._qf[:, flat]
            self._qf[:, flat] = np.where(self._mf[:, flat] < self.gate, vals[None, :], q)
        else:
            self._qf[:, flat] = vals[None, :]

    def full_merge(self) -> FloatArray:
        """Eq. 5 over the whole stacks via ``merge_count_weighted`` (reference, benchmark)."""
        b, s, a = self.shape
        flat = merge_count_weighted(
            self.q.reshape(self.n_agents, b * s, a), self.m.reshape(self.n_agents, b * s, a)
        )
        return flat.reshape(self.shape)


class KnowledgeTransferUnit:
    """Receives tables from the analyzer, has them merged, sends them to every agent."""

    def __init__(
        self, conflict_manager: ConflictManager, bus: MessageBus, agents: Sequence[str]
    ) -> None:
        self.conflict_manager = conflict_manager
        self.bus = bus
        self.agents = tuple(agents)
        self.merge_seconds = 0.0
        self.merges = 0

    def take(self, agent: int, report: QTableReport) -> None:
        self.conflict_manager.record(agent, report)

    def send_merged(self) -> None:
        t0 = time.perf_counter()
        merged = self.conflict_manager.merge()
        self.merge_seconds += time.perf_counter() - t0
        self.merges += 1
        if len(merged.values):
            for name in self.agents:
                self.bus.send(name, merged)


class Coordinator:
    """Algorithm 1. ``transfer=False`` drops Q-table messages (independent learners)."""

    def __init__(
        self,
        agents: Sequence[str],
        corral_middle: tuple[float, float],
        bus: MessageBus,
        transfer_unit: KnowledgeTransferUnit | None,
    ) -> None:
        self.agents = tuple(agents)
        self.index = {name: i for i, name in enumerate(self.agents)}
        self.middle = corral_middle
        self.bus = bus
        self.transfer_unit = transfer_unit
        # Algorithm 1 line 1.
        self.counter1 = 0
        self.counter2 = 0
        self.closer = self.agents[0]
        self.coordinates: dict[str, tuple[int, int]] = {}
        self.entrances: Entrances | None = None

    # Receiving unit.
    def receive(self, message: AnyMessage) -> None:
        self.analyze(message)

    # Analyzer unit: Algorithm 1 lines 2-23.
    def analyze(self, message: AnyMessage) -> None:
        if isinstance(message, Coordinate):  # line 3
            self.counter1 += 1  # line 4
            self.coordinates[message.sender] = (message.x, message.y)
            current = self.coordinates.get(self.closer)
            if current is None or self.is_closer((message.x, message.y), current):  # line 5
                self.closer = message.sender  # line 6
            if self.counter1 == len(self.agents):  # line 8
                self.bus.send(self.closer, Closer(self.closer))  # line 9
        elif isinstance(message, Entrances):  # line 12
            self.entrances = message
            for name in self.agents:  # line 13
                self.bus.send(name, message)
        elif isinstance(message, QTableReport):  # line 15
            self.counter2 += 1  # line 16
            if self.transfer_unit is not None:
                self.transfer_unit.take(self.index[message.sender], message)  # line 17
            if self.counter2 == len(self.agents):  # line 18
                if self.transfer_unit is not None:
                    self.transfer_unit.send_merged()  # line 19
                self.counter2 = 0  # line 20

    def is_closer(self, point1: tuple[float, float], point2: tuple[float, float]) -> bool:
        """Algorithm 1 lines 24-31 (Euclidean distance to the corral's middle)."""
        distance1 = numerics.dist(point1, self.middle)  # line 25
        distance2 = numerics.dist(point2, self.middle)  # line 26
        return distance1 < distance2  # lines 27-30
