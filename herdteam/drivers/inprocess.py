"""The in-process driver: team cores fed straight from ``fake_massim.core``, no wire.

Per step the world builds each agent's :class:`~herdteam.protocol.messages.Perception`,
each team's :class:`~herdteam.teamcore.team.TeamCore` gathers them (all at once, on a
frozen clock, so it decides at once and never falls back), the decision runs inline, and
the world steps with the actions the cores hand out. The cores are the ones the TCP
driver uses, with the same seed rule, so a game in process and the same game over
loopback TCP act and score the same (``tests/test_inprocess_equivalence.py``).

:class:`InProcessGame` is the same loop one step at a time: a team without a policy
(``None``) is driven from outside (its actions are passed to :meth:`InProcessGame.step`,
as :mod:`herdteam.env` does), and ``think_time`` puts the cores on a manual clock on
which each decision takes that long, so the team core's budget and fallbacks act as they
would live (``herdteam.testing.check_policy`` uses it for its slow policy).

The policies' notes (what each agent was doing) come with the cores' actions
(``Send.note``, changes only); ``on_note`` hands them to the caller after each step, e.g.
to write them into a world log (``WorldLogWriter.annotate``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fake_massim.config import WorldConfig
from fake_massim.core import StepReport, World, simulation_rng
from herdteam.policy import AgentNote, TeamPolicy
from herdteam.protocol.messages import Direction, RequestAction, SimEnd, SimResult
from herdteam.teamcore.team import (
    Decision,
    NoteHook,
    Outcome,
    Send,
    TeamCore,
    TimingOptions,
)


@dataclass(slots=True)
class InProcessResult:
    steps: int
    herded: npt.NDArray[np.float32]  # (steps, n_teams) share of cows herded after each step
    scores: list[tuple[int, ...]] = field(default_factory=list)  # per step, if kept
    actions: list[dict[str, Direction]] = field(default_factory=list)  # per step, if kept

    @property
    def final_herded(self) -> float:
        """Team 0's share of the cows herded at the end (the paper's success)."""
        return float(self.herded[-1, 0]) if len(self.herded) else 0.0

    @property
    def mean_herded(self) -> float:
        """Team 0's share herded, averaged over the game's steps."""
        return float(self.herded[:, 0].mean()) if len(self.herded) else 0.0


StepHook = Callable[[int, World], None]
#: Simulated seconds a team's decision for a step takes (the step's number in, seconds out).
ThinkTime = Callable[[int], float]


class ManualClock:
    """The cores' clock: frozen unless the driver moves it."""

    __slots__ = ("now",)

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@dataclass(frozen=True, slots=True)
class TimedSend:
    """An action a core handed out, when (clock time), and the request's deadline."""

    send: Send
    at: float
    deadline: float


class _Team:
    """One team driven by its core: its members (account, world index) and last sends."""

    __slots__ = ("clock", "core", "index_of", "members", "running", "sends")

    def __init__(self, core: TeamCore, clock: ManualClock, members: list[tuple[str, int]]) -> None:
        self.core = core
        self.clock = clock  # each team's own: one team's thinking time is not the other's
        self.members = members
        self.index_of = dict(members)
        self.sends: list[TimedSend] = []
        # a decision still thinking on the manual clock: its outcome and when it is ready
        self.running: tuple[Decision, Outcome, float] | None = None


