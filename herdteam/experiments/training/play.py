"""One training or evaluation game through the one team core (the in-process driver).

Both are jobs of :func:`herdteam.experiments.jobs.run_jobs` (module-level functions of
picklable jobs), so they run in this process or in worker processes alike. A training game
hands the learner a copy of the tables the round started from and returns what it
learned; an evaluation game plays a copy of the tables as a contest would (the contest
exploration rate, online learning on) and throws it away, so every evaluation game starts
from the same tables, whatever ran before it or beside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from fake_massim.config import WorldConfig
from fake_massim.core import World
from herdteam.experiments.jobs import Sink
from herdteam.experiments.training.games import EvalGame, TrainGame
from herdteam.learning.config import LearningConfig
from herdteam.learning.knowledge import Knowledge, TableKey, TableSet
from herdteam.policy import TeamPolicy

PROGRESS_EVERY = 50  # steps between progress reports


@dataclass(frozen=True, slots=True)
class Outcome:
    ours: int  # the learner's score after the last step
    theirs: int
    steps: int
    seconds: float

    @property
    def result(self) -> str:
        return "win" if self.ours > self.theirs else "draw" if self.ours == self.theirs else "loss"


@dataclass(frozen=True, slots=True)
class TrainJob:
    game: TrainGame
    steps: int
    learner: LearningConfig
    contest: LearningConfig  # how a snapshot opponent plays (frozen)
    knowledge: Knowledge  # the tables the round started from (not changed here)
    snapshot: Knowledge | None  # the opponent's tables, if it is a snapshot


@dataclass(frozen=True, slots=True)
class TrainResult:
    outcome: Outcome
    learned: dict[TableKey, TableSet]  # the table sets the game changed
    steps_learned: int  # how far the epsilon clock moved


@dataclass(frozen=True, slots=True)
class EvalJob:
    game: EvalGame
    steps: int
    contest: LearningConfig
    knowledge: Knowledge


def _learning_team(config: LearningConfig, knowledge: Knowledge) -> TeamPolicy:
    from herdteam.learning.team import LearningTeamPolicy

    # a new entries dict: the policy replaces entries, never changes a table set in place
    own = replace(knowledge, entries=dict(knowledge.entries))
    return LearningTeamPolicy(config, knowledge=own)


def _play(
    world: WorldConfig,
    ours: TeamPolicy,
    theirs: TeamPolicy,
    side: int,
    seeds: tuple[int, int],
    sink: Sink | None,
) -> Outcome:
    from herdteam.drivers.inprocess import play_inprocess

    policies = [ours, theirs] if side == 0 else [theirs, ours]
    final = [0, 0]

    def tick(step: int, w: World) -> None:
        final[:] = w.scores[:2]
        if sink is not None and (step + 1) % PROGRESS_EVERY == 0:
            sink.put(PROGRESS_EVERY)

    started = time.perf_counter()
    result = play_inprocess(world, policies, seeds=list(seeds), on_step=tick)
    if sink is not None:
        sink.put(result.steps % PROGRESS_EVERY)
    mine, other = (final[0], final[1]) if side == 0 else (final[1], final[0])
    return Outcome(int(mine), int(other), result.steps, time.perf_counter() - started)


def play_training_game(job: TrainJob, sink: Sink | None = None) -> TrainResult:
    game = job.game
    learner = _learning_team(job.learner, job.knowledge)
    if job.snapshot is not None:
        opponent = _learning_team(replace(job.contest, learn=False), job.snapshot)
    else:
        assert game.opponent.spec is not None
        opponent = game.opponent.spec.build()
    outcome = _play(game.world(job.steps), learner, opponent, game.side, game.team_seeds, sink)
    after: Knowledge = learner.knowledge  # type: ignore[attr-defined]
    learned = {
        k: t for k, t in after.entries.items() if job.knowledge.entries.get(k) is not t
    }
    return TrainResult(outcome, learned, after.trained_steps - job.knowledge.trained_steps)


def play_evaluation_game(job: EvalJob, sink: Sink | None = None) -> Outcome:
    game = job.game
    ours = _learning_team(job.contest, job.knowledge)
    return _play(
        game.world(job.steps), ours, game.opponent.build(), game.side, game.team_seeds, sink
    )
