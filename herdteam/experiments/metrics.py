"""Metrics of a success curve (percent of cows herded per step) and across seeds.

Definitions (the paper names these but does not define them precisely; docs/results.md
repeats them):

- final success: the mean of the curve over its last ``FINAL_WINDOW`` share of steps (the
  last 500 of 50,000), so one lucky or unlucky step does not decide it;
- convergence iteration: the first step after which the curve, smoothed by a moving mean
  over ``FINAL_WINDOW`` of the steps (cows wander in and out of the corral, so the raw
  curve jitters by a cow or two), stays within ``CONVERGENCE_BAND`` percentage points of
  the final success for good;
- area under the curve (AUC): the curve's mean over all steps, in percent (the area
  divided by the number of steps, so runs of different lengths compare); Eq. 6's
  S_with / S_without are these;
- jumpstart: the mean of the curve over its first ``JUMPSTART_WINDOW`` share of steps
  (the first 5,000 of 50,000): the early performance the paper reads off its figures
  ("about 29 % with transfer and 14 % without").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import numpy.typing as npt

FINAL_WINDOW = 0.01
JUMPSTART_WINDOW = 0.10
CONVERGENCE_BAND = 2.0  # percentage points

Curve = npt.NDArray[np.floating]

# two-sided 95% Student t quantiles for n - 1 degrees of freedom (no scipy needed)
_T975 = {
    1: 12.706,
    2: 4.303,
    3: 3.182,
    4: 2.776,
    5: 2.571,
    6: 2.447,
    7: 2.365,
    8: 2.306,
    9: 2.262,
    10: 2.228,
    11: 2.201,
    12: 2.179,
    13: 2.160,
    14: 2.145,
    15: 2.131,
    16: 2.120,
    17: 2.110,
    18: 2.101,
    19: 2.093,
    20: 2.086,
    25: 2.060,
    30: 2.042,
    40: 2.021,
    60: 2.000,
}


@dataclass(frozen=True, slots=True)
class CurveMetrics:
    final: float
    convergence: int
    auc: float
    jumpstart: float
    peak: float


def _window(n: int, share: float) -> int:
    return max(1, round(n * share))


def curve_metrics(curve: Curve) -> CurveMetrics:
    """All metrics of one success curve (values in percent)."""
    c = np.asarray(curve, dtype=np.float64)
    if c.ndim != 1 or len(c) == 0:
        raise ValueError("a success curve is a non-empty 1-D array")
    n = len(c)
    final = float(c[-_window(n, FINAL_WINDOW) :].mean())
    w = _window(n, FINAL_WINDOW)
    # smooth[i] = mean of c[i:i+w], from running sums (a fixed summation order: the same
    # bits on every machine, where np.convolve's dot products go to BLAS)
    total = np.concatenate([[0.0], np.cumsum(c)])
    smooth = (total[w:] - total[:-w]) / w
    # index i of the smoothed curve stands for the window ending at step i + w - 1
    converged = convergence_step(smooth, final)
    return CurveMetrics(
        final=final,
        convergence=converged + w - 1 if converged else 0,
        auc=float(c.mean()),
        jumpstart=float(c[: _window(n, JUMPSTART_WINDOW)].mean()),
        peak=float(c.max()),
    )


def convergence_step(curve: Curve, final: float, band: float = CONVERGENCE_BAND) -> int:
    """First step from which ``|curve - final| <= band`` holds to the end."""
    outside = np.flatnonzero(np.abs(np.asarray(curve) - final) > band)
    return 0 if len(outside) == 0 else int(outside[-1]) + 1


def t975(dof: int) -> float:
    if dof <= 0:
        return math.nan
    if dof in _T975:
        return _T975[dof]
    keys = sorted(_T975)
    for lo, hi in pairwise(keys):
        if lo < dof < hi:
            return _T975[hi]
    return 1.96


@dataclass(frozen=True, slots=True)
class Estimate:
    """Mean with a 95% confidence half-width over seeds (nan width for one seed)."""

    mean: float
    ci95: float
    n: int

    def text(self, digits: int = 2) -> str:
        if self.n < 2 or math.isnan(self.ci95):
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.ci95:.{digits}f}"

    def to_json(self) -> dict[str, float | int | None]:
        return {
            "mean": self.mean,
            "ci95": None if math.isnan(self.ci95) else self.ci95,
            "n": self.n,
        }


def estimate(values: Sequence[float]) -> Estimate:
    v = np.asarray(values, dtype=np.float64)
    if len(v) == 0:
        return Estimate(math.nan, math.nan, 0)
    if len(v) == 1:
        return Estimate(float(v[0]), math.nan, 1)
    sd = float(v.std(ddof=1))
    return Estimate(float(v.mean()), t975(len(v) - 1) * sd / math.sqrt(len(v)), len(v))


def transfer_rate(auc_with: float, auc_without: float) -> float:
    """Eq. 6: (S_with - S_without) / S_without, on the areas under the curves."""
    if auc_without == 0:
        return math.inf if auc_with > 0 else 0.0
    return (auc_with - auc_without) / auc_without


def mean_band(curves: Sequence[Curve], points: int = 500) -> tuple[Curve, Curve, Curve]:
    """Down-sampled step axis, mean curve and 95% CI half-width, for plots."""
    stack = np.stack([np.asarray(c, dtype=np.float64) for c in curves])
    n = stack.shape[1]
    edges = np.linspace(0, n, min(points, n) + 1).astype(int)
    binned = np.stack([stack[:, a:b].mean(axis=1) for a, b in pairwise(edges.tolist())], axis=1)
    steps = ((edges[:-1] + edges[1:]) / 2.0).astype(np.float64)
    mean = binned.mean(axis=0)
    if len(curves) > 1:
        half = t975(len(curves) - 1) * binned.std(axis=0, ddof=1) / math.sqrt(len(curves))
    else:
        half = np.zeros_like(mean)
    return steps, mean, half
