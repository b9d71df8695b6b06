"""Fill the generated blocks of docs/results.md from experiment folders; copy the figures.

    python scripts/make_results_md.py --herding runs/protocol2008 [--goalsearch runs/goalsearch]
        [--table herding-tuned=runs/tuned] [--table herding-massim2011=runs/table3]

docs/results.md keeps its hand-written text; only the parts between
``<!-- BEGIN name -->`` and ``<!-- END name -->`` markers are replaced:
``herding-table`` (Table 3, jumpstart, Eq. 6), ``herding-figures``, ``herding-runs`` (how
many seeds and steps, the machine, steps per second) and ``goalsearch-tables``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import replace_block as _replace_block
from _machine import machine

from herdteam.experiments.compare import load_results, table3_markdown

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "results.md"
FIGURES = ROOT / "docs" / "figures"


def replace_block(text: str, name: str, body: str) -> str:
    return _replace_block(text, name, body, "docs/results.md")


def herding_blocks(folder: Path) -> dict[str, str]:
    data = load_results(folder)
    figures = []
    for png in sorted(folder.glob("fig*.png")):
        FIGURES.mkdir(parents=True, exist_ok=True)
        target = FIGURES / f"herding-{png.name}"
        shutil.copyfile(png, target)
        figures.append(f"![{png.stem}](figures/{target.name})")
    conds = data["conditions"]
    rows = [
        "| condition | seeds | state-space size | steps/s per game (median) |",
        "|---|---|---|---|",
    ]
    for _key, entry in sorted(conds.items()):
        rate = entry.get("steps_per_second_median")
        rows.append(
            f"| {entry['label']} | {len(entry['seeds'])} | {entry['state_space_size']} "
            f"| {rate:.0f} |"
            if rate
            else f"| {entry['label']} | {len(entry['seeds'])} | {entry['state_space_size']} | - |"
        )
    runs = f"{data['steps']} steps per game; machine: {machine()}.\n\n" + "\n".join(rows)
    return {
        "herding-table": table3_markdown(data),
        "herding-figures": "\n\n".join(figures) or "(no figures yet)",
        "herding-runs": runs,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--herding", type=Path, help="a herding experiment folder")
    ap.add_argument("--goalsearch", type=Path, help="a goal-search experiment folder")
    ap.add_argument(
        "--table",
        action="append",
        default=[],
        metavar="BLOCK=DIR",
        help="write the Table 3 layout of herding folder DIR into block BLOCK (repeatable)",
    )
    args = ap.parse_args()
    text = DOC.read_text(encoding="utf-8")
    if args.herding is not None:
        for name, body in herding_blocks(args.herding).items():
            text = replace_block(text, name, body)
    for spec in args.table:
        block, _, folder = spec.partition("=")
        text = replace_block(text, block, table3_markdown(load_results(Path(folder))))
    if args.goalsearch is not None:
        tables = args.goalsearch / "goalsearch-tables.md"
        if tables.exists():
            text = replace_block(text, "goalsearch-tables", tables.read_text(encoding="utf-8"))
        for png in sorted(args.goalsearch.glob("goalsearch-*.png")):
            FIGURES.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(png, FIGURES / png.name)
    DOC.write_text(text, encoding="utf-8")
    print(f"updated {DOC}")
    summary = {"herding": str(args.herding), "goalsearch": str(args.goalsearch)}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
