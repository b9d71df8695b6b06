"""A training run's state and its checkpoint: one file, complete or absent.

The checkpoint (``OUT/checkpoint.npz``) holds everything the rest of the run depends on:
the learner's tables and visit counts (float64, exact), the frozen snapshots the opponent
pool draws from, the trainer's generator state, the games done, the epsilon clock (the
tables' ``trained_steps``) and every training and evaluation game's result. It is one
``.npz`` written through :func:`herdteam.files.atomic_write` (a temporary file, fsynced,
renamed over the old one), so a run killed at any moment leaves the previous checkpoint
or the new one, and ``--resume`` continues exactly where that one stopped.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from herdteam.errors import QTableFileError, ResultsError
from herdteam.files import atomic_write
from herdteam.learning import knowledge as knowledge_io
from herdteam.learning.knowledge import Knowledge

CHECKPOINT = "checkpoint.npz"
KIND = "herdteam-train-checkpoint"
VERSION = 1


@dataclass(frozen=True, slots=True)
class TrainRow:
    """One training game, as played."""

    game: int
    map: str
    side: int
    opponent: str
    world_seed: int
    ours: int
    theirs: int
    trained_steps: int  # the epsilon clock after the game's round


@dataclass(frozen=True, slots=True)
class EvalRow:
    """One evaluation game: the learner's tables after ``games`` training games."""

    games: int
    trained_steps: int
    opponent: str
    map: str
    seed: int
    side: int
    ours: int
    theirs: int


@dataclass(eq=False, slots=True)
class TrainState:
    games_done: int
    rng: np.random.Generator
    knowledge: Knowledge
    snapshots: list[tuple[int, Knowledge]] = field(default_factory=list)  # (games, tables)
    train_rows: list[TrainRow] = field(default_factory=list)
    eval_rows: list[EvalRow] = field(default_factory=list)

    @classmethod
    def new(cls, seed: int, knowledge: Knowledge, snapshots: bool) -> TrainState:
        pool = [(0, shallow(knowledge))] if snapshots else []
        return cls(0, np.random.default_rng(seed), knowledge, pool)

    def evaluated_at(self, games: int) -> bool:
        return any(r.games == games for r in self.eval_rows)


def shallow(knowledge: Knowledge) -> Knowledge:
    """A copy that shares the table sets (which nothing changes in place)."""
    return replace(knowledge, entries=dict(knowledge.entries))


def save_checkpoint(
    path: Path, state: TrainState, plan_digest: str, commit: str | None = None
) -> None:
    header: dict[str, Any] = {
        "kind": KIND,
        "version": VERSION,
        "plan_digest": plan_digest,
        "git_commit": commit,
        "games_done": state.games_done,
        "rng": state.rng.bit_generator.state,
        "train": [asdict(r) for r in state.train_rows],
        "eval": [asdict(r) for r in state.eval_rows],
        "snapshots": [],
    }
    header["learner"], arrays = knowledge_io.to_arrays(state.knowledge, "learner/")
    for i, (games, snap) in enumerate(state.snapshots):
        snap_header, snap_arrays = knowledge_io.to_arrays(snap, f"snap{i}/")
        header["snapshots"].append({"games": games, "tables": snap_header})
        arrays.update(snap_arrays)
    try:
        atomic_write(path, lambda fh: knowledge_io.write_npz(fh, header, arrays))
    except OSError as exc:
        raise ResultsError(f"cannot write {exc.filename or path}: {exc.strerror}") from None


def load_checkpoint(path: Path, plan_digest: str, commit: str | None = None) -> TrainState:
    """A checkpoint of the same plan and code (``commit``: the code's now, if known; a
    ResultsError says why another checkpoint cannot resume)."""
    try:
        header, arrays = knowledge_io.read_npz(path)
    except QTableFileError as exc:
        raise ResultsError(f"{path}: not a training checkpoint ({exc})") from None
    if header.get("kind") != KIND or header.get("version") != VERSION:
        raise ResultsError(f"{path}: not a training checkpoint of this version")
    if header.get("plan_digest") != plan_digest:
        raise ResultsError(
            f"{path}: written by another plan (or other maps or opponents); resume with the "
            "same plan, or train into another --out"
        )
    made = header.get("git_commit")
    if commit is not None and made is not None and made != commit:
        raise ResultsError(
            f"{path}: made by the code of commit {made[:7]}, this is {commit[:7]}: the "
            "tables would mix two versions; train into another --out (or delete it)"
        )
    try:
        rng = np.random.default_rng()
        rng.bit_generator.state = header["rng"]
        snapshots = [
            (int(s["games"]), knowledge_io.from_arrays(s["tables"], arrays, f"snap{i}/", path))
            for i, s in enumerate(header["snapshots"])
        ]
        state = TrainState(
            games_done=int(header["games_done"]),
            rng=rng,
            knowledge=knowledge_io.from_arrays(header["learner"], arrays, "learner/", path),
            snapshots=snapshots,
            train_rows=[TrainRow(**r) for r in header["train"]],
            eval_rows=[EvalRow(**r) for r in header["eval"]],
        )
    # OverflowError: a generator state out of its integers' range
    except (KeyError, TypeError, ValueError, OverflowError, QTableFileError) as exc:
        raise ResultsError(f"{path}: damaged training checkpoint ({exc})") from None
    # every game played is a row: a count that disagrees was edited, and would misnumber
    # the games still to draw
    if state.games_done != len(state.train_rows):
        raise ResultsError(
            f"{path}: damaged training checkpoint (games_done {state.games_done}, but "
            f"{len(state.train_rows)} training games recorded)"
        )
    return state


def remove_stale_temporaries(folder: Path) -> int:
    """Temporary files a killed run left behind (never a finished file); how many."""
    stale = list(folder.glob(".*.tmp")) if folder.is_dir() else []
    for p in stale:
        p.unlink(missing_ok=True)
    return len(stale)