class InProcessGame:
    """Simulation ``simulation`` of ``config`` played step by step; ``policies[t]`` plays
    team t through a team core, or team t is driven from outside if it is None.

    ``seeds[t]`` seeds team t's policy exactly as ``TeamRunner(seed=...)`` does in the
    match's simulation of that index.
    """

    def __init__(
        self,
        config: WorldConfig,
        policies: Sequence[TeamPolicy | None],
        *,
        seeds: Sequence[int] | None = None,
        simulation: int = 0,
        think_time: Mapping[int, ThinkTime] | None = None,
        timing: TimingOptions | None = None,
    ) -> None:
        if len(policies) != len(config.teams):
            raise ValueError(f"{len(policies)} policies for {len(config.teams)} teams")
        seeds = list(seeds) if seeds is not None else [0] * len(policies)
        self.config = config
        self.world = World(config, simulation_rng(config, simulation))
        self.timed = think_time is not None
        self.think_time = dict(think_time or {})
        self.ended = False
        self.teams: list[_Team | None] = []
        for t, policy in enumerate(policies):
            if policy is None:
                self.teams.append(None)
                continue
            members = [(a.username, a.index) for a in self.world.agents if a.team == t]
            clock = ManualClock()
            core = TeamCore(
                [name for name, _ in members],
                policy,
                timing=timing,
                seed=seeds[t],
                clock=clock,
                first_simulation=simulation,
            )
            for name, i in members:
                core.sim_started(name, self.world.sim_start_for(i, sim_id="0"))
            self.teams.append(_Team(core, clock, members))

    @property
    def finished(self) -> bool:
        return self.world.finished

    def step(self, external: Mapping[int, Direction] | None = None) -> StepReport:
        """Play one step: the cores decide for their teams; ``external`` holds the actions
        of the agents of the teams without a policy, by world agent index (missing: skip)."""
        world = self.world
        actions: dict[int, Direction] = dict(external) if external else {}
        timed = self.timed
        now = world.step_index * self.config.step_timeout_ms / 1000.0 if timed else 0.0
        for t, team in enumerate(self.teams):
            if team is None:
                continue
            team.clock.now = now
            self._play(team, now, timed, self.think_time.get(t))
            for ts in team.sends:
                actions[team.index_of[ts.send.agent]] = ts.send.direction
        return world.step(actions)

    def _play(self, team: _Team, now: float, timed: bool, think: ThinkTime | None) -> None:
        core, world = team.core, self.world
        stamp = int(now * 1000)
        deadline = stamp + self.config.step_timeout_ms if timed else 0
        team.sends = []
        if timed:
            self._advance(team, now, deadline)  # a result from an earlier step, late
        for name, i in team.members:
            request = RequestAction(world.perception(i, deadline), timestamp=stamp)
            core.perceived(name, request, now)
        decision = core.take_decision()
        if decision is not None:
            outcome = decision.run()  # a policy's bug propagates
            if think is None:
                core.completed(decision, outcome)
            else:
                # the result is ready only after the thinking time: the core's timers
                # (the budget's end, the fallbacks) run first, as they would live, and a
                # decision that outlasts the step is still thinking at the next
                team.running = (decision, outcome, now + think(decision.step.number))
        self._collect(team, deadline)
        if timed:
            self._advance(team, deadline / 1000.0, deadline)

    def _advance(self, team: _Team, until: float, deadline_ms: int) -> None:
        """Run the core's timers and a thinking decision's completion up to ``until``."""
        core = team.core
        while True:
            timer = core.next_timer()
            ready = team.running[2] if team.running is not None else None
            due = min(t for t in (timer, ready, float("inf")) if t is not None)
            if due > until:
                return
            team.clock.now = max(team.clock.now, due)
            if team.running is not None and ready == due:
                decision, outcome, _ = team.running
                team.running = None
                core.completed(decision, outcome)
            else:
                core.tick()
            self._collect(team, deadline_ms)

    def _collect(self, team: _Team, deadline_ms: int) -> None:
        at = team.clock.now
        team.sends.extend(TimedSend(s, at, deadline_ms / 1000.0) for s in team.core.take_sends())

    def sends(self, team: int) -> list[TimedSend]:
        """What team ``team``'s core handed out in the last step (empty for an outside team)."""
        t = self.teams[team]
        return list(t.sends) if t is not None else []

    def notes(self) -> list[tuple[str, int, AgentNote]]:
        """The notes the cores handed out in the last step, every team's: (agent, the
        step it was decided on, note), only where an agent's note changed."""
        return [
            (ts.send.agent, ts.send.step, ts.send.note)
            for team in self.teams
            if team is not None
            for ts in team.sends
            if ts.send.note is not None
        ]

    def finish(self) -> tuple[int, ...]:
        """Tell the cores the simulation ended (their sim-ends); the final scores."""
        n = len(self.teams)
        scores = tuple(int(self.world.scores[t]) for t in range(n))
        if not self.ended:
            self.ended = True
            for t, team in enumerate(self.teams):
                if team is not None:
                    end = SimEnd(scores[t], _result(scores, t))
                    team.core.sim_ended(team.members[0][0], end)
        return scores


