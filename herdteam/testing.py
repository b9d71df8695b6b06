"""A conformance check for policies, as PettingZoo's ``parallel_api_test`` is for envs.

:func:`check_policy` plays short seeded games in process (the one in-process driver and
team core, against the random policy) and checks what the runtime relies on:

- every agent gets a legal action each step: ``act`` returns a mapping with a
  :class:`~herdteam.protocol.messages.Direction` for every agent it was given, and none
  for an agent that is not the team's;
- the same seed gives the same actions (two fresh policies, the same games);
- ``start`` and ``end`` are called as documented (:class:`~herdteam.policy.TeamPolicy`):
  ``start(sim, agents, rng)`` before the simulation's first ``act``, with the team's
  accounts in order and a ``numpy.random.Generator``; ``end(score)`` once after its last
  ``act``, with the team's final score; several simulations with one policy object;
- a slow policy is answered in time: on a manual clock on which some of its decisions
  take one and a half steps, the team core's budget sends every agent a fallback before
  the request's deadline, and again in the next step while the policy is still busy; its
  late result is dropped, and the policy plays on having missed a step.

A failure raises :class:`PolicyCheckError` with one line saying what and where::

    from herdteam.testing import check_policy
    print(check_policy("mypackage.module:MyPolicy"))
"""

from __future__ import annotations

import contextlib
import copy
import logging
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fake_massim.config import WorldConfig
from herdteam.drivers.inprocess import InProcessGame
from herdteam.errors import ConfigError, HerdteamError
from herdteam.policies import policy_spec
from herdteam.policy import RandomPolicy, TeamPolicy
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.teamview import TeamView

PolicyLike = TeamPolicy | Callable[[], TeamPolicy] | str
DEFAULT_CONFIG = "map2008"


class PolicyCheckError(HerdteamError, AssertionError):
    """A policy that does not do what the runtime relies on (the message says what)."""


@dataclass(frozen=True, slots=True)
class PolicyCheck:
    """What :func:`check_policy` played and saw (the policy passed)."""

    policy: str
    simulations: int  # per game, with one policy object
    steps: int  # per simulation
    actions: int  # actions checked (both seeded games and the slow one)
    slow_steps: int  # steps on which the slow policy overran its budget (and the next)
    fallbacks: int  # fallbacks sent on them, every one in time

    def __str__(self) -> str:
        return (
            f"policy {self.policy} passed: {self.simulations} simulation(s) x {self.steps} "
            f"steps twice with one seed (same actions), {self.actions} legal actions, "
            f"{self.slow_steps} slow decisions answered with {self.fallbacks} fallbacks in time"
        )


Trace = list[list[dict[str, str]]]  # per simulation, per act, agent -> direction


class _Observed:
    """The checked policy, unchanged, with every call checked and recorded."""

    def __init__(self, inner: TeamPolicy, label: str) -> None:
        self.inner = inner
        self.name = inner.name
        self.label = label
        self.agents: list[str] = []
        self.trace: Trace = []
        self.started = False
        self.ends: list[int | None] = []

    def fail(self, what: str) -> PolicyCheckError:
        sim = len(self.trace)
        act = len(self.trace[-1]) if self.trace else 0
        return PolicyCheckError(f"policy {self.label}: simulation {sim}, act {act}: {what}")

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        if self.started:
            raise self.fail("start came twice without an end (a driver's bug)")
        if not isinstance(rng, np.random.Generator) or not isinstance(sim, SimStart):
            raise self.fail("start was not given a SimStart and a Generator (a driver's bug)")
        self.agents = list(agents)
        self.started = True
        self.trace.append([])
        if _call(self, "start", sim, list(agents), rng) is not None:
            raise self.fail("start returned a value; it returns None")

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        if not self.started:
            raise self.fail("act came before start (a driver's bug)")
        actions = _call(self, "act", view, perceptions)
        problem = action_problem(actions, self.agents)
        if problem is not None:
            raise self.fail(problem)
        missing = [a for a in perceptions if a not in actions]
        if missing:
            raise self.fail(f"no action for {', '.join(missing)}")
        self.trace[-1].append({a: d.value for a, d in actions.items()})
        return dict(actions)

    def end(self, score: int | None) -> None:
        if not self.started:
            raise self.fail("end came without a start (a driver's bug)")
        self.started = False
        self.ends.append(score)
        if _call(self, "end", score) is not None:
            raise self.fail("end returned a value; it returns None")


