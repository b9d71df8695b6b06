#!/usr/bin/env python3
"""Are two codes' herding results the same in distribution? (issue 21, item 3)

Reads two ``herdteam experiment herding`` folders of the same conditions and seeds, one
made by the code before a change and one after (``--old`` and ``--new``), and compares
them condition by condition:

- the success curves: at every checkpoint (every ``--every`` steps) each code's mean over
  the seeds with its 95 % interval (Student t); the curves are *inside each other's
  interval* when at every checkpoint each mean lies in the other code's interval;
- whether the two intervals overlap at every checkpoint;
- one test of the whole curves: the largest Welch t over the checkpoints, against the
  same statistic with the seeds' code labels permuted (``--permutations``, a fixed seed):
  a family-wise p-value for "the curves differ at some checkpoint", which the pointwise
  columns are not (at 50 checkpoints some leave an interval by chance);
- the final success and the AUC (mean success over the game): means, 95 % intervals,
  Welch's t-test.

Prints a Markdown table (``--out FILE`` writes it too) and exits 1 when some condition
fails the gate (0 otherwise), so it can gate a change: ``--gate permutation`` (the
default: the whole-curve test's p below 0.05), ``overlap`` or ``inside`` (the pointwise
columns at every checkpoint).
``--control`` adds each code against itself (the first half of its seeds against the
second), the yardstick for how often two sets of seeds of one code leave each other's
intervals by chance::

    python scripts/equivalence.py --old runs/equiv-old --new runs/equiv-new --out eq.md
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from herdteam.experiments.herding import load_curve
from herdteam.experiments.metrics import curve_metrics
from herdteam.stats import mean_ci, welch_t


def _runs(folder: Path) -> dict[str, dict[int, Path]]:
    """condition -> seed -> the seed's json, for every finished game in ``folder``."""
    out: dict[str, dict[int, Path]] = {}
    for path in sorted(folder.glob("*/seed*.json")):
        settings = json.loads(path.read_text()).get("settings", {})
        out.setdefault(path.parent.name, {})[int(settings["seed"])] = path
    return out


