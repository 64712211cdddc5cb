"""Time-series statistics (pymbar) on series with known correlation."""

from __future__ import annotations

import numpy as np
import pytest

from vrheo.errors import ConfigError
from vrheo.measure.statistics import (
    MeanWithError,
    agree_within,
    detect_equilibration,
    mean_with_error,
    ratio_of,
    statistical_inefficiency,
)


def ar1(rng, n, phi, mean=0.0):
    e = rng.standard_normal(n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1 - phi**2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x + mean


def test_statistical_inefficiency_of_ar1(rng):
    phi = 0.8
    x = ar1(rng, 40000, phi)
    g = statistical_inefficiency(x)
    assert g == pytest.approx((1 + phi) / (1 - phi), rel=0.15)
    assert statistical_inefficiency(rng.standard_normal(20000)) < 1.2


def test_sem_covers_true_mean_at_the_right_rate(rng):
    # 200 independent AR(1) runs: the 1-sigma interval covers ~68 %
    phi = 0.7
    hits = 0
    for _ in range(200):
        m = mean_with_error(ar1(rng, 2000, phi, mean=5.0), equilibrate=False)
        hits += abs(m.mean - 5.0) <= m.sem
    assert 0.58 <= hits / 200 <= 0.78


def test_equilibration_is_detected(rng):
    x = ar1(rng, 5000, 0.5)
    x[:300] += 20.0 * np.exp(-np.arange(300) / 40.0)
    t0, g, n_eff = detect_equilibration(x)
    assert 50 <= t0 <= 400
    m = mean_with_error(x)
    assert m.t0 == t0
    assert abs(m.mean) < 4 * m.sem


def test_constant_series_and_errors():
    m = mean_with_error(np.full(10, 2.5))
    assert (m.mean, m.sem, m.g) == (2.5, 0.0, 1.0)
    with pytest.raises(ConfigError, match="series"):
        mean_with_error(np.array([]))
    with pytest.raises(ConfigError, match="t0"):
        mean_with_error(np.ones(5), t0=7)


def test_ratio_and_agreement():
    a = MeanWithError(12.0, 0.3)
    b = MeanWithError(3.0, 0.06)
    r = ratio_of(a, b)
    assert r.mean == pytest.approx(4.0)
    assert r.sem == pytest.approx(4.0 * np.hypot(0.3 / 12, 0.06 / 3))
    assert agree_within(MeanWithError(1.0, 0.1), MeanWithError(1.2, 0.1), 2.0)
    assert not agree_within(MeanWithError(1.0, 0.1), MeanWithError(1.5, 0.1), 2.0)
    assert MeanWithError(3.0, 0.1).covers(3.15)
    assert not MeanWithError(3.0, 0.1).covers(3.25)


def test_equilibration_cap_and_short_series_warning(rng):
    # a slowly decaying series only ~5 correlation times long
    x = ar1(rng, 500, 0.99)
    m = mean_with_error(x, max_discard=0.5, min_n_eff=0.0)
    assert m.t0 <= 250
    with pytest.warns(RuntimeWarning, match="unreliable"):
        mean_with_error(x, equilibrate=False, min_n_eff=50.0)
