"""A replication table of a transfer study: the statistics over a later range of seeds only.

    python scripts/transfer_replication.py runs/transfer-study --from 10 --to 20

For a study extended with ``--seeds 20 --resume`` after its first ten seeds were seen:
seeds 10-19 alone are a test the first ten did not choose. Prints, per cell whose arms have
every seed of the range, AUC per arm (mean [95 % CI]) and, per sharing arm, the difference
with its Welch interval, Welch's p, the paired p and Hedges' g, as Markdown.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from herdteam.experiments.transfer.design import Arm, load_design
from herdteam.experiments.transfer.study import cell_values
from herdteam.stats import hedges_g, mean_ci, paired_t, welch_diff_ci, welch_t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--from", dest="first", type=int, default=10)
    ap.add_argument("--to", dest="end", type=int, default=20, help="one past the last seed")
    ap.add_argument("--metric", default="auc", choices=("auc", "final"))
    args = ap.parse_args()
    design = load_design().with_overrides(seeds=args.end)
    want = list(range(args.first, args.end))
    sharing = [a for a in design.arms if a is not Arm.OFF]
    print(f"Seeds {args.first}-{args.end - 1}, {args.metric}:\n")
    head = ["cell", "steps", *(a.value for a in design.arms)]
    head += [f"{a.value} − off" for a in sharing]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for cell in design.cells():
        values = {}
        for arm in design.arms:
            v = cell_values(design, args.folder, cell, arm)
            by_seed = dict(zip(v["seed"], v[args.metric], strict=True))
            if not all(s in by_seed for s in want):
                break
            values[arm] = [by_seed[s] for s in want]
        else:
            row = [cell.label(), str(cell.setting.steps)]
            for arm in design.arms:
                ci = mean_ci(values[arm])
                row.append(f"{ci.mean:.2f} [{ci.low:.2f}, {ci.high:.2f}]")
            off = values[Arm.OFF]
            for arm in sharing:
                d = welch_diff_ci(values[arm], off)
                row.append(
                    f"{d.mean:+.2f} [{d.low:+.2f}, {d.high:+.2f}]; p "
                    f"{welch_t(values[arm], off).p:.3f}, paired p "
                    f"{paired_t(values[arm], off):.3f}, g {hedges_g(values[arm], off):+.2f}"
                )
            print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