def play_inprocess(
    config: WorldConfig,
    policies: Sequence[TeamPolicy],
    *,
    seeds: Sequence[int] | None = None,
    steps: int | None = None,
    simulation: int = 0,
    keep_actions: bool = False,
    on_step: StepHook | None = None,
    on_note: NoteHook | None = None,
) -> InProcessResult:
    """Play simulation ``simulation`` of ``config`` with one policy per team (in order).

    ``seeds[t]`` seeds team t's policy exactly as ``TeamRunner(seed=...)`` does in the
    match's simulation of that index. After each step, ``on_note`` gets the notes the
    cores handed out (:meth:`InProcessGame.notes`), then ``on_step`` the world.
    """
    game = InProcessGame(config, policies, seeds=seeds, simulation=simulation)
    world = game.world
    total = config.steps if steps is None else min(steps, config.steps)
    herded = np.zeros((total, len(policies)), dtype=np.float32)
    result = InProcessResult(steps=total, herded=herded)
    for step in range(total):
        game.step()
        herded[step] = world.herded()[: len(policies)]
        if keep_actions:
            result.actions.append(
                {ts.send.agent: ts.send.direction for t in range(len(policies))
                 for ts in game.sends(t)}
            )
            result.scores.append(tuple(world.scores[: len(policies)]))
        if on_note is not None:
            for agent, at, note in game.notes():
                on_note(agent, at, note)
        if on_step is not None:
            on_step(step, world)
    game.finish()
    return result


#: Called after every step of a match: the simulation's index, the step's, the world.
MatchStepHook = Callable[[int, int, World], None]
#: A note handed out in a match: the simulation's index, then as :data:`NoteHook`.
MatchNoteHook = Callable[[int, str, int, AgentNote], None]


def play_inprocess_match(
    worlds: Sequence[WorldConfig],
    policies: Sequence[TeamPolicy],
    *,
    seeds: Sequence[int] | None = None,
    keep_actions: bool = False,
    on_step: MatchStepHook | None = None,
    on_note: MatchNoteHook | None = None,
) -> list[InProcessResult]:
    """A match: simulation k on ``worlds[k]``, every team played by the same policy
    object throughout, its ``end()`` and ``start()`` between the simulations, as over
    TCP (where one team core lives through the match: the policy's generator for
    simulation k is ``policy_rng(seeds[t], k)`` either way, and so is the world's)."""
    results = []
    for k, config in enumerate(worlds):
        hook = None if on_step is None else _with_simulation(on_step, k)
        notes = None if on_note is None else _notes_with_simulation(on_note, k)
        results.append(
            play_inprocess(
                config, policies, seeds=seeds, simulation=k, keep_actions=keep_actions,
                on_step=hook, on_note=notes,
            )
        )
    return results


def _with_simulation(on_step: MatchStepHook, simulation: int) -> StepHook:
    return lambda step, world: on_step(simulation, step, world)


def _notes_with_simulation(on_note: MatchNoteHook, simulation: int) -> NoteHook:
    return lambda agent, step, note: on_note(simulation, agent, step, note)


def _result(scores: Sequence[int], team: int) -> SimResult:
    others = [s for t, s in enumerate(scores) if t != team]
    if not others or scores[team] > max(others):
        return SimResult.WIN
    return SimResult.DRAW if scores[team] == max(others) else SimResult.LOSE
