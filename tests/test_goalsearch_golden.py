"""The goal-search methods decide and learn exactly as the recorded golden trials say.

The trials (tests/data/goalsearch_golden.json, recorded by tests/goalsearch_trace.py from
the code before the speed work on [2]) hold every (agent, episode) step count of short
fixed-seed trials of every method, [2] at D_th 0.1 / 0.3 / 1.5 x K 0 / 10 / 50 and [2]'s
other options, and a SHA-256 of the final Q-tables; speed-ups must reproduce them bit
for bit.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from herdteam.experiments.goalsearch.methods import Method
from tests.goalsearch_trace import CASES, GOLDEN, Case, table_hash, trace


def _golden() -> dict[str, dict[str, Any]]:
    data = json.loads(GOLDEN.read_text())
    return {t["name"]: t for t in data["traces"]}


def test_every_case_has_a_golden_trial() -> None:
    golden = _golden()
    assert sorted(golden) == sorted(c.name for c in CASES)
    assert {c.method for c in CASES} == set(Method)
    for case in CASES:
        steps = golden[case.name]["steps"]
        assert len(steps) == 3 and all(len(s) == case.episodes for s in steps)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_same_steps_and_q_tables_as_the_golden_trial(case: Case) -> None:
    want = _golden()[case.name]
    got = trace(case)
    assert got["steps"] == want["steps"]
    assert got["q"] == want["q"]


def test_the_table_hash_sees_a_single_bit() -> None:
    q = [[[0.1, -2.5, 3.0, 0.0]]]
    before = table_hash(q)
    q[0][0][1] = -2.5000000000000004  # the next float after -2.5
    assert table_hash(q) != before
