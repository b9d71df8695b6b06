"""The learning team decides and learns exactly as the recorded golden traces say.

The traces (tests/data/policy_golden.json, recorded by tests/policy_trace.py from the code
before the speed work) hold every action of fixed-seed games and SHA-256 hashes of every
Q-value and visit count every 250 steps; speed-ups must reproduce them bit for bit.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from herdteam.drivers.inprocess import play_inprocess
from herdteam.experiments.herding import scenario_config
from herdteam.learning.config import LearningConfig
from herdteam.learning.team import LearningTeamPolicy
from tests.policy_trace import CASES, GOLDEN, Case, steps_of, table_hash, trace


def _golden() -> dict[str, dict[str, Any]]:
    data = json.loads(GOLDEN.read_text())
    return {t["name"]: t for t in data["traces"]}


def test_every_case_has_a_golden_trace() -> None:
    golden = _golden()
    assert sorted(golden) == sorted(c.name for c in CASES)
    for case in CASES:
        assert len(steps_of(golden[case.name])) == case.steps


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_same_actions_and_q_tables_as_the_golden_trace(case: Case) -> None:
    want = _golden()[case.name]
    got = trace(case)
    assert got["agents"] == want["agents"]
    got_steps, want_steps = steps_of(got), steps_of(want)
    for step, (g, w) in enumerate(zip(got_steps, want_steps, strict=True), start=1):
        assert g == w, f"{case.name}: step {step}: actions {g} (golden {w})"
    for g, w in zip(got["checkpoints"], want["checkpoints"], strict=True):
        assert g == w, f"{case.name}: at step {w['step']}: {g} differs from golden {w}"
    assert got["herded"] == want["herded"]


def test_the_table_hash_sees_a_single_bit() -> None:
    config = scenario_config(1, 0, 30)
    policy = LearningTeamPolicy(LearningConfig(), config.weights)
    play_inprocess(config, [policy], seeds=[0])
    before = table_hash(policy)
    assert policy.team is not None
    q = policy.team.q.q  # the team's one table (Eq. 5 sharing)
    q.view("u8")[0, 1, 5, 2] ^= 1  # the lowest mantissa bit of one value
    assert table_hash(policy) != before
