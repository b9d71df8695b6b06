"""What a training run writes besides its tables: the games and the learning curve.

``OUT/training.csv`` (every training game), ``OUT/evaluation.csv`` (every evaluation
game), ``OUT/curve.csv`` (per evaluation and opponent: games, wins, draws, losses, the win
rate and cows per game, ours and conceded) and ``OUT/curve.png`` (win rate and cows per
game against each evaluation opponent over the games trained; needs matplotlib, the
``plot`` extra: without it the CSV alone, and a note).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from herdteam.errors import ResultsError
from herdteam.experiments.training.state import EvalRow, TrainRow
from herdteam.files import atomic_write

TRAINING_CSV = "training.csv"
EVALUATION_CSV = "evaluation.csv"
CURVE_CSV = "curve.csv"
CURVE_PNG = "curve.png"


@dataclass(frozen=True, slots=True)
class CurvePoint:
    """The evaluation after ``games`` training games against one opponent."""

    games: int
    trained_steps: int
    opponent: str
    played: int
    wins: int
    draws: int
    losses: int
    win_rate: float
    cows_mean: float
    conceded_mean: float

    def brief(self) -> str:
        return (
            f"{self.opponent} won {self.win_rate:.0%} of {self.played}, "
            f"cows {self.cows_mean:.1f}-{self.conceded_mean:.1f}"
        )


def curve(rows: Sequence[EvalRow]) -> list[CurvePoint]:
    """The learning curve: evaluation games grouped by (games trained, opponent)."""
    groups: dict[tuple[int, str], list[EvalRow]] = {}
    for r in rows:
        groups.setdefault((r.games, r.opponent), []).append(r)
    points = []
    for (games, opponent), rs in groups.items():
        wins = sum(r.ours > r.theirs for r in rs)
        draws = sum(r.ours == r.theirs for r in rs)
        points.append(
            CurvePoint(
                games, rs[0].trained_steps, opponent, len(rs), wins, draws,
                len(rs) - wins - draws, wins / len(rs),
                sum(r.ours for r in rs) / len(rs), sum(r.theirs for r in rs) / len(rs),
            )
        )
    return points


def latest(points: Sequence[CurvePoint]) -> list[CurvePoint]:
    """The last evaluation's points."""
    if not points:
        return []
    last = max(p.games for p in points)
    return [p for p in points if p.games == last]


def _csv(rows: Sequence[Any], kind: type) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([f.name for f in fields(kind)])
    for r in rows:
        writer.writerow(
            [f"{v:.4f}" if isinstance(v, float) else v for v in asdict(r).values()]
        )
    return buf.getvalue()


def _write(path: Path, data: str | bytes) -> None:
    try:
        atomic_write(path, data)
    except OSError as exc:
        raise ResultsError(f"cannot write {exc.filename or path}: {exc.strerror}") from None


def write_tables(out: Path, train: Sequence[TrainRow], evaluation: Sequence[EvalRow]) -> None:
    _write(out / TRAINING_CSV, _csv(train, TrainRow))
    _write(out / EVALUATION_CSV, _csv(evaluation, EvalRow))
    _write(out / CURVE_CSV, _csv(curve(evaluation), CurvePoint))


def plot_curve(out: Path, points: Sequence[CurvePoint], title: str) -> str:
    """``OUT/curve.png``; returns what was written, or why not (no matplotlib)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return f"no {CURVE_PNG}: matplotlib is not installed (the plot extra); {CURVE_CSV} only"
    if not points:
        return f"no {CURVE_PNG}: no evaluation yet"
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for opponent in sorted({p.opponent for p in points}):
        mine = sorted((p for p in points if p.opponent == opponent), key=lambda p: p.games)
        x = [p.games for p in mine]
        (line,) = top.plot(x, [100 * p.win_rate for p in mine], marker="o", label=opponent)
        bottom.plot(x, [p.cows_mean for p in mine], marker="o", color=line.get_color(),
                    label=f"{opponent}: ours")
        bottom.plot(x, [p.conceded_mean for p in mine], linestyle="--",
                    color=line.get_color(), label=f"{opponent}: theirs")
    top.set_ylabel("wins (%)")
    top.set_ylim(-5, 105)
    top.legend(title="against", fontsize="small")
    top.set_title(title)
    bottom.set_ylabel("cows per game")
    bottom.set_xlabel("training games")
    bottom.legend(fontsize="small", ncol=2)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    _write(out / CURVE_PNG, buf.getvalue())
    return f"wrote {out / CURVE_PNG}"