def action_problem(actions: object, agents: Collection[str]) -> str | None:
    """What is wrong with what a policy's ``act`` returned, None if nothing: the runtime
    needs a mapping from the team's agents (some or all) to Directions. Also the league's
    check (:class:`herdteam.experiments.tournament.play.Witness`)."""
    if not isinstance(actions, Mapping):
        return f"act returned a {type(actions).__name__}, not a mapping"
    for agent, action in actions.items():
        if agent not in agents:
            return f"an action for {agent!r}, which is not one of the team's"
        if not isinstance(action, Direction):
            return f"{agent}: {action!r} is not a Direction"
    return None


def raised(method: str, exc: BaseException) -> str:
    """A policy method's exception in one line."""
    text = " ".join(str(exc).split())
    return f"{method} raised {type(exc).__name__}: {text}"


def _call(observed: _Observed, method: str, *args: Any) -> Any:
    try:
        return getattr(observed.inner, method)(*args)
    except PolicyCheckError:
        raise
    except Exception as exc:
        raise observed.fail(raised(method, exc)) from exc


def _maker(policy: PolicyLike) -> Callable[[], TeamPolicy]:
    """A maker of fresh policies (each seeded game needs one that has not played yet)."""
    if isinstance(policy, str):
        return policy_spec(policy).build
    if isinstance(policy, TeamPolicy) and not isinstance(policy, type):
        try:
            pristine = copy.deepcopy(policy)
        except Exception as exc:
            raise PolicyCheckError(
                f"policy {policy.name}: cannot be copied for a second game ({exc}); "
                "pass its class or a function that makes one"
            ) from None
        return lambda: copy.deepcopy(pristine)
    if callable(policy):

        def make() -> TeamPolicy:
            made = policy()
            if not isinstance(made, TeamPolicy):
                raise PolicyCheckError(
                    f"{policy!r} made a {type(made).__name__}, which is not a TeamPolicy "
                    "(name, start, act, end)"
                )
            return made

        return make
    raise PolicyCheckError(f"{policy!r} is not a policy, a policy class or a policy name")


def _world(config: WorldConfig | str | Path, steps: int, seed: int) -> WorldConfig:
    if not isinstance(config, WorldConfig):
        from fake_massim.configs import load_any_config

        config = load_any_config(config)
    if len(config.teams) != 2:
        raise PolicyCheckError(f"the check needs a world with two teams, not {len(config.teams)}")
    return config.with_changes(steps=min(steps, config.steps), seed=seed, simulations=1)


