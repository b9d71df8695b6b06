"""Eq. 5 (conflict manager) and Algorithm 1 (analyzer unit)."""

from __future__ import annotations

import numpy as np
import pytest

from herdteam.learning.coordinator import ConflictManager, Coordinator, KnowledgeTransferUnit
from herdteam.learning.messages import (
    Closer,
    Coordinate,
    Entrances,
    MergedQTable,
    MessageBus,
    QTableReport,
)
from herdteam.learning.qlearning import CellUpdate, QTables
from herdteam.learning.transfer import merge_count_weighted


def test_eq5_by_hand_with_unvisited_pairs_and_one_dominant_agent() -> None:
    cm = ConflictManager(3, (1, 2, 2))
    # Agent 0 visited (0,0) three times (Q=1), agent 1 once (Q=5); agent 2 owns (1,1) alone.
    cm.record(0, QTableReport("a0", (CellUpdate(0, 0, 0, 1.0, 3),)))
    cm.record(1, QTableReport("a1", (CellUpdate(0, 0, 0, 5.0, 1),)))
    cm.record(2, QTableReport("a2", (CellUpdate(0, 1, 1, -2.0, 7),)))
    merged = cm.merge()
    got = dict(
        zip(
            zip(merged.states.tolist(), merged.actions.tolist(), strict=True),
            merged.values.tolist(),
            strict=True,
        )
    )
    assert got[(0, 0)] == pytest.approx((1 * 3 + 5 * 1) / 4)  # 2.0
    assert got[(1, 1)] == pytest.approx(-2.0)  # one agent has all the counts
    assert cm.merged[0, 0, 1] == 0.0 and cm.merged[0, 1, 0] == 0.0  # nobody visited
    # Every mirror adopted the merged values (Algorithm 2 line 41).
    assert (cm.q[:, 0, 0, 0] == 2.0).all()


def test_merge_count_weighted_keeps_unvisited_values() -> None:
    q = np.array([[[3.0, 1.0]], [[9.0, 7.0]]])
    m = np.array([[[0, 2]], [[0, 2]]])
    out = merge_count_weighted(q, m)
    assert out.tolist() == [[3.0, 4.0]]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_incremental_merge_equals_full_eq5_every_step(seed: int) -> None:
    """Random updates for 6 agents x 6 behaviours; each round the incremental result must
    equal ``merge_count_weighted`` over the agents' complete tables."""
    rng = np.random.default_rng(seed)
    n, shape = 6, (6, 40, 9)
    agents = [QTables(*shape) for _ in range(n)]
    cm = ConflictManager(n, shape)
    for _ in range(300):
        for i, t in enumerate(agents):
            cells = []
            for _ in range(int(rng.integers(0, 3))):
                b, s, a = (int(rng.integers(k)) for k in shape)
                c = t.update(
                    b, s, a, float(rng.normal()), t.value(b, int(rng.integers(40))), 0.3, 0.9
                )
                cells.append(c)
            cm.record(i, QTableReport(f"a{i}", tuple(cells)))
        qs = np.stack([t.q for t in agents]).reshape(n, -1, 9)
        ms = np.stack([t.m for t in agents]).reshape(n, -1, 9)
        full = merge_count_weighted(qs, ms).reshape(shape)
        merged = cm.merge()
        np.testing.assert_allclose(cm.merged, full, rtol=0, atol=1e-12)
        for t in agents:
            t.assign(merged.behaviours, merged.states, merged.actions, merged.values)
            np.testing.assert_allclose(t.q, full, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cm.full_merge(), cm.merged, atol=1e-12)


def _coordinator(n: int = 3) -> tuple[Coordinator, MessageBus, list[list[object]]]:
    bus = MessageBus()
    names = [f"a{i}" for i in range(n)]
    ktu = KnowledgeTransferUnit(ConflictManager(n, (6, 4, 9)), bus, names)
    coord = Coordinator(names, (10.0, 10.0), bus, ktu)
    return coord, bus, [[] for _ in names]


def test_algorithm1_chooses_the_agent_closest_to_the_corral_middle() -> None:
    coord, bus, inbox = _coordinator()
    handlers = {"coordinator": coord.receive}
    handlers.update({f"a{i}": inbox[i].append for i in range(3)})
    bus.send("coordinator", Coordinate("a0", 30, 30))
    bus.send("coordinator", Coordinate("a1", 12, 9))
    bus.send("coordinator", Coordinate("a2", 0, 0))
    bus.deliver(handlers)
    assert coord.counter1 == 3 and coord.closer == "a1"
    assert inbox[1] == [Closer("a1")] and inbox[0] == [] and inbox[2] == []
    bus.send("coordinator", Entrances("a1", ()))
    bus.deliver(handlers)
    assert all(isinstance(box[-1], Entrances) for box in inbox)


