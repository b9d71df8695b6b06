"""Goal-search statistics over trials: 95 % intervals, Welch's t-tests, the sweep grid.

Every figure here is computed from the stored trial files (one value per trial), not from
the averaged summaries: a trial's steps at one table episode, or its mean over a window
of episodes (early = the first tenth of the episodes, 1-50 of 500: how fast a method
learns; late = the last fifth, 401-500: its plateau). Intervals are Student-t 95 %
intervals of the mean over trials (:func:`herdteam.stats.mean_ci`); two methods are
compared with Welch's two-sided t-test and Cohen's d (:func:`herdteam.stats.welch_t`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from herdteam.errors import ResultsError
from herdteam.experiments.goalsearch.config import GoalSearchConfig
from herdteam.experiments.goalsearch.methods import Method
from herdteam.experiments.goalsearch.plots import TABLE_EPISODES, config_of, pyplot
from herdteam.experiments.goalsearch.runner import RunSpec, load_summaries, load_trial, trial_path
from herdteam.experiments.goalsearch.sweep import SweepPoint, read_sweep_marker
from herdteam.stats import MeanCI, holm_adjust, mean_ci, welch_t


def windows(n_episodes: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """The early and late windows (1-based, inclusive): 1-50 and 401-500 of 500 episodes."""
    early = (1, max(1, n_episodes // 10))
    late = (n_episodes - max(1, n_episodes // 5) + 1, n_episodes)
    return early, late


@dataclass(frozen=True)
class MethodRuns:
    """The trials of one method in one folder, and what they cost."""

    method: Method
    steps: np.ndarray  # (trials, agents, episodes)
    cpu_seconds: list[float]  # per trial, where the trial file records it
    wall_seconds: list[float]

    @property
    def trials(self) -> int:
        return int(self.steps.shape[0])

    @property
    def agents(self) -> int:
        return int(self.steps.shape[1])

    @property
    def episodes(self) -> int:
        return int(self.steps.shape[2])

    def at_episode(self, agent: int, episode: int) -> list[float]:
        """Each trial's steps in one (1-based) episode."""
        return [float(v) for v in self.steps[:, agent, episode - 1]]

    def window(self, agent: int | None, lo: int, hi: int) -> list[float]:
        """Each trial's mean steps over episodes lo..hi (1-based; agent None: all agents)."""
        part = self.steps[:, :, lo - 1 : hi]
        if agent is not None:
            part = part[:, agent : agent + 1]
        return [float(v) for v in part.mean(axis=(1, 2))]


def load_runs(out: Path, method: Method) -> MethodRuns | None:
    """The trials of ``method`` summarised in ``out`` (None if it has no summary)."""
    summary = load_summaries(out).get(method)
    if summary is None:
        return None
    spec = RunSpec(
        method, summary["episodes"], summary["trials"], summary["seed"], config_of(summary)
    )
    steps, cpu, wall = [], [], []
    for t in range(spec.trials):
        stored = load_trial(out, spec, t)
        if stored is None:
            raise ResultsError(f"{out}: trial {t} of {method.value} is missing or stale; rerun")
        steps.append(stored)
        record = json.loads(trial_path(out, method, t).read_text())
        if "cpu_seconds" in record:
            cpu.append(float(record["cpu_seconds"]))
            wall.append(float(record["wall_seconds"]))
    return MethodRuns(method, np.asarray(steps, dtype=np.float64), cpu, wall)


def load_all_runs(out: Path) -> dict[Method, MethodRuns]:
    found = {}
    for m in Method:
        runs = load_runs(out, m)
        if runs is not None:
            found[m] = runs
    return found


# -- formatting ------------------------------------------------------------------------------


def fmt_ci(ci: MeanCI) -> str:
    return f"{ci.mean:.0f} [{ci.low:.0f}, {ci.high:.0f}]"


def fmt_p(p: float) -> str:
    if math.isnan(p):
        return "-"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _rows(a: MethodRuns) -> list[tuple[str, int, tuple[int, int]]]:
    """(label, agent, episode range) of a comparison table: table episodes, then windows."""
    rows = []
    for agent in range(a.agents):
        for ep in TABLE_EPISODES:
            if ep <= a.episodes:
                rows.append((str(ep), agent, (ep, ep)))
        for lo, hi in windows(a.episodes):
            rows.append((f"mean {lo}-{hi}", agent, (lo, hi)))
    return rows


