"""``herdteam train``'s loop: rounds of training games, evaluations, checkpoints.

Each round draws ``learners`` games (:mod:`.games`), plays them from the same tables
(``--jobs`` processes through the one job runner), merges what they learned
(:mod:`.merge`), then, when due, adds a frozen snapshot to the opponent pool, evaluates
the tables on held-out seeds against the fixed opponents (``--jobs`` processes too) and
writes a checkpoint (:mod:`.state`). Everything a game depends on is drawn before it is
played and merged in game order, so the tables do not depend on ``--jobs``, on worker
speed or on interruptions: a run resumed from a checkpoint ends with the same tables as
an uninterrupted one. At the end the tables go to ``OUT/qtables.npz`` in the shipped
format (float32 Q-values, the contest exploration rate, the provenance).
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from herdteam.errors import ResultsError
from herdteam.experiments.jobs import JobProgress, WorkerPool, run_jobs
from herdteam.experiments.training import report
from herdteam.experiments.training.games import HELD_OUT, draw_games, eval_games
from herdteam.experiments.training.merge import merge_round
from herdteam.experiments.training.plan import Plan, PlanFile
from herdteam.experiments.training.play import (
    EvalJob,
    Outcome,
    TrainJob,
    TrainResult,
    play_evaluation_game,
    play_training_game,
)
from herdteam.experiments.training.state import (
    CHECKPOINT,
    EvalRow,
    TrainRow,
    TrainState,
    load_checkpoint,
    remove_stale_temporaries,
    save_checkpoint,
    shallow,
)
from herdteam.files import make_out_folder
from herdteam.learning import knowledge as knowledge_io
from herdteam.learning.knowledge import Knowledge
from herdteam.progress import StatusLine

TABLES = "qtables.npz"
SHIPPED_PRECISION = "float32"
WINDOW = 20  # training games the progress line's win rate and cows are taken over


@dataclass(frozen=True, slots=True)
class TrainOptions:
    out: Path
    jobs: int = 1
    resume: bool = False
    show_progress: bool = True
    provenance: dict[str, Any] = field(default_factory=dict)  # command, code version

    @property
    def commit(self) -> str | None:
        value = self.provenance.get("git_commit")
        return value if isinstance(value, str) else None


@dataclass(frozen=True, slots=True)
class TrainSummary:
    games: int
    played: int  # training games played by this run (the rest came from the checkpoint)
    tables: Path
    last_evaluation: list[report.CurvePoint]
    plot_note: str


class _Status:
    """The progress line: games done, the recent win rate and cows per game, epsilon."""

    def __init__(self, plan: Plan, state: TrainState, line: StatusLine, enabled: bool) -> None:
        self.plan, self.state, self.line, self.enabled = plan, state, line, enabled
        self.started = time.monotonic()
        self.first = state.games_done

    def text(self) -> str:
        s, total = self.state, self.plan.doc.games
        recent = s.train_rows[-WINDOW:]
        if recent:
            wins = sum(r.ours > r.theirs for r in recent) / len(recent)
            cows = sum(r.ours for r in recent) / len(recent)
            conceded = sum(r.theirs for r in recent) / len(recent)
            form = f"last {len(recent)}: won {wins:.0%}, cows {cows:.1f}-{conceded:.1f}"
        else:
            form = "no games yet"
        eps = self.plan.learner.epsilon.at(s.knowledge.trained_steps)
        played = len(s.train_rows) - self.first
        spent = time.monotonic() - self.started
        eta = f"{spent / played * (total - len(s.train_rows)):.0f} s" if played else "?"
        return f"train {len(s.train_rows)}/{total} games, {form}, epsilon {eps:.3f}, eta {eta}"

    def show(self, force: bool = False) -> None:
        if self.enabled:
            self.line.update(self.text(), force=force)

    def note(self, text: str) -> None:
        if self.enabled:
            self.line.line(text)


def _start_state(plan: Plan, options: TrainOptions) -> TrainState:
    path = options.out / CHECKPOINT
    if path.exists():
        if not options.resume:
            raise ResultsError(
                f"{options.out} holds a training checkpoint: --resume to continue it, or "
                "train into another --out"
            )
        state = load_checkpoint(path, plan.digest(), options.commit)
        if state.games_done > plan.doc.games:
            raise ResultsError(
                f"{path}: {state.games_done} games done, more than the plan's "
                f"{plan.doc.games}; --games {state.games_done} or more to go on from it"
            )
        return state
    start = knowledge_io.load(plan.start_tables) if plan.start_tables else Knowledge()
    return TrainState.new(plan.doc.seed, start, plan.snapshots_used)


def _round(plan: Plan, state: TrainState, pool: WorkerPool) -> None:
    """Play one round of training games and merge them into the state."""
    doc = plan.doc
    games = draw_games(plan, state.rng, state.games_done, doc.learners, len(state.snapshots))
    jobs = [
        TrainJob(
            g,
            doc.steps,
            plan.learner,
            plan.contest,
            state.knowledge,
            state.snapshots[g.snapshot][1] if g.opponent.spec is None else None,
        )
        for g in games
    ]
    results: dict[int, TrainResult] = {}

    def done(job: TrainJob, result: TrainResult) -> None:
        results[job.game.index] = result

    quiet = JobProgress(0, 0, len(jobs), enabled=False)
    run_jobs(jobs, play_training_game, done, quiet, pool=pool)
    ordered = [results[g.index] for g in games]
    state.knowledge = merge_round(state.knowledge, ordered)
    state.games_done += len(games)
    for g, r in zip(games, ordered, strict=True):
        opponent = _opponent_name(g.opponent.name, g.snapshot, state)
        row = TrainRow(g.index, g.map.label, g.side, opponent, g.world_seed, r.outcome.ours,
                       r.outcome.theirs, state.knowledge.trained_steps)
        state.train_rows.append(row)
    if plan.snapshots_used and state.games_done % doc.snapshots.every == 0:
        state.snapshots.append((state.games_done, shallow(state.knowledge)))
        del state.snapshots[: -doc.snapshots.keep]


def _opponent_name(name: str, snapshot: int, state: TrainState) -> str:
    if name != "snapshot":
        return name
    return f"snapshot@{state.snapshots[snapshot][0]}"


def _evaluate(
    plan: Plan, state: TrainState, pool: WorkerPool, line: StatusLine, show: bool
) -> None:
    games = eval_games(plan, state.games_done)
    if not games:
        return
    jobs = [EvalJob(g, plan.doc.steps, plan.contest, state.knowledge) for g in games]
    outcomes: dict[int, Outcome] = {}

    def done(job: EvalJob, outcome: Outcome) -> None:
        outcomes[id(job)] = outcome

    progress = JobProgress(
        plan.doc.steps * len(jobs), 0, len(jobs), label=f"evaluation at {state.games_done} "
        "games ", enabled=show, line=line,
    )
    run_jobs(jobs, play_evaluation_game, done, progress, pool=pool)
    steps = state.knowledge.trained_steps
    state.eval_rows += [
        EvalRow(g.point, steps, g.opponent.name, g.map.label, g.seed, g.side,
                outcomes[id(j)].ours, outcomes[id(j)].theirs)
        for g, j in zip(games, jobs, strict=True)
    ]


def provenance(plan: Plan, state: TrainState, base: dict[str, Any]) -> dict[str, Any]:
    """What the tables file records: how to make it again, and what it was measured at."""
    ev = plan.doc.evaluation
    points = report.latest(report.curve(state.eval_rows))
    return {
        **base,
        "plan": {
            "source": plan.source,
            "sha256": hashlib.sha256(plan.text.encode()).hexdigest(),
            "digest": plan.digest(),
            "text": plan.text,
        },
        "seeds": {
            "trainer": plan.doc.seed,
            "evaluation_worlds": [HELD_OUT + s for s in range(ev.first_seed,
                                                               ev.first_seed + ev.seeds)],
        },
        "maps": {m.label: m.digest for m in plan.maps},
        "games": state.games_done,
        "trained_steps": state.knowledge.trained_steps,
        "evaluation": [
            {"opponent": p.opponent, "games": p.played, "win_rate": round(p.win_rate, 4),
             "cows_mean": round(p.cows_mean, 3), "conceded_mean": round(p.conceded_mean, 3)}
            for p in points
        ],
    }


def _write_outputs(plan: Plan, state: TrainState, options: TrainOptions) -> Path:
    out = options.out
    report.write_tables(out, state.train_rows, state.eval_rows)
    shipped = Knowledge(
        state.knowledge.entries,
        state.knowledge.trained_steps,
        plan.doc.epsilon.contest,
        provenance(plan, state, options.provenance),
    )
    try:
        knowledge_io.save(out / TABLES, shipped, precision=SHIPPED_PRECISION)
    except OSError as exc:
        raise ResultsError(f"cannot write {exc.filename or out / TABLES}: {exc.strerror}") from None
    return out / TABLES


def train(plan: Plan, options: TrainOptions, line: StatusLine | None = None) -> TrainSummary:
    """Train (or go on training) per ``plan`` into ``options.out``."""
    out = options.out
    line = line or StatusLine()
    make_out_folder(out)
    remove_stale_temporaries(out)
    state = _start_state(plan, options)
    status = _Status(plan, state, line, options.show_progress)
    first = state.games_done
    doc = plan.doc
    show = options.show_progress
    try:
        with WorkerPool(options.jobs) as pool:
            # the first evaluation, or a due one a killed run did not finish; resumed
            # between two evaluations, none here (its curve is the uninterrupted run's)
            due = _evaluation_due(doc, state.games_done)
            if due and doc.evaluation.seeds and not state.evaluated_at(state.games_done):
                _evaluate(plan, state, pool, line, show)
                _note_evaluation(status, state)
            while state.games_done < doc.games:
                _round(plan, state, pool)
                done = state.games_done
                evaluate = _evaluation_due(doc, done)
                if evaluate and doc.evaluation.seeds:
                    _evaluate(plan, state, pool, line, show)
                    _note_evaluation(status, state)
                if evaluate or done % doc.checkpoint_every == 0:
                    save_checkpoint(out / CHECKPOINT, state, plan.digest(), options.commit)
                    _write_outputs(plan, state, options)
                status.show(force=True)
        save_checkpoint(out / CHECKPOINT, state, plan.digest(), options.commit)
        tables = _write_outputs(plan, state, options)
    finally:
        line.close()
    points = report.curve(state.eval_rows)
    note = report.plot_curve(out, points, f"herdteam train: {plan.source}")
    return TrainSummary(state.games_done, state.games_done - first, tables,
                        report.latest(points), note)


def _evaluation_due(doc: PlanFile, games: int) -> bool:
    """Whether the plan evaluates after ``games`` games: every ``evaluation.every`` games
    (game 0 included) and after its last."""
    return games % doc.evaluation.every == 0 or games == doc.games


def _note_evaluation(status: _Status, state: TrainState) -> None:
    points = report.latest(report.curve(state.eval_rows))
    briefs = "; ".join(p.brief() for p in points)
    status.note(f"evaluation after {state.games_done} games: {briefs}")