def _band(
    curves: list[np.ndarray], points: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    values = np.stack([c[points] for c in curves])  # (seeds, checkpoints)
    cis = [mean_ci(values[:, j].tolist()) for j in range(values.shape[1])]
    return (
        np.array([c.mean for c in cis]),
        np.array([c.low for c in cis]),
        np.array([c.high for c in cis]),
    )


Curves = dict[str, dict[int, np.ndarray]]  # condition -> seed -> success curve
GATES = ("permutation", "overlap", "inside")
ALPHA = 0.05


def _max_t(a: np.ndarray, b: np.ndarray) -> float:
    """The largest |Welch t| over the checkpoints (columns) of two (seeds, checkpoints)
    samples; a checkpoint where both samples are constant counts 0."""
    se = np.sqrt(a.var(axis=0, ddof=1) / len(a) + b.var(axis=0, ddof=1) / len(b))
    diff = np.abs(a.mean(axis=0) - b.mean(axis=0))
    t = np.where(se > 0, diff / np.where(se > 0, se, 1.0), np.where(diff > 0, np.inf, 0.0))
    return float(t.max()) if t.size else 0.0


def permutation_p(a: np.ndarray, b: np.ndarray, permutations: int, seed: int = 21) -> float:
    """The whole-curve test's p: the share of code-label permutations of the pooled seeds
    whose largest |Welch t| is at least the observed one (the observed labelling counts)."""
    observed = _max_t(a, b)
    pooled = np.concatenate([a, b])
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(permutations):
        order = rng.permutation(len(pooled))
        hits += _max_t(pooled[order[: len(a)]], pooled[order[len(a) :]]) >= observed
    return (1 + hits) / (1 + permutations)


def _curves(folder: Path) -> Curves:
    return {
        cond: {seed: load_curve(folder, cond, seed) for seed in seeds}
        for cond, seeds in _runs(folder).items()
    }


def _halves(curves: Curves) -> tuple[Curves, Curves]:
    """Each condition's seeds split in two (the first half, the second): the same code
    against itself, the control for how far two sets of seeds differ by chance."""
    first: Curves = {}
    second: Curves = {}
    for cond, by_seed in curves.items():
        seeds = sorted(by_seed)
        k = len(seeds) // 2
        first[cond] = {i: by_seed[s] for i, s in enumerate(seeds[:k])}
        second[cond] = {i: by_seed[s] for i, s in enumerate(seeds[k : 2 * k])}
    return first, second


def compare_curves(
    a: Curves, b: Curves, every: int, gate: str = "permutation", permutations: int = 2000
) -> tuple[str, bool]:
    """The table of conditions present in both, on the seeds both have; and whether every
    condition passes ``gate``."""
    lines = [
        "| condition | seeds | final success (old / new, 95 % CI) | Welch p | "
        "AUC (old / new) | Welch p | curves inside each other's 95 % CI | "
        "95 % CIs overlap | whole-curve permutation p (max t) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ok = True
    for cond in sorted(set(a) & set(b)):
        seeds = sorted(set(a[cond]) & set(b[cond]))
        if len(seeds) < 2:
            continue
        ca = [a[cond][s] for s in seeds]
        cb = [b[cond][s] for s in seeds]
        n = min(len(c) for c in ca + cb)
        points = np.arange(every - 1, n, every)
        ma, la, ha = _band(ca, points)
        mb, lb, hb = _band(cb, points)
        each = (ma >= lb) & (ma <= hb) & (mb >= la) & (mb <= ha)
        inside = bool(each.all())
        meet = (la <= hb) & (lb <= ha)
        p_curve = permutation_p(
            np.stack([c[points] for c in ca]), np.stack([c[points] for c in cb]), permutations
        )
        ok &= {"inside": inside, "overlap": bool(meet.all()), "permutation": p_curve >= ALPHA}[
            gate
        ]
        fa = [curve_metrics(c[:n]).final for c in ca]
        fb = [curve_metrics(c[:n]).final for c in cb]
        ua = [float(c[:n].mean()) for c in ca]
        ub = [float(c[:n].mean()) for c in cb]
        fa_ci, fb_ci = mean_ci(fa), mean_ci(fb)
        lines.append(
            f"| {cond} | {len(seeds)} | {fa_ci.mean:.1f} [{fa_ci.low:.1f}, {fa_ci.high:.1f}] / "
            f"{fb_ci.mean:.1f} [{fb_ci.low:.1f}, {fb_ci.high:.1f}] | {welch_t(fa, fb).p:.2f} | "
            f"{np.mean(ua):.1f} / {np.mean(ub):.1f} | {welch_t(ua, ub).p:.2f} | "
            + ("yes" if inside else f"no ({int((~each).sum())} of {len(points)} checkpoints)")
            + " | "
            + ("yes" if meet.all() else f"no ({int((~meet).sum())} of {len(points)})")
            + f" | {p_curve:.3f} |"
        )
    return "\n".join(lines) + "\n", ok


def compare(
    old: Path, new: Path, every: int, gate: str = "permutation", permutations: int = 2000
) -> tuple[str, bool]:
    return compare_curves(_curves(old), _curves(new), every, gate, permutations)


def controls(old: Path, new: Path, every: int, permutations: int = 2000) -> str:
    """Each code against itself: its first half of the seeds ("old" columns) against its
    second half ("new" columns)."""
    out = []
    for label, folder in (("old", old), ("new", new)):
        text, _ = compare_curves(*_halves(_curves(folder)), every, permutations=permutations)
        out.append(f"The {label} code, seeds of its first half against its second half:\n\n{text}")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, required=True, help="results of the code before")
    ap.add_argument("--new", type=Path, required=True, help="results of the code after")
    ap.add_argument("--every", type=int, default=1000, help="checkpoint spacing in steps")
    ap.add_argument("--out", type=Path, help="also write the table here")
    ap.add_argument(
        "--control", action="store_true",
        help="also each code against itself (half its seeds against the other half)",
    )
    ap.add_argument(
        "--gate", choices=GATES, default="permutation",
        help="what fails a condition (default: the whole-curve permutation p < 0.05)",
    )
    ap.add_argument(
        "--permutations", type=int, default=2000, help="label permutations of the curve test"
    )
    args = ap.parse_args()
    if args.permutations < 1:
        print("equivalence: --permutations must be at least 1", file=sys.stderr)
        return 2
    for folder in (args.old, args.new):
        if not folder.is_dir():
            print(f"equivalence: {folder}: no such results folder", file=sys.stderr)
            return 2
    text, ok = compare(args.old, args.new, args.every, args.gate, args.permutations)
    if args.control:
        text += "\n" + controls(args.old, args.new, args.every, args.permutations)
    print(text, end="")
    if args.out is not None:
        args.out.write_text(text)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