def test_algorithm1_broadcasts_merged_tables_when_all_reported() -> None:
    coord, bus, inbox = _coordinator()
    handlers = {"coordinator": coord.receive}
    handlers.update({f"a{i}": inbox[i].append for i in range(3)})
    bus.send("coordinator", QTableReport("a0", (CellUpdate(1, 2, 3, 4.0, 2),)))
    bus.send("coordinator", QTableReport("a1"))
    bus.deliver(handlers)
    assert coord.counter2 == 2 and all(not box for box in inbox)
    bus.send("coordinator", QTableReport("a2", (CellUpdate(1, 2, 3, 1.0, 2),)))
    bus.deliver(handlers)
    assert coord.counter2 == 0  # line 20
    for box in inbox:
        (msg,) = box
        assert isinstance(msg, MergedQTable) and msg.values.tolist() == [2.5]


# --- confidence-gated sharing (LearningConfig.transfer_gate; not the paper) ---------------


@pytest.mark.parametrize("seed", [0, 1])
def test_gated_merge_novices_adopt_eq5_experts_keep_their_own(seed: int) -> None:
    """Reference: each round Eq. 5 over the agents' real tables on the cells reported
    that round (Algorithm 1 merges what it was sent); an agent takes it where its own
    count is below the gate. The mirrored merge and the agents' own adoption
    (QTables.assign with the message's gate) must give exactly that."""
    rng = np.random.default_rng(seed)
    n, shape, gate = 4, (2, 5, 3), 3  # few cells: counts pass the gate within the test
    agents = [QTables(*shape) for _ in range(n)]
    cm = ConflictManager(n, shape, gate)
    kept = adopted = 0
    for _ in range(200):
        touched = np.zeros(shape, dtype=bool)
        for i, t in enumerate(agents):
            cells = []
            for _ in range(int(rng.integers(1, 3))):
                b, s, a = (int(rng.integers(k)) for k in shape)
                cells.append(t.update(b, s, a, float(rng.normal()), 0.0, 0.3, 0.9))
                touched[b, s, a] = True
            cm.record(i, QTableReport(f"a{i}", tuple(cells)))
        qs = np.stack([t.q for t in agents])
        ms = np.stack([t.m for t in agents])
        full = merge_count_weighted(qs.reshape(n, -1, 3), ms.reshape(n, -1, 3)).reshape(shape)
        expected = np.where(touched[None] & (ms < gate), full[None], qs)
        merged = cm.merge()
        assert merged.gate == gate
        for t in agents:
            t.assign(merged.behaviours, merged.states, merged.actions, merged.values, gate=gate)
        got = np.stack([t.q for t in agents])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cm.q, got, rtol=0, atol=1e-12)  # the mirrors follow
        kept += int((touched[None] & (ms >= gate) & (qs != full[None])).sum())
        adopted += int((touched[None] & (ms < gate) & (qs != full[None])).sum())
    assert kept > 0 and adopted > 0  # both sides of the gate were exercised


def test_gate_off_is_plain_eq5() -> None:
    """gate 0 (the default) adopts everywhere, as Eq. 5 does; a gate of 1 keeps every
    value an agent has visited itself."""
    for gate, expect_own in ((0, False), (1, True)):
        cm = ConflictManager(2, (1, 1, 2), gate)
        cm.record(0, QTableReport("a0", (CellUpdate(0, 0, 0, 4.0, 1),)))
        cm.record(1, QTableReport("a1", (CellUpdate(0, 0, 0, 2.0, 3),)))
        merged = cm.merge()
        t = QTables(1, 1, 2)
        t.q[0, 0, 0], t.m[0, 0, 0] = 4.0, 1
        t.assign(merged.behaviours, merged.states, merged.actions, merged.values, gate=merged.gate)
        assert merged.values.tolist() == [pytest.approx(2.5)]
        assert t.q[0, 0, 0] == (4.0 if expect_own else pytest.approx(2.5))
        assert cm.q[0, 0, 0, 0] == t.q[0, 0, 0]
