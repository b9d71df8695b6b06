"""The transfer study's tables (Markdown) and figures (matplotlib, the ``plot`` extra)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from herdteam.experiments.herding import load_curve
from herdteam.experiments.metrics import mean_band

NAMES = {"off": "no sharing", "eq5": "Eq. 5", "gated": "gated"}
METRIC_TITLES = {
    "auc": "AUC: mean success over the game (%)",
    "final": "final success: the last 1 % of the steps (%)",
}


def _ci(entry: dict[str, Any]) -> str:
    if entry["n"] == 0:
        return "-"
    if entry["n"] < 2:
        return f"{entry['mean']:.2f}"
    return f"{entry['mean']:.2f} [{entry['low']:.2f}, {entry['high']:.2f}]"


def _p(value: float | None) -> str:
    if value is None or math.isnan(value):
        return "-"
    return f"{value:.3f}" if value >= 0.001 else f"{value:.0e}"


def _test(t: dict[str, Any] | None) -> str:
    if t is None:
        return "-"
    mark = " **" if t.get("p_holm", 1.0) < 0.05 else ""
    return (
        f"{t['diff']:+.2f} [{t['low']:+.2f}, {t['high']:+.2f}]; p {_p(t['p'])}, "
        f"Holm {_p(t.get('p_holm'))}, g {t['hedges_g']:+.2f}; paired p "
        f"{_p(t.get('p_paired'))}{mark}"
    )


def metric_table(results: dict[str, Any], metric: str) -> str:
    arms = results["design"]["arms"]
    sharing = [a for a in arms if a != "off"]
    head = ["cell", "steps", "n", *(NAMES[a] for a in arms)]
    head += [f"{NAMES[a]} − no sharing" for a in sharing]
    lines = [
        f"{METRIC_TITLES[metric]}: mean [95 % CI]; difference [Welch 95 % CI]; Welch's p, "
        "Holm-adjusted p across the cells, Hedges' g; the paired t-test's p over the same "
        "seeds (a check, uncorrected) (** Holm p < 0.05).",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for c in results["cells"]:
        n = min(c["arms"][a][metric]["n"] for a in arms)
        row = [c["label"], str(c["steps"]), str(n)]
        row += [_ci(c["arms"][a][metric]) for a in arms]
        row += [_test(c["vs_off"][a][metric]) for a in sharing]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def study_markdown(results: dict[str, Any]) -> str:
    d = results["design"]
    base = ", ".join(f"{k} {v}" for k, v in d["base"].items() if v is not None)
    text = [
        f"Base point: {base}. {d['seeds']} seeds per arm and cell, the same seeds in "
        f"every arm; gated arm: gate {d['gate']} visits.",
        "",
        metric_table(results, "auc"),
        metric_table(results, "final"),
    ]
    return "\n".join(text)


# --- figures -------------------------------------------------------------------------


def plot_study(results: dict[str, Any], out: Path) -> list[Path]:
    from herdteam.experiments.plots import _pyplot

    plt = _pyplot()
    return [_forest(plt, results, out), _budget_curves(plt, results, out)]


def _forest(plt: Any, results: dict[str, Any], out: Path) -> Path:
    """Per cell, the AUC difference of each sharing arm from no sharing, with its CI."""
    cells = results["cells"]
    sharing = [a for a in results["design"]["arms"] if a != "off"]
    fig, ax = plt.subplots(figsize=(7.5, 0.45 * len(cells) + 1.6))
    y = np.arange(len(cells))[::-1].astype(float)
    for k, arm in enumerate(sharing):
        offset = (k - (len(sharing) - 1) / 2) * 0.25
        for yi, c in zip(y, cells, strict=True):
            t = c["vs_off"][arm]["auc"]
            if t is None:
                continue
            ax.errorbar(
                t["diff"],
                yi + offset,
                xerr=[[t["diff"] - t["low"]], [t["high"] - t["diff"]]],
                fmt="o" if t.get("p_holm", 1) < 0.05 else "s",
                color=f"C{k}",
                mfc=f"C{k}" if t.get("p_holm", 1) < 0.05 else "white",
                capsize=3,
                label=NAMES[arm] if yi == y[0] else None,
            )
    ax.axvline(0.0, color="grey", lw=0.8)
    ax.set_yticks(y, [_tick(c) for c in cells])
    ax.set_xlabel("AUC with sharing − without (percentage points, Welch 95 % CI)")
    ax.set_title("Sharing minus no sharing, per cell (filled: Holm p < 0.05)", fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    return _save(plt, fig, out / "transfer-forest.png")


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _tick(cell: dict[str, Any]) -> str:
    return cell["label"] if cell["factor"] == "steps" else f"{cell['label']} ({cell['steps']})"


def _budget_curves(plt: Any, results: dict[str, Any], out: Path) -> Path:
    """The base point's success curves at its longest budget, one band per arm."""
    line = [c for c in results["cells"] if c["factor"] in (None, "steps")]
    longest = max(line, key=lambda c: c["steps"])
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for k, arm in enumerate(results["design"]["arms"]):
        seeds = longest["arms"][arm]["seeds"]
        if not seeds:
            continue
        curves = [load_curve(out, longest["folders"][arm], s) for s in seeds]
        steps, mean, half = mean_band(curves, points=200)
        ax.plot(steps, mean, color=f"C{k}", label=f"{NAMES[arm]} ({len(seeds)} seeds)")
        ax.fill_between(steps, mean - half, mean + half, color=f"C{k}", alpha=0.2)
    ax.set_xlabel("step")
    ax.set_ylabel("cows in the corral (%)")
    ax.set_title("Base point: success by step (mean, 95 % CI)")
    ax.legend(loc="upper left", fontsize=8)
    return _save(plt, fig, out / "transfer-curves.png")
