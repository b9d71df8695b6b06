"""Golden traces of the learning team: every action and hashes of every Q-table bit.

A trace plays one fixed-seed game in process and records each step's actions (one digit,
the index into ``ALL_DIRECTIONS``, per agent in account order), the scores every
``CHECKPOINT`` steps, and a SHA-256 of every agent's Q-values and visit counts (and the
coordinator's merged table) and of the world's state after every step so far (agents,
cows, scores: what a world log records) at the same checkpoints.
``tests/test_policy_golden.py`` replays ``tests/data/policy_golden.json``, so a faster
policy must make exactly the same decisions and learn exactly the same values. When what
the team *decides* is meant to change (new tactics, a changed bundled world), re-record
from the tree that makes the new decisions with::

    .venv/bin/python -m tests.policy_trace --write

(re-recorded once after the machine-independent arithmetic of issue 20,
docs/determinism.md, and once more when the team became arrays, issue 21: its new
decisions were first held to the old code's statistically, docs/results.md).
"""

from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fake_massim.configs import bundled_path
from fake_massim.tomlconfig import load_config
from fake_massim.worldlog import snapshot_of
from herdteam.drivers.inprocess import play_inprocess
from herdteam.experiments.herding import VARIANTS, scenario_config
from herdteam.learning.config import LearningConfig
from herdteam.learning.shipped import contest_config
from herdteam.learning.team import LearningTeamPolicy
from herdteam.policies import make_policy
from herdteam.policy import TeamPolicy
from herdteam.protocol.messages import ALL_DIRECTIONS

GOLDEN = Path(__file__).parent / "data" / "policy_golden.json"
CHECKPOINT = 250
LINE = 50  # steps per line of the stored action string
_DIGIT = {d: str(i) for i, d in enumerate(ALL_DIRECTIONS)}


@dataclass(frozen=True)
class Case:
    """One game: a scenario (1-3) or a bundled config name, and the learning options."""

    name: str
    world: int | str
    seed: int
    steps: int
    options: dict[str, Any] = field(default_factory=dict)
    opponent: bool = False  # a rule-based team on the other corral
    contest: bool = False  # the policy ``learning`` (contest mode, shipped tables)
    rival: str = "baseline"  # which one (a registered policy name)


CASES = (
    # The experiments' paper variant (team credit, no shaping, gamma 0.9), Table 3 style.
    Case("paper-s2", 2, 0, 1500, {**VARIANTS["paper"], "total_cows": 400}),
    # The package defaults, as bench_policy.py and `herdteam match` build them.
    Case("default-s2", 2, 0, 1500),
    # Independent learners, uniform exploration, state space 1 (Fig. 14's "no heuristics").
    Case(
        "paper-s1-ss1-notransfer-noheur",
        1,
        1,
        1000,
        {**VARIANTS["paper"], "d": 10, "a": 5, "transfer": False, "heuristics": False},
    ),
    # Table 3's scenario 3 with state space 1 and transfer, as the runner builds it.
    Case("paper-s3-ss1", 3, 3, 1000, {**VARIANTS["paper"], "d": 10, "a": 5, "total_cows": 400}),
    # HAQL's greedy_with on the obstacle-rich scenario 3.
    Case("default-s3-haql", 3, 2, 1000, {"haql": 0.5}),
    # Two teams on the 2008 map: enemies in view.
    Case("default-map2008-vs-baseline", "map2008", 3, 700, opponent=True),
    # The contest team `learning` (contest mode, shipped tables) on the 2008 map, and from
    # empty tables with its learning schedule.
    Case("contest-map2008-vs-baseline", "map2008", 4, 700, opponent=True, contest=True),
    Case(
        "contest-fresh-map2008-vs-baseline",
        "map2008",
        5,
        700,
        {"fresh": True},
        opponent=True,
        contest=True,
    ),
    # The contest team against each rule-based opponent of docs/opponents.md (their
    # decisions are in the world's hash).
    *(
        Case(f"contest-map2008-vs-{rival}", "map2008", 6 + i, 400, {}, True, True, rival)
        for i, rival in enumerate(("formation", "strombom", "brainbug", "raider"))
    ),
)


def _digest(arrays: list[Any]) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(a.tobytes())
    return h.hexdigest()


def table_hash(policy: LearningTeamPolicy) -> str:
    """SHA-256 of every agent's Q and M, in agent order."""
    q, m = policy.tables()
    return _digest([q, m])


def trace(case: Case) -> dict[str, Any]:
    """Play ``case`` and return its trace (JSON-ready)."""
    if isinstance(case.world, int):
        config = scenario_config(case.world, case.seed, case.steps)
    else:
        from dataclasses import replace

        config = replace(load_config(bundled_path(case.world)), steps=case.steps, seed=case.seed)
    if case.contest:
        policy = LearningTeamPolicy(contest_config(dict(case.options)))
    else:
        policy = LearningTeamPolicy(LearningConfig.from_mapping(case.options), config.weights)
    policies: list[TeamPolicy] = [policy]
    if case.opponent:
        policies.append(make_policy(case.rival))
    checkpoints: list[dict[str, Any]] = []
    world_hash = hashlib.sha256()

    def on_step(step: int, world: Any) -> None:
        world_hash.update(repr(snapshot_of(world)).encode())
        if (step + 1) % CHECKPOINT == 0 or step + 1 == case.steps:
            checkpoints.append(
                {
                    "step": step + 1,
                    "scores": list(world.scores),
                    "tables": table_hash(policy),
                    "world": world_hash.hexdigest(),
                }
            )

    seeds = [case.seed] * len(policies)
    result = play_inprocess(config, policies, seeds=seeds, keep_actions=True, on_step=on_step)
    names = list(policy.agent_names)
    actions = [
        "".join(_DIGIT[step[n]] if n in step else "-" for n in names) for step in result.actions
    ]
    return {
        "name": case.name,
        "agents": names,
        "actions": [" ".join(actions[i : i + LINE]) for i in range(0, len(actions), LINE)],
        "checkpoints": checkpoints,
        "herded": _digest([result.herded]),
    }


def steps_of(trace: dict[str, Any]) -> list[str]:
    """A trace's actions, one string per step (a digit per agent)."""
    return [s for line in trace["actions"] for s in line.split()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"write {GOLDEN}")
    args = ap.parse_args()
    traces = [trace(c) for c in CASES]
    for t in traces:
        last = t["checkpoints"][-1]
        print(f"{t['name']}: {len(steps_of(t))} steps, scores {last['scores']}")
    if args.write:
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(json.dumps({"traces": traces}, indent=0) + "\n")
        print(f"wrote {GOLDEN}")


if __name__ == "__main__":
    main()
