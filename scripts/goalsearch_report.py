"""Fill the generated blocks of docs/goalsearch.md from the goal-search result folders.

    python scripts/goalsearch_report.py [--main runs/goalsearch] [--sweep runs/goalsearch-sweep]

Blocks (between ``<!-- BEGIN name -->`` and ``<!-- END name -->``; the rest of the document
is hand-written): ``goalsearch-tables`` (Tables 4-6), ``goalsearch-sharing`` (each method
against its no-sharing twin), ``goalsearch-ablations`` ([2] without replay, without
sharing), ``goalsearch-sweep`` (the D_th x K grid), ``goalsearch-runs`` (trials and compute
time per method) and ``goalsearch-sweep-runs`` (the same per sweep point). A block whose
results are missing says so instead of failing; without the ``--main`` folder the method
blocks are left as they are (a rerun of the sweep alone keeps the methods' figures).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import replace_block
from _machine import machine

from herdteam.experiments.goalsearch.configfile import load_config
from herdteam.experiments.goalsearch.methods import Method
from herdteam.experiments.goalsearch.plots import FIGURE_GROUPS, tables_markdown
from herdteam.experiments.goalsearch.report import (
    MethodRuns,
    SweepCell,
    comparison_markdown,
    load_all_runs,
    load_sweep_cells,
    plot_sweep,
    runs_markdown,
    sweep_markdown,
)
from herdteam.experiments.goalsearch.runner import load_summaries

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "goalsearch.md"
BASE_CONFIGS = (ROOT / "configs/goalsearch-fig15.toml", ROOT / "configs/goalsearch-ref2.toml")
SHARING = (
    (Method.PROPOSED_FAITHFUL, Method.INDEPENDENT_FAITHFUL),
    (Method.PROPOSED, Method.INDEPENDENT),
)
ABLATIONS = ((Method.REF2, Method.REF2_NO_REPLAY), (Method.REF2, Method.REF2_NO_SHARING))


def pairs_markdown(runs: dict[Method, MethodRuns], pairs: tuple[tuple[Method, Method], ...]) -> str:
    parts = []
    for a, b in pairs:
        title = f"**{a.value} vs {b.value}** ({a.label} / {b.label})"
        if a in runs and b in runs:
            parts.append(f"{title}\n\n{comparison_markdown(runs[a], runs[b])}")
        else:
            missing = ", ".join(m.value for m in (a, b) if m not in runs)
            parts.append(f"{title}: not run yet ({missing}).\n")
    return "\n".join(parts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--main", type=Path, default=ROOT / "runs/goalsearch")
    ap.add_argument("--sweep", type=Path, default=ROOT / "runs/goalsearch-sweep")
    ap.add_argument("--doc", type=Path, default=DOC, help="the document to update")
    ap.add_argument(
        "--no-figures", dest="figures", action="store_false", help="do not draw the sweep figure"
    )
    args = ap.parse_args()
    doc = args.doc
    text = doc.read_text(encoding="utf-8")
    if args.main.is_dir():
        text = _method_blocks(text, args.main, str(doc))
    else:
        # e.g. only the sweep was rerun: the methods' figures stay as they were
        print(
            f"{args.main}: no such folder; goalsearch-tables, -sharing, -ablations and "
            "-runs left as they are",
            file=sys.stderr,
        )
    base = load_config(*BASE_CONFIGS)
    sweep_runs: list[MethodRuns] = []
    if (args.sweep / "sweep.json").exists():
        cells = load_sweep_cells(args.sweep, base, Method.REF2)
        sweep_text = sweep_markdown(cells, base)
        figure = _sweep_figure(cells, doc.parent / "figures") if args.figures else None
        if figure is not None:
            sweep_text += f"\n![sweep](figures/{figure.name})\n"
        done = sum(c.runs is not None for c in cells)
        sweep_text += f"\nPoints run: {done} of {len(cells)}.\n"
        sweep_runs = [c.runs for c in cells if c.runs is not None]
        names = [c.point.name for c in cells if c.runs is not None]
    else:
        sweep_text = "(the sweep has not been run yet)\n"
        names = []
    text = replace_block(text, "goalsearch-sweep", sweep_text, str(doc))
    point_text = "(no sweep point has been run yet)\n"
    if sweep_runs:
        point_text = "Sweep points (method ref2):\n\n" + _point_times(names, sweep_runs)
        point_text += f"\nMachine: {machine()}.\n"
    text = replace_block(text, "goalsearch-sweep-runs", point_text, str(doc))
    doc.write_text(text, encoding="utf-8")
    print(f"updated {doc}")
    return 0


def _method_blocks(text: str, main: Path, doc: str) -> str:
    """Tables 4-6, the sharing and ablation comparisons and the runs of the methods."""
    runs = load_all_runs(main)
    summaries = load_summaries(main)
    main_methods = {m: s for m, s in summaries.items() if m in FIGURE_GROUPS[0][1]}
    if len(main_methods) == len(FIGURE_GROUPS[0][1]):
        text = replace_block(text, "goalsearch-tables", tables_markdown(main_methods), doc)
    else:
        # Tables 4-6 compare the paper's four methods: a folder with only some of them
        # (e.g. a run still going) leaves the block as it is rather than dropping columns.
        missing = ", ".join(m.value for m in FIGURE_GROUPS[0][1] if m not in main_methods)
        print(f"goalsearch-tables left as it is: no results for {missing}", file=sys.stderr)
    text = replace_block(text, "goalsearch-sharing", pairs_markdown(runs, SHARING), doc)
    text = replace_block(text, "goalsearch-ablations", pairs_markdown(runs, ABLATIONS), doc)
    time_text = runs_markdown(list(runs.values())) + f"\nMachine: {machine()}.\n"
    return replace_block(text, "goalsearch-runs", time_text, doc)


def _sweep_figure(cells: list[SweepCell], folder: Path) -> Path | None:
    folder.mkdir(parents=True, exist_ok=True)
    return plot_sweep(cells, folder / "goalsearch-sweep.png")


def _point_times(names: list[str], runs: list[MethodRuns]) -> str:
    table = runs_markdown(runs).splitlines()
    out = [table[0].replace("| method |", "| point |"), table[1]]
    for name, line in zip(names, table[2:], strict=True):
        out.append(line.replace("| ref2 |", f"| {name} |", 1))
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    sys.exit(main())
