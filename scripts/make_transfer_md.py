"""Fill the generated blocks of docs/transfer.md from a transfer-study folder; copy its figures.

    python scripts/make_transfer_md.py runs/transfer-study [--extension runs/transfer-extension]
        [--paper-budget runs/transfer-50k] [--corral runs/transfer-corral]

Only the parts between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` are replaced:
``transfer-tables`` (the study's tables), ``transfer-runs`` (games, seeds, core-seconds,
the machine) and ``transfer-figures``; with ``--extension`` (a second study folder, e.g.
configs/transfer-extension.toml's), the same three blocks named ``transfer-extension-*``;
with ``--paper-budget`` (configs/transfer-50k.toml's folder), ``transfer-50k-*``; with
``--corral`` (configs/transfer-corral.toml's), ``transfer-corral-*``.
Any folder may be given alone (``-`` for the first). The rest of the page is written by
hand.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import replace_block
from _machine import machine

from herdteam.experiments.transfer.report import study_markdown

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "transfer.md"
FIGURES = ROOT / "docs" / "figures"


def runs_block(folder: Path, results: dict[str, object]) -> str:
    timing = json.loads((folder / "timing.json").read_text())
    cells = results["cells"]
    assert isinstance(cells, list)
    complete = [c["key"] for c in cells if min(a["auc"]["n"] for a in c["arms"].values()) > 0]
    commits = sorted(
        {json.loads(p.read_text()).get("commit") or "?" for p in folder.rglob("seed*.json")}
    )
    return (
        f"{timing['games']} games, {timing['steps']:,} steps, "
        f"{timing['seconds'] / 60:.0f} minutes of game time summed over the workers (on a "
        f"machine shared with other work); machine: {machine()}; commit(s) "
        f"{', '.join(commits)}. Cells with results: {', '.join(complete)}."
    )


def fill(text: str, folder: Path, prefix: str) -> str:
    """The ``prefix``-tables, -runs and -figures blocks from one study folder; its figures
    are copied to docs/figures/ renamed ``prefix``-*.png."""
    try:
        results = json.loads((folder / "results.json").read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"{folder}: no readable results.json ({exc})") from None
    text = replace_block(text, f"{prefix}-tables", study_markdown(results), "docs/transfer.md")
    text = replace_block(text, f"{prefix}-runs", runs_block(folder, results), "docs/transfer.md")
    figures = []
    for png in sorted(folder.glob("transfer-*.png")):
        name = prefix + png.name.removeprefix("transfer")
        FIGURES.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(png, FIGURES / name)
        figures.append(f"![{Path(name).stem}](figures/{name})")
    body = "\n\n".join(figures) or "(no figures yet)"
    return replace_block(text, f"{prefix}-figures", body, "docs/transfer.md")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", help="a transfer-study --out folder ('-': only --extension)")
    ap.add_argument("--extension", type=Path, help="the extension study's --out folder")
    ap.add_argument("--paper-budget", type=Path, help="the 50,000-step study's --out folder")
    ap.add_argument("--corral", type=Path, help="the corral-north-east study's --out folder")
    args = ap.parse_args()
    text = DOC.read_text(encoding="utf-8")
    if args.folder != "-":
        text = fill(text, Path(args.folder), "transfer")
    if args.extension is not None:
        text = fill(text, args.extension, "transfer-extension")
    if args.paper_budget is not None:
        text = fill(text, args.paper_budget, "transfer-50k")
    if args.corral is not None:
        text = fill(text, args.corral, "transfer-corral")
    DOC.write_text(text, encoding="utf-8")
    print(f"updated {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
