"""Figures 16-18, the layout picture (Fig. 15-like) and Tables 4-6 as Markdown.

matplotlib is optional (``pip install herdteam[plot]``); without it the figure
functions raise a clear error and the tables still work.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from herdteam.errors import HerdteamError, ResultsError
from herdteam.experiments.goalsearch.config import EnvConfig, GoalSearchConfig
from herdteam.experiments.goalsearch.configfile import apply_sections
from herdteam.experiments.goalsearch.methods import Method
from herdteam.experiments.goalsearch.runner import load_summaries

# Episodes (1-based) of the paper's Tables 4-6 and its numbers: (proposed, [2]).
TABLE_EPISODES = (32, 94, 218, 280, 404, 466)
PAPER: dict[int, tuple[tuple[int, int], ...]] = {
    1: ((130, 240), (90, 120), (87, 100), (94, 112), (97, 108), (94, 108)),
    2: ((88, 200), (71, 112), (69, 98), (72, 95), (71, 91), (71, 91)),
    3: ((300, 311), (126, 140), (90, 122), (94, 114), (112, 114), (86, 110)),
}
_COLOURS = {
    Method.PROPOSED: "tab:blue",
    Method.PROPOSED_FAITHFUL: "tab:cyan",
    Method.REF2: "tab:red",
    Method.INDEPENDENT: "tab:gray",
    Method.INDEPENDENT_FAITHFUL: "tab:purple",
    Method.REF2_NO_REPLAY: "tab:orange",
    Method.REF2_NO_SHARING: "tab:brown",
}
# The paper's comparison (Figs. 16-18, Tables 4-6) and the two groups of ablations,
# each drawn in its own figures: (file prefix, methods, whether the paper's points show).
FIGURE_GROUPS: tuple[tuple[str, tuple[Method, ...], bool], ...] = (
    (
        "goalsearch",
        (Method.PROPOSED, Method.PROPOSED_FAITHFUL, Method.REF2, Method.INDEPENDENT),
        True,
    ),
    (
        "goalsearch-sharing",
        (
            Method.PROPOSED,
            Method.INDEPENDENT,
            Method.PROPOSED_FAITHFUL,
            Method.INDEPENDENT_FAITHFUL,
        ),
        False,
    ),
    ("goalsearch-ref2", (Method.REF2, Method.REF2_NO_REPLAY, Method.REF2_NO_SHARING), False),
)


class PlotUnavailable(HerdteamError):
    """matplotlib is not installed."""


def pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise PlotUnavailable(
            "plotting needs matplotlib: pip install 'herdteam[plot]' (or pip install matplotlib)"
        ) from exc
    return plt


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (window 1 = unchanged); the start uses what exists."""
    if window <= 1:
        return values
    c = np.cumsum(np.insert(values, 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(idx - window, 0)
    out: np.ndarray = (c[idx] - c[lo]) / (idx - lo)
    return out


def plot_agents(
    summaries: dict[Method, dict[str, Any]],
    out_dir: Path,
    first_episode: int = 32,
    window: int = 5,
    prefix: str = "goalsearch",
    paper: bool = True,
) -> list[Path]:
    """One figure per agent (Figs. 16-18): mean steps to goal per episode, methods compared."""
    plt = pyplot()
    n_agents = len(next(iter(summaries.values()))["mean_steps"])
    paths = []
    for i in range(n_agents):
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for m, s in summaries.items():
            y = smooth(np.asarray(s["mean_steps"][i], dtype=float), window)
            x = np.arange(1, len(y) + 1)
            keep = x >= first_episode
            ax.plot(
                x[keep],
                y[keep],
                label=f"{m.label} ({s['trials']} trials)",
                color=_COLOURS[m],
                lw=1.2,
            )
        if paper and i + 1 in PAPER:
            for k, name in ((0, "paper: proposed"), (1, "paper: [2]")):
                ys = [row[k] for row in PAPER[i + 1]]
                ax.plot(
                    TABLE_EPISODES,
                    ys,
                    "o" if k == 0 else "s",
                    mfc="none",
                    color="tab:blue" if k == 0 else "tab:red",
                    label=name,
                )
        ax.set_xlabel("episode")
        ax.set_ylabel(f"average steps to goal (moving mean of {window})")
        ax.set_title(f"Agent {i + 1}: average steps to success")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        path = out_dir / f"{prefix}-agent{i + 1}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_layout(env: EnvConfig, path: Path) -> Path:
    """The world (Fig. 15-like): areas, start regions, obstacles and goal."""
    plt = pyplot()
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    for k, r in enumerate(env.areas):
        ax.add_patch(Rectangle((r.x0, r.y0), r.width, r.height, fill=False, ls="--", ec="0.6"))
        ax.text(r.x0 + 3, r.y1 - 12, f"Area {k + 1}", color="0.4", fontsize=9)
    for r in env.obstacles:
        ax.add_patch(Rectangle((r.x0, r.y0), r.width, r.height, color="0.25"))
    for k, r in enumerate(env.starts):
        ax.add_patch(Rectangle((r.x0, r.y0), r.width, r.height, color="tab:green"))
        ax.text(r.x1 + 2, r.y0, f"R{k + 1}", color="tab:green", fontsize=9)
    g = env.goal
    ax.add_patch(Rectangle((g.x0, g.y0), g.width, g.height, color="tab:red"))
    ax.text(g.x1 + 2, g.y0, "goal", color="tab:red", fontsize=9)
    ax.add_patch(Rectangle((0, 0), env.size, env.size, fill=False, lw=3, ec="k"))
    ax.set_xlim(-5, env.size + 5)
    ax.set_ylim(-5, env.size + 5)
    ax.set_aspect("equal")
    ax.set_title(f"Cooperative goal search ({env.size:g} x {env.size:g}, step {env.step:g})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def config_of(summary: dict[str, Any]) -> GoalSearchConfig:
    """Rebuild the config stored in a summary (rects come back from dicts)."""
    env = dict(summary["config"]["env"])
    for key in ("goal",):
        env[key] = [env[key][f] for f in ("x0", "y0", "x1", "y1")]
    for key in ("areas", "starts", "obstacles"):
        env[key] = [[r[f] for f in ("x0", "y0", "x1", "y1")] for r in env[key]]
    data = {**summary["config"], "env": env}
    return apply_sections(GoalSearchConfig(), data, "stored config")


def tables_markdown(summaries: dict[Method, dict[str, Any]]) -> str:
    """Tables 4-6 in the paper's layout, our numbers beside the paper's."""
    methods = list(summaries)
    lines: list[str] = []
    n_agents = len(next(iter(summaries.values()))["mean_steps"])
    for i in range(n_agents):
        lines.append(f"Table {4 + i}: average steps required for Agent {i + 1} to reach the goal.")
        lines.append("")
        head = ["Episode", *(f"ours: {m.label}" for m in methods)]
        if i + 1 in PAPER:
            head += ["paper: proposed", "paper: [2]"]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for row, ep in enumerate(TABLE_EPISODES):
            cells = [str(ep)]
            for m in methods:
                mean = summaries[m]["mean_steps"][i]
                cells.append(f"{mean[ep - 1]:.0f}" if ep <= len(mean) else "-")
            if i + 1 in PAPER:
                cells += [str(PAPER[i + 1][row][0]), str(PAPER[i + 1][row][1])]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    trials = ", ".join(f"{m.value}: {summaries[m]['trials']}" for m in methods)
    lines.append(f"Trials per method: {trials}. Episodes are 1-based.")
    return "\n".join(lines) + "\n"


def plot_goal_search(dir: Path) -> list[Path]:
    """Figs. 16-18 and the layout into DIR, plus DIR/goalsearch-tables.md; returns paths."""
    summaries = load_summaries(dir)
    if not summaries:
        raise ResultsError(f"{dir}: no goal-search results (*-steps.json) to plot")
    tables = dir / "goalsearch-tables.md"
    main = {m: s for m, s in summaries.items() if m in FIGURE_GROUPS[0][1]}
    tables.write_text(tables_markdown(main or summaries))
    paths = []
    for prefix, methods, paper in FIGURE_GROUPS:
        group = {m: summaries[m] for m in methods if m in summaries}
        if group and (prefix == "goalsearch" or len(group) > 1):
            paths += plot_agents(group, dir, prefix=prefix, paper=paper)
    env = config_of(next(iter(summaries.values()))).env
    paths.append(plot_layout(env, dir / "goalsearch-layout.png"))
    return [*paths, tables]
