"""herdteam.stats against SciPy's reference implementations and textbook values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from herdteam.stats import beta_inc, chi2_sf, gamma_q, mean_ci, t_quantile, t_sf, welch_t

scipy_stats = pytest.importorskip("scipy.stats", reason="SciPy (the test extra) checks the values")


def test_textbook_values() -> None:
    assert chi2_sf(3.841458820694124, 1) == pytest.approx(0.05, abs=1e-12)
    assert chi2_sf(18.307038053275146, 10) == pytest.approx(0.05, abs=1e-12)
    assert t_quantile(0.975, 10) == pytest.approx(2.228138851986274, abs=1e-9)
    assert chi2_sf(0.0, 3) == 1.0 and gamma_q(2.0, 0.0) == 1.0


@pytest.mark.parametrize("seed", range(4))
def test_tails_match_scipy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(50):
        df = int(rng.integers(1, 300))
        x = float(rng.gamma(df / 2.0, 2.0) * rng.uniform(0.3, 2.0))
        assert chi2_sf(x, df) == pytest.approx(scipy_stats.chi2.sf(x, df), rel=1e-8, abs=1e-14)
        tdf = float(rng.uniform(1.0, 200.0))
        t = float(rng.normal() * 4)
        assert t_sf(t, tdf) == pytest.approx(scipy_stats.t.sf(t, tdf), rel=1e-8, abs=1e-14)
        a_, b_ = (float(v) for v in rng.uniform(0.2, 20.0, 2))
        u = float(rng.random())
        assert beta_inc(a_, b_, u) == pytest.approx(scipy_stats.beta.cdf(u, a_, b_), abs=1e-12)


def test_mean_ci_and_welch_match_scipy() -> None:
    rng = np.random.default_rng(7)
    a, b = rng.normal(10, 2, 12).tolist(), rng.normal(11.5, 3, 9).tolist()
    ci = mean_ci(a)
    lo, hi = scipy_stats.t.interval(0.95, len(a) - 1, loc=np.mean(a), scale=scipy_stats.sem(a))
    assert (ci.low, ci.high) == pytest.approx((lo, hi), abs=1e-9)
    w = welch_t(a, b)
    ref = scipy_stats.ttest_ind(a, b, equal_var=False)
    assert w.t == pytest.approx(ref.statistic, rel=1e-10)
    assert w.p == pytest.approx(ref.pvalue, rel=1e-8)
    assert math.isfinite(w.effect) and (w.effect > 0) == (w.t > 0)


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError):
        chi2_sf(1.0, 0)
    with pytest.raises(ValueError):
        welch_t([1.0], [2.0, 3.0])
    assert mean_ci([]).n == 0 and mean_ci([3.0]).low == 3.0