def comparison_markdown(a: MethodRuns, b: MethodRuns) -> str:
    """Method ``a`` against ``b``: per agent and table episode (and window), mean and 95 %
    interval of each, the difference b - a, Welch's p (raw, and Holm-adjusted over the
    table's rows) and Cohen's d (of b against a)."""
    if a.steps.shape[1:] != b.steps.shape[1:]:
        raise ResultsError(f"{a.method.value} and {b.method.value} differ in agents or episodes")
    head = (
        f"| agent | episode | {a.method.value} | {b.method.value} | difference | Welch p "
        "| Holm p | Cohen's d |"
    )
    cells = []
    for label, agent, (lo, hi) in _rows(a):
        va, vb = a.window(agent, lo, hi), b.window(agent, lo, hi)
        cells.append((label, agent, mean_ci(va), mean_ci(vb), welch_t(vb, va)))
    # NaN p-values (no variance in either arm) are left out of the family
    tested = [c[4].p for c in cells if not math.isnan(c[4].p)]
    adjusted = iter(holm_adjust(tested))
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for label, agent, ca, cb, w in cells:
        holm = math.nan if math.isnan(w.p) else next(adjusted)
        lines.append(
            f"| {agent + 1} | {label} | {fmt_ci(ca)} | {fmt_ci(cb)} | {cb.mean - ca.mean:+.0f} "
            f"| {fmt_p(w.p)} | {fmt_p(holm)} | {w.effect:+.2f} |"
        )
    lines.append("")
    lines.append(
        f"Mean steps over {a.trials} ({a.method.value}) and {b.trials} ({b.method.value}) "
        "trials with 95 % intervals; an episode is one episode's steps per trial, "
        "a mean the trial's mean over those episodes; difference and d: "
        f"{b.method.value} minus {a.method.value} (positive: {b.method.value} is slower); "
        f"Holm p: Welch's p adjusted (Holm) over the {len(tested)} rows of this table."
    )
    return "\n".join(lines) + "\n"


def runs_markdown(runs: Sequence[MethodRuns]) -> str:
    """Trials and compute time per method (CPU time of the worker, and wall time)."""
    lines = [
        "| method | trials | CPU min (total) | CPU s per trial (median) | wall min (total) |",
        "|---|---|---|---|---|",
    ]
    for r in runs:
        if r.cpu_seconds:
            lines.append(
                f"| {r.method.value} | {r.trials} | {sum(r.cpu_seconds) / 60:.1f} "
                f"| {float(np.median(r.cpu_seconds)):.1f} | {sum(r.wall_seconds) / 60:.1f} |"
            )
        else:
            lines.append(f"| {r.method.value} | {r.trials} | - | - | - |")
    return "\n".join(lines) + "\n"


# -- the sweep -------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepCell:
    point: SweepPoint
    runs: MethodRuns | None  # None: the point has not been run (fully) yet


def load_sweep_cells(out: Path, base: GoalSearchConfig, method: Method) -> list[SweepCell]:
    """Every point of the sweep in ``out`` with its trials of ``method`` (if complete)."""
    sweep, names = read_sweep_marker(out)
    points = sweep.points(base)
    if [p.name for p in points] != names:
        raise ResultsError(f"{out}: the recorded sweep points do not match the grid")
    cells = []
    for p in points:
        runs = load_runs(out / p.name, method) if (out / p.name).is_dir() else None
        cells.append(SweepCell(p, runs))
    return cells


def default_cell(cells: Sequence[SweepCell], base: GoalSearchConfig) -> SweepCell | None:
    """The point whose settings are the base config's own (our assumed values)."""
    return next((c for c in cells if c.point.config == base), None)


def sweep_markdown(cells: Sequence[SweepCell], base: GoalSearchConfig) -> str:
    """Grids (first axis down, second across) of the team's mean steps with 95 % intervals,
    early and late, each point tested against our default point (Welch, Holm-adjusted);
    then every agent's figures per point."""
    ref = default_cell(cells, base)
    done = [c for c in cells if c.runs is not None]
    if not done:
        return "(no sweep point has been run yet)\n"
    lines: list[str] = []
    assert done[0].runs is not None
    early, late = windows(done[0].runs.episodes)
    for title, (lo, hi) in (("early", early), ("late", late)):
        lines += _sweep_grid(cells, ref, title, lo, hi)
    lines += _sweep_long_table(done, ref)
    return "\n".join(lines) + "\n"


def _point_tests(
    cells: Sequence[SweepCell], ref: SweepCell | None, lo: int, hi: int
) -> dict[str, float]:
    """Holm-adjusted Welch p of each run point's team window mean against the default."""
    if ref is None or ref.runs is None:
        return {}
    base = ref.runs.window(None, lo, hi)
    others = [c for c in cells if c.runs is not None and c is not ref]
    raw = [welch_t(c.runs.window(None, lo, hi), base).p for c in others if c.runs is not None]
    return {c.point.name: p for c, p in zip(others, holm_adjust(raw), strict=True)}


