"""Small, dependency-free statistics: the chi-square and Student t tail probabilities.

Enough for the fidelity check (Pearson's chi-square), the league's confidence intervals,
Welch's t-test and Holm's correction for many tests, without making SciPy a runtime
dependency. The special functions are the textbook series / continued-fraction evaluations
of the regularized incomplete gamma and beta functions (absolute error below 1e-12 over the
ranges used here; the tests compare them with tabulated values).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

_EPS = 1e-15
_TINY = 1e-300
_MAX_ITER = 10_000


def _gamma_series(a: float, x: float) -> float:
    """P(a, x) by its power series (good for x < a + 1)."""
    term = total = 1.0 / a
    n = a
    for _ in range(_MAX_ITER):
        n += 1.0
        term *= x / n
        total += term
        if abs(term) < abs(total) * _EPS:
            break
    return total * math.exp(-x + a * math.log(x) - math.lgamma(a))


def _gamma_fraction(a: float, x: float) -> float:
    """Q(a, x) by Lentz's continued fraction (good for x >= a + 1)."""
    b = x + 1.0 - a
    c = 1.0 / _TINY
    d = 1.0 / b
    h = d
    for i in range(1, _MAX_ITER):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = _TINY if abs(d) < _TINY else d
        c = b + an / c
        c = _TINY if abs(c) < _TINY else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            break
    return h * math.exp(-x + a * math.log(x) - math.lgamma(a))


def gamma_q(a: float, x: float) -> float:
    """The regularized upper incomplete gamma function Q(a, x) = 1 - P(a, x)."""
    if a <= 0 or x < 0:
        raise ValueError(f"gamma_q needs a > 0 and x >= 0, got a={a}, x={x}")
    if x == 0:
        return 1.0
    if x < a + 1.0:
        return max(0.0, 1.0 - _gamma_series(a, x))
    return min(1.0, _gamma_fraction(a, x))


def chi2_sf(statistic: float, df: int) -> float:
    """P(X >= statistic) for X ~ chi-square with ``df`` degrees of freedom."""
    if df <= 0:
        raise ValueError(f"chi-square needs df >= 1, got {df}")
    if statistic <= 0:
        return 1.0
    return gamma_q(df / 2.0, statistic / 2.0)


def _beta_fraction(a: float, b: float, x: float) -> float:
    """The continued fraction of the incomplete beta function (Lentz)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (_TINY if abs(d) < _TINY else d)
    h = d
    for m in range(1, _MAX_ITER):
        m2 = 2 * m
        for aa in (
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
        ):
            d = 1.0 + aa * d
            d = 1.0 / (_TINY if abs(d) < _TINY else d)
            c = 1.0 + aa / c
            c = _TINY if abs(c) < _TINY else c
            h *= d * c
        if abs(d * c - 1.0) < _EPS:
            break
    return h


def beta_inc(a: float, b: float, x: float) -> float:
    """The regularized incomplete beta function I_x(a, b)."""
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"beta_inc needs 0 <= x <= 1, got {x}")
    if x in (0.0, 1.0):
        return x
    log_front = (
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    )
    front = math.exp(log_front)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_fraction(a, b, x) / a
    return 1.0 - front * _beta_fraction(b, a, 1.0 - x) / b


def t_sf(t: float, df: float) -> float:
    """P(T >= t) for Student's t with ``df`` (possibly fractional) degrees of freedom."""
    if df <= 0:
        raise ValueError(f"t needs df > 0, got {df}")
    tail = 0.5 * beta_inc(df / 2.0, 0.5, df / (df + t * t))
    return tail if t >= 0 else 1.0 - tail