def _play(
    observed: _Observed,
    config: WorldConfig,
    *,
    side: int,
    simulations: int,
    seed: int,
    slow: Callable[[int], float] | None = None,
    fallback_steps: frozenset[int] = frozenset(),
) -> tuple[int, int]:
    """Play ``simulations`` games with one policy object; (actions, fallbacks)."""
    actions = fallbacks = 0
    for k in range(simulations):
        policies: list[TeamPolicy] = [RandomPolicy(), RandomPolicy()]
        policies[side] = observed
        seeds = [seed + 1, seed + 1]
        seeds[side] = seed
        think = {side: slow} if slow is not None else None
        game = InProcessGame(config, policies, seeds=seeds, simulation=k, think_time=think)
        team = [a.username for a in game.world.agents if a.team == side]
        while not game.finished:
            step = game.world.step_index
            game.step()
            sends = game.sends(side)
            if sorted(s.send.agent for s in sends) != sorted(team):
                raise observed.fail(f"step {step}: not every agent got exactly one action")
            actions += len(sends)
            late = [s for s in sends if s.at > s.deadline]
            if late:
                raise observed.fail(f"step {step}: {late[0].send.agent}'s action was late")
            given = sum(s.send.fallback for s in sends)
            if step in fallback_steps and given != len(team):
                raise observed.fail(f"step {step}: the slow policy's agents got no fallback")
            if step not in fallback_steps and given:
                raise observed.fail(f"step {step}: {given} fallbacks though the policy was on time")
            fallbacks += given
        scores = game.finish()
        if len(observed.trace) != k + 1 or observed.started:
            raise observed.fail("start and end did not frame the simulation (a driver's bug)")
        if observed.ends[-1] != scores[side]:
            raise observed.fail(f"end got {observed.ends[-1]}, the team scored {scores[side]}")
        # one act per step, but none while the slow policy is still busy with the last
        busy = len([s for s in fallback_steps if s > 0 and s - 1 in fallback_steps])
        if len(observed.trace[-1]) != config.steps - busy:
            raise observed.fail(
                f"act came {len(observed.trace[-1])} times in {config.steps} steps, "
                f"{busy} of them busy"
            )
    return actions, fallbacks


def _first_difference(a: Trace, b: Trace) -> str | None:
    for s, (one, two) in enumerate(zip(a, b, strict=True)):
        for k, (x, y) in enumerate(zip(one, two, strict=True)):
            if x != y:
                agent = next(n for n in x if x[n] != y.get(n))
                return f"simulation {s + 1}, step {k}, {agent}: {x[agent]} then {y.get(agent)}"
    return None


def check_policy(
    policy: PolicyLike,
    *,
    config: WorldConfig | str | Path = DEFAULT_CONFIG,
    steps: int = 40,
    seed: int = 0,
    simulations: int = 2,
    slow_every: int = 7,
) -> PolicyCheck:
    """Check ``policy`` (a name, import path or policy file; a class or function making
    one; or a policy object, copied before it plays) on ``config``'s map; raise
    :class:`PolicyCheckError` at the first problem, return what was checked otherwise."""
    make = _maker(policy)
    world = _world(config, steps, seed)
    if slow_every < 2 or world.steps < slow_every + 1:
        raise ConfigError(
            f"steps {world.steps}: the check needs slow_every >= 2 and at least slow_every + 1 "
            f"steps (a slow decision and the step after it), here {slow_every + 1}"
        )
    label = policy if isinstance(policy, str) else ""
    runs: list[_Observed] = []
    actions = 0
    for _ in range(2):  # two fresh policies, the same seeds, from the first corral
        observed = _Observed(make(), label)
        observed.label = label or observed.name
        actions += _play(observed, world, side=0, simulations=simulations, seed=seed)[0]
        runs.append(observed)
    diff = _first_difference(runs[0].trace, runs[1].trace)
    if diff is not None:
        raise PolicyCheckError(f"policy {runs[0].label}: the same seed gave other actions: {diff}")
    # a slow policy, from the other corral: every slow_every-th decision takes one and a
    # half steps on the core's clock, past its budget (at most 65 % of a step) and into
    # the next step, which the core answers with fallbacks at once
    period = world.step_timeout_ms / 1000.0
    slow_steps = frozenset(range(slow_every - 1, world.steps, slow_every))
    busy_steps = frozenset(s + 1 for s in slow_steps if s + 1 < world.steps)

    def slow(step: int) -> float:
        return 1.5 * period if step in slow_steps else 0.0

    observed = _Observed(make(), runs[0].label)
    with _quiet("herdteam.team"):  # the core's warnings of the overruns are expected here
        more, fallbacks = _play(
            observed, world, side=1, simulations=1, seed=seed, slow=slow,
            fallback_steps=slow_steps | busy_steps,
        )
    return PolicyCheck(
        runs[0].label, simulations, world.steps, actions + more, len(slow_steps), fallbacks
    )


@contextlib.contextmanager
def _quiet(logger: str) -> Iterator[None]:
    log = logging.getLogger(logger)
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)