def _sweep_grid(
    cells: Sequence[SweepCell], ref: SweepCell | None, title: str, lo: int, hi: int
) -> list[str]:
    axes = [(s, k) for s, k, _v in cells[0].point.settings]
    tests = _point_tests(cells, ref, lo, hi)
    lines = [
        f"Team mean steps per episode, {title} (episodes {lo}-{hi}; the three agents' mean per "
        "trial), 95 % interval; **bold**: our default; * / **: differs from the default at "
        "Holm-adjusted p < 0.05 / 0.001; -: not run.",
        "",
    ]
    if len(axes) == 2:
        rows = list(dict.fromkeys(c.point.settings[0][2] for c in cells))
        cols = list(dict.fromkeys(c.point.settings[1][2] for c in cells))
        by = {(c.point.settings[0][2], c.point.settings[1][2]): c for c in cells}
        lines.append(f"| {axes[0][1]} \\ {axes[1][1]} | " + " | ".join(map(str, cols)) + " |")
        lines.append("|---|" + "---|" * len(cols))
        for r in rows:
            cells_txt = [_grid_cell(by[(r, c)], ref, tests, lo, hi) for c in cols]
            lines.append(f"| {r} | " + " | ".join(cells_txt) + " |")
    else:
        lines.append("| point | team mean [95 % CI] |")
        lines.append("|---|---|")
        for c in cells:
            lines.append(f"| {c.point.name} | {_grid_cell(c, ref, tests, lo, hi)} |")
    lines.append("")
    return lines


def _grid_cell(
    c: SweepCell, ref: SweepCell | None, tests: dict[str, float], lo: int, hi: int
) -> str:
    if c.runs is None:
        return "-"
    text = fmt_ci(mean_ci(c.runs.window(None, lo, hi)))
    p = tests.get(c.point.name)
    if p is not None and p < 0.05:
        text += " **" if p < 0.001 else " *"
    return f"**{text}**" if c is ref else text


def _sweep_long_table(done: Sequence[SweepCell], ref: SweepCell | None) -> list[str]:
    first = done[0].runs
    assert first is not None
    n_agents = first.agents
    (e0, e1), (l0, l1) = wins = windows(first.episodes)
    head = ["point", "trials"]
    for i in range(n_agents):
        head += [f"agent {i + 1} early", f"agent {i + 1} late"]
    lines = [f"Per agent (mean steps over episodes {e0}-{e1} and {l0}-{l1}, 95 % interval):", ""]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for c in done:
        assert c.runs is not None
        cells = [f"**{c.point.name}**" if c is ref else c.point.name, str(c.runs.trials)]
        for i in range(n_agents):
            for lo, hi in wins:
                cells.append(fmt_ci(mean_ci(c.runs.window(i, lo, hi))))
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def plot_sweep(cells: Sequence[SweepCell], path: Path) -> Path | None:
    """Team mean steps (early and late) against the second axis, one line per value of the
    first, with 95 % intervals; None if the sweep is not a two-axis grid or nothing ran."""
    done = [c for c in cells if c.runs is not None]
    if not done or len(cells[0].point.settings) != 2:
        return None
    plt = pyplot()
    first = done[0].runs
    assert first is not None
    (row_key, col_key) = (cells[0].point.settings[0][1], cells[0].point.settings[1][1])
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8))
    for ax, (title, (lo, hi)) in zip(
        axes,
        (("early", windows(first.episodes)[0]), ("late", windows(first.episodes)[1])),
        strict=True,
    ):
        rows = dict.fromkeys(c.point.settings[0][2] for c in cells)
        for r in rows:
            xs, ys, errs = [], [], []
            for c in cells:
                if c.point.settings[0][2] != r or c.runs is None:
                    continue
                ci = mean_ci(c.runs.window(None, lo, hi))
                xs.append(float(c.point.settings[1][2]))
                ys.append(ci.mean)
                errs.append((ci.mean - ci.low, ci.high - ci.mean))
            if xs:
                yerr = np.array(errs).T
                ax.errorbar(xs, ys, yerr=yerr, marker="o", capsize=3, label=f"{row_key} = {r}")
        ax.set_xscale("log")
        ax.set_xlabel(col_key)
        ax.set_ylabel("team mean steps per episode")
        ax.set_title(f"{title} (episodes {lo}-{hi})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