def t_quantile(p: float, df: float) -> float:
    """The t with P(T <= t) = p (bisection on :func:`t_sf`; p in (0, 1))."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"t_quantile needs 0 < p < 1, got {p}")
    lo, hi = -1e3, 1e3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if 1.0 - t_sf(mid, df) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True, slots=True)
class MeanCI:
    mean: float
    low: float
    high: float
    n: int


def mean_ci(values: Sequence[float], level: float = 0.95) -> MeanCI:
    """Mean with a Student-t confidence interval (the interval is the mean itself for n < 2)."""
    n = len(values)
    if n == 0:
        return MeanCI(math.nan, math.nan, math.nan, 0)
    mean = sum(values) / n
    if n < 2:
        return MeanCI(mean, mean, mean, n)
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    half = t_quantile(0.5 + level / 2.0, n - 1) * math.sqrt(var / n)
    return MeanCI(mean, mean - half, mean + half, n)


@dataclass(frozen=True, slots=True)
class WelchResult:
    t: float
    df: float
    p: float  # two-sided
    effect: float  # Cohen's d with the pooled standard deviation


def welch_t(a: Sequence[float], b: Sequence[float]) -> WelchResult:
    """Welch's two-sample t-test (two-sided) and Cohen's d of ``a`` against ``b``."""
    na, nb = len(a), len(b)
    if na < 2 or nb < 2:
        raise ValueError("Welch's t-test needs at least two values per sample")
    ma, mb = sum(a) / na, sum(b) / nb
    va = sum((x - ma) ** 2 for x in a) / (na - 1)
    vb = sum((x - mb) ** 2 for x in b) / (nb - 1)
    se2 = va / na + vb / nb
    pooled = math.sqrt(((na - 1) * va + (nb - 1) * vb) / (na + nb - 2))
    effect = (ma - mb) / pooled if pooled > 0 else 0.0
    if se2 == 0:
        same = ma == mb
        return WelchResult(
            0.0 if same else math.inf, float(na + nb - 2), 1.0 if same else 0.0, effect
        )
    t = (ma - mb) / math.sqrt(se2)
    df = se2**2 / ((va / na) ** 2 / (na - 1) + (vb / nb) ** 2 / (nb - 1))
    return WelchResult(t, df, min(1.0, 2.0 * t_sf(abs(t), df)), effect)


def hedges_g(a: Sequence[float], b: Sequence[float]) -> float:
    """Hedges' g of ``a`` against ``b``: Cohen's d (pooled SD) with the small-sample
    correction J = 1 - 3 / (4 (na + nb) - 9) (it shrinks d by 8 % at ten per group)."""
    d = welch_t(a, b).effect
    return d * (1.0 - 3.0 / (4.0 * (len(a) + len(b)) - 9.0))


def welch_diff_ci(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> MeanCI:
    """The difference of means ``a - b`` with its Welch (unequal variances) interval."""
    res = welch_t(a, b)
    diff = sum(a) / len(a) - sum(b) / len(b)
    if res.t == 0.0 or math.isinf(res.t):
        return MeanCI(diff, diff, diff, len(a) + len(b))
    half = t_quantile(0.5 + level / 2.0, res.df) * abs(diff / res.t)
    return MeanCI(diff, diff - half, diff + half, len(a) + len(b))


def paired_t(a: Sequence[float], b: Sequence[float]) -> float:
    """The two-sided p of the paired t-test of ``a`` against ``b`` (same seeds, so the
    map's difficulty cancels); 1.0 or 0.0 where every difference is the same."""
    if len(a) != len(b) or len(a) < 2:
        raise ValueError("a paired t-test needs two or more pairs")
    d = [x - y for x, y in zip(a, b, strict=True)]
    n = len(d)
    mean = sum(d) / n
    var = sum((x - mean) ** 2 for x in d) / (n - 1)
    if var == 0:
        return 1.0 if mean == 0 else 0.0
    t = mean / math.sqrt(var / n)
    return min(1.0, 2.0 * t_sf(abs(t), n - 1))


def holm_adjust(pvalues: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (same order): reject where adjusted p < alpha."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


__all__ = [
    "MeanCI",
    "WelchResult",
    "beta_inc",
    "chi2_sf",
    "gamma_q",
    "hedges_g",
    "holm_adjust",
    "mean_ci",
    "paired_t",
    "t_quantile",
    "t_sf",
    "welch_diff_ci",
    "welch_t",
]
