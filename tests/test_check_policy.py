"""herdteam.testing.check_policy: every shipped policy passes; each way of breaking the
contract is caught, with one line saying where."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from herdteam.cli import main
from herdteam.errors import HerdteamError
from herdteam.policies import POLICIES, make_policy
from herdteam.policy import RandomPolicy, TeamPolicy
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction, Perception, SimStart
from herdteam.teamview import TeamView
from herdteam.testing import PolicyCheckError, check_policy
from tests.massim_client import small_config

STEPS = 40
AGENTS = 6  # the 2008 map's teams


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_every_shipped_policy_passes(name: str) -> None:
    result = check_policy(name, steps=STEPS)
    assert result.policy == name and result.steps == STEPS and result.simulations == 2
    # two seeded games of two simulations, then the slow one; one action per agent a step
    assert result.actions == (2 * 2 + 1) * STEPS * AGENTS
    slow = len(range(6, STEPS, 7))  # every 7th decision is slow ...
    assert result.slow_steps == slow
    assert result.fallbacks == 2 * slow * AGENTS  # ... and the core is busy the step after


class Skipper(RandomPolicy):
    """A conforming policy that only skips (and counts its calls)."""

    name = "skipper"

    def __init__(self) -> None:
        super().__init__()
        self.starts = 0

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self.starts += 1
        super().start(sim, agents, rng)

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Any]:
        return dict.fromkeys(perceptions, Direction.SKIP)


def test_a_class_a_function_and_an_object_pass() -> None:
    assert check_policy(Skipper, steps=12).policy == "skipper"
    assert check_policy(lambda: Skipper(), steps=12).actions > 0
    obj = Skipper()
    check_policy(obj, steps=12)
    assert obj.starts == 0  # the object is copied before it plays, never played itself
    small = small_config(steps=30, team_size=3, seed=4)  # any two-team world
    assert check_policy("baseline", config=small, steps=30).actions == 5 * 30 * 3


class Strings(Skipper):
    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Any]:
        return dict.fromkeys(perceptions, "north")


class Forgets(Skipper):
    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Any]:
        return {a: Direction.EAST for a in list(perceptions)[1:]}


class Meddles(Skipper):
    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Any]:
        return {**super().act(view, perceptions), "botagent1": Direction.WEST}


class Unseeded(Skipper):
    """Draws from fresh entropy instead of the generator start() hands it."""

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Any]:
        # Nine choices for each agent: two runs agree on a step by chance once in 9^6.
        rng = np.random.default_rng()
        return {a: ALL_DIRECTIONS[int(rng.integers(9))] for a in perceptions}


class Crashes(Skipper):
    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Any]:
        if next(iter(perceptions.values())).step == 3:
            raise KeyError("cow 17")
        return super().act(view, perceptions)


class OnlyOnce(Skipper):
    """Cannot play a second simulation with the same object."""

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        if self.starts:
            raise RuntimeError("already started")
        super().start(sim, agents, rng)


class Consecutive(Skipper):
    """Assumes it is asked every step: breaks when a slow decision makes it miss one."""

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        super().start(sim, agents, rng)
        self.last = -1

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Any]:
        step = next(iter(perceptions.values())).step
        assert step == self.last + 1, f"asked for step {step} after {self.last}"
        self.last = step
        return super().act(view, perceptions)


class Chatty(Skipper):
    def end(self, score: int | None) -> Any:
        return score


class NotOne:
    name = "notone"


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        (Strings, "simulation 1, act 0: participant1: 'north' is not a Direction"),
        (Forgets, "simulation 1, act 0: no action for participant1"),
        (Meddles, "an action for 'botagent1', which is not one of the team's"),
        (Unseeded, "the same seed gave other actions: simulation 1, step 0, participant"),
        (Crashes, "simulation 1, act 3: act raised KeyError: 'cow 17'"),
        (OnlyOnce, "simulation 2, act 0: start raised RuntimeError: already started"),
        (Consecutive, "act raised AssertionError: asked for step 8 after 6"),
        (Chatty, "end returned a value; it returns None"),
        (NotOne, "made a NotOne, which is not a TeamPolicy"),
        (42, "is not a policy, a policy class or a policy name"),
    ],
)
def test_broken_policies_fail_with_one_line(policy: Any, message: str) -> None:
    with pytest.raises(PolicyCheckError) as info:
        check_policy(policy, steps=12)
    assert message in str(info.value), str(info.value)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, HerdteamError | AssertionError)


def test_a_policy_that_is_only_slow_on_the_clock_still_passes() -> None:
    """The slowness is the manual clock's: a policy's real speed does not matter here."""
    policy: TeamPolicy = make_policy("random")
    # decisions 6 and 13 are slow; the core is busy in step 7 (step 13 was the last)
    assert check_policy(policy, steps=14).fallbacks == 3 * AGENTS


def test_the_command_prints_the_check_or_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check-policy", "random", "--steps", "14"]) == 0
    assert capsys.readouterr().out.startswith("policy random passed: 2 simulation(s) x 14")
    assert main(["check-policy", "tests.test_check_policy:Strings", "--steps", "14"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a Direction" in err
    assert main(["check-policy", "random", "--steps", "3"]) == 1
    assert "the check needs slow_every >= 2 and at least slow_every + 1 steps" in (
        capsys.readouterr().err
    )
