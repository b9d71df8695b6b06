"""``herdteam plot DIR`` for herding results: figures like the paper's Figs 8-14.

matplotlib is an optional extra (``pip install -e '.[plot]'``); without it the command
says so instead of failing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from herdteam.errors import ResultsError
from herdteam.experiments.compare import load_results
from herdteam.experiments.herding import Condition, load_curve
from herdteam.experiments.metrics import mean_band


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ResultsError(
            "plotting needs matplotlib: pip install -e '.[plot]' (or pip install matplotlib)"
        ) from None
    return plt


# (file, title, [(condition, legend label)])
def _figures() -> list[tuple[str, str, list[tuple[Condition, str]]]]:
    def pair(s: int, ss: int) -> list[tuple[Condition, str]]:
        return [(Condition(s, ss, True), "with transfer"), (Condition(s, ss, False), "no transfer")]

    return [
        ("fig08-scenario1-ss1.png", "Fig. 8: scenario 1, state space 1", pair(1, 1)),
        ("fig09-scenario1-ss2.png", "Fig. 9: scenario 1, state space 2", pair(1, 2)),
        ("fig10-scenario2-ss2.png", "Fig. 10: scenario 2, state space 2", pair(2, 2)),
        ("fig11-scenario3-ss2.png", "Fig. 11: scenario 3, state space 2", pair(3, 2)),
        (
            "fig12-scenario1-vs-2.png",
            "Fig. 12: scenario 1 vs scenario 2 (state space 2)",
            [
                (Condition(1, 2, True), "scenario 1, transfer"),
                (Condition(1, 2, False), "scenario 1, no transfer"),
                (Condition(2, 2, True), "scenario 2, transfer"),
                (Condition(2, 2, False), "scenario 2, no transfer"),
            ],
        ),
        (
            "fig13-scenario2-vs-3.png",
            "Fig. 13: scenario 2 vs scenario 3 (state space 2)",
            [
                (Condition(2, 2, True), "scenario 2, transfer"),
                (Condition(2, 2, False), "scenario 2, no transfer"),
                (Condition(3, 2, True), "scenario 3, transfer"),
                (Condition(3, 2, False), "scenario 3, no transfer"),
            ],
        ),
        (
            "fig14-heuristics.png",
            "Fig. 14: scenario 1, state space 2: heuristics and transfer",
            [
                (Condition(1, 2, True, True), "transfer + heuristics"),
                (Condition(1, 2, True, False), "transfer, no heuristics"),
                (Condition(1, 2, False, True), "no transfer + heuristics"),
                (Condition(1, 2, False, False), "no transfer, no heuristics"),
            ],
        ),
    ]


def plot_herding(out: Path) -> list[Path]:
    data = load_results(out)
    conds = data["conditions"]
    plt = _pyplot()
    written = []
    for name, title, series in _figures():
        present = [(c, label) for c, label in series if c.key in conds]
        if not present:
            continue
        fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
        for cond, label in present:
            seeds = conds[cond.key]["seeds"]
            curves = [_curve(out, cond, s, data["steps"]) for s in seeds]
            steps, mean, half = mean_band(curves)
            line = ax.plot(steps, mean, label=f"{label} (n={len(seeds)})")[0]
            ax.fill_between(steps, mean - half, mean + half, color=line.get_color(), alpha=0.2)
        ax.set_xlabel("step")
        ax.set_ylabel("success: cows in the corral (%)")
        ax.set_title(title)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        path = out / name
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    if not written:
        raise ResultsError(f"{out}: no condition with results to plot")
    return written


def _curve(out: Path, cond: Condition, seed: int, steps: int) -> Any:
    """A game's success curve, as long as results.json says its games are."""
    curve = load_curve(out, cond, seed)
    if len(curve) != steps:
        path = out / cond.key / f"seed{seed}.csv"
        raise ResultsError(f"{path}: {len(curve)} steps, the results' games have {steps}")
    return curve
