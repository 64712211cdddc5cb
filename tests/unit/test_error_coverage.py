"""Coverage of the error bars: does 1 sigma hold the truth 68 % of the time?

Each estimator is run over many independent seeds of a cheap case whose true
value is known exactly, and ``z = (estimate - truth) / sem`` is collected. An
error bar means what it says when the fraction with ``|z| < 1`` is
``erf(1/sqrt 2) = 0.683`` within its binomial sampling error (3 sigma of
``sqrt(p (1 - p) / n_seeds)``) and the variance of ``z`` about the truth,
``<z^2>``, is 1 within ``VAR_TOL`` (for exact sems 1000 seeds scatter it by
0.045; an error bar that is itself estimated from ``nu`` degrees of freedom
raises it by ``2/(nu - 2)``).

Cases: AR(1) series (sampled Ornstein-Uhlenbeck) of exponential correlation
time ``tau`` samples, and the sum of a fast and a slow, weaker AR(1) (a stress
series with a slow tail), for ``vrheo.measure.statistics.mean_with_error`` and
its three ``method``s; a synthetic velocity field fed to
``vrheo.flow.metrics.FlowFieldSampler`` (jackknife error of the fitted
gradient); synthetic transverse currents with a known decay rate for
``vrheo.measure.correlation.transverse_viscosity`` (jackknife over blocks);
``ratio_of`` / ``difference_of``. Seeds are fixed, so every test is
deterministic. The numbers are in docs/validation.md, "Error bars: coverage of
the estimators" (the larger sweep: ``tests/physics/test_error_coverage.py``).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.signal import lfilter
from scipy.stats import t as student_t

from vrheo.flow.domain import FlowDomain
from vrheo.flow.fields import simple_shear
from vrheo.flow.metrics import FlowFieldSampler
from vrheo.measure.correlation import transverse_viscosity
from vrheo.measure.statistics import (
    MeanWithError,
    difference_of,
    mean_with_error,
    ratio_of,
)

#: probability of |z| < 1 for a standard normal z
P1 = math.erf(1.0 / math.sqrt(2.0))
#: seeds per case: the cheap series cases and the samplers
N_SEEDS = 1000
N_SAMPLER_SEEDS = 400
#: accepted |var(z) - 1|
VAR_TOL = 0.3
#: true mean of the synthetic series
MU = 2.5
#: seed entropy of this file (the slow sweep uses another)
SEED = 20240611


# -- synthetic series ----------------------------------------------------------------
def ar1(seed, shape: tuple[int, ...], tau: float) -> np.ndarray:
    """Unit-variance stationary AR(1), ``rho(t) = exp(-t/tau)``, along axis -1."""
    rng = np.random.default_rng(seed)
    phi = math.exp(-1.0 / tau)
    e = rng.standard_normal(shape)
    x = np.empty_like(e)
    x[..., 0] = e[..., 0] / math.sqrt(1.0 - phi * phi)
    x[..., 1:], _ = lfilter(
        [1.0], [1.0, -phi], e[..., 1:], axis=-1, zi=phi * x[..., :1]
    )
    return x * math.sqrt(1.0 - phi * phi)


def var_of_mean_ar1(n: int, tau: float) -> float:
    """Exact variance of the mean of ``n`` samples of the unit AR(1)."""
    phi = math.exp(-1.0 / tau)
    k = np.arange(1, n)
    return float((1.0 + 2.0 * np.sum((1.0 - k / n) * phi**k)) / n)


def ar1_case(seed, n_series: int, n: int, tau: float):
    """``(series, exact sem, n / g)`` of ``MU`` + unit AR(1)."""
    v = var_of_mean_ar1(n, tau)
    return MU + ar1(seed, (n_series, n), tau), math.sqrt(v), 1.0 / v


def two_scale_case(seed, n_series: int, n: int, tau_f: float, tau_s: float, w: float):
    """``MU`` + unit AR(1) of ``tau_f`` + an AR(1) of ``tau_s`` and variance ``w``.

    Returns ``(series, exact sem, n / g_slow)``: the samples per independent
    sample of the slow part, ``g_slow ~ 2 tau_s``.
    """
    s = np.random.SeedSequence(seed).spawn(2)
    x = ar1(s[0], (n_series, n), tau_f) + math.sqrt(w) * ar1(s[1], (n_series, n), tau_s)
    v = var_of_mean_ar1(n, tau_f) + w * var_of_mean_ar1(n, tau_s)
    return MU + x, math.sqrt(v), n / (2.0 * tau_s)


# -- coverage ------------------------------------------------------------------------
def band(n_seeds: int, p: float = P1) -> float:
    """3 sigma of a binomial fraction."""
    return 3.0 * math.sqrt(p * (1.0 - p) / n_seeds)


def coverage(z: np.ndarray) -> tuple[float, float]:
    """``(fraction with |z| < 1, <z^2>)``."""
    z = np.asarray(z, dtype=np.float64)
    return float(np.mean(np.abs(z) < 1.0)), float(np.mean(z * z))


def z_of_series(X: np.ndarray, method: str) -> np.ndarray:
    """``(mean - MU)/sem`` of every row by ``mean_with_error(method=...)``."""
    out = np.empty(X.shape[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for i, x in enumerate(X):
            m = mean_with_error(x, equilibrate=False, method=method)
            out[i] = (m.mean - MU) / m.sem
    return out


def report(label: str, z: np.ndarray) -> tuple[float, float]:
    f, v = coverage(z)
    print(f"{label}: |z|<1 {f:.3f} +- {band(len(z)) / 3:.3f}, <z^2> {v:.2f}")
    return f, v


def assert_nominal(label: str, z: np.ndarray) -> None:
    f, v = report(label, z)
    assert abs(f - P1) <= band(len(z)), f"{label}: |z|<1 in {f:.3f}"
    assert abs(v - 1.0) <= VAR_TOL, f"{label}: <z^2> = {v:.2f}"


def assert_optimistic(label: str, z: np.ndarray) -> None:
    f, v = report(label, z)
    assert f < P1 - band(len(z)) or v > 1.0 + VAR_TOL, f"{label}: {f:.3f}, {v:.2f}"


# -- the harness itself --------------------------------------------------------------
def test_exact_sem_has_nominal_coverage():
    # the generator and the exact sem: z is standard normal
    for n, tau in ((300, 10), (2000, 50)):
        X, sem, _ = ar1_case([SEED, 0, n, tau], N_SEEDS, n, tau)
        assert_nominal(f"exact sem, n={n} tau={tau}", (X.mean(axis=1) - MU) / sem)


# -- mean_with_error ------------------------------------------------------------------
#: (n, tau) and (n, tau_fast, tau_slow, slow variance) inside the range where the
#: conservative estimator is right: n/g >= 20, n/g_slow >= 25
AR_CASES = [(100, 1), (300, 3), (1000, 10), (2000, 10), (2000, 30), (2000, 50)]
TWO_SCALE = [(2000, 1, 30, 0.05), (1000, 0.5, 10, 0.1), (2000, 1, 20, 0.1)]


@pytest.mark.parametrize(("n", "tau"), AR_CASES)
def test_conservative_covers_ar1(n, tau):
    X, _, ng = ar1_case([SEED, 1, n, tau], N_SEEDS, n, tau)
    assert_nominal(
        f"conservative AR n={n} tau={tau} n/g={ng:.0f}", z_of_series(X, "conservative")
    )


@pytest.mark.parametrize(("n", "tf", "ts", "w"), TWO_SCALE)
def test_conservative_covers_two_time_scales(n, tf, ts, w):
    X, _, ngs = two_scale_case([SEED, 2, n, int(10 * tf), ts], N_SEEDS, n, tf, ts, w)
    label = f"conservative 2-scale n={n} {tf}/{ts}/{w} n/g_slow={ngs:.0f}"
    assert_nominal(label, z_of_series(X, "conservative"))


@pytest.mark.parametrize(("n", "tau"), [(300, 3), (1000, 3), (2000, 10)])
def test_pymbar_and_blocks_cover_well_sampled_ar1(n, tau):
    X, _, ng = ar1_case([SEED, 3, n, tau], N_SEEDS, n, tau)
    for method in ("pymbar", "blocks"):
        assert_nominal(
            f"{method} AR n={n} tau={tau} n/g={ng:.0f}", z_of_series(X, method)
        )


def test_pymbar_is_optimistic_on_short_or_slowly_decorrelating_series():
    # n/g ~ 15: the ACF sum stops at its first zero crossing, the mean-subtraction
    # bias is not removed; a slow weak tail is cut off even at n/g_slow ~ 30
    X, _, ng = ar1_case([SEED, 4, 300, 10], N_SEEDS, 300, 10)
    assert_optimistic(f"pymbar AR n=300 tau=10 n/g={ng:.0f}", z_of_series(X, "pymbar"))
    X, _, ngs = two_scale_case([SEED, 4, 2000, 10, 30], N_SEEDS, 2000, 1, 30, 0.05)
    label = f"pymbar 2-scale n=2000 1/30/0.05 n/g_slow={ngs:.0f}"
    assert_optimistic(label, z_of_series(X, "pymbar"))


def test_conservative_is_never_below_pymbar_and_keeps_the_mean():
    X, _, _ = ar1_case([SEED, 5, 500, 5], 40, 500, 5)
    for x in X:
        p = mean_with_error(x, equilibrate=False, min_n_eff=0.0)
        got = {}
        for method in ("blocks", "conservative"):
            c = mean_with_error(x, equilibrate=False, min_n_eff=0.0, method=method)
            assert c.mean == p.mean and (c.t0, c.n) == (p.t0, p.n)
            assert c.g == pytest.approx(c.n * c.sem**2 / x.var(ddof=1), rel=1e-12)
            assert c.n_eff == pytest.approx(c.n / c.g, rel=1e-12)
            got[method] = c
        assert got["conservative"].sem >= p.sem


# -- jackknife errors ----------------------------------------------------------------
def flow_sampler_z(seed, n_samples: int, block: int, tau: float) -> float:
    """z of the fitted shear rate ``L_xy`` of a ``FlowFieldSampler`` fed with the
    exact simple-shear field (gamma_dot = 1) plus AR(1) velocity noise.

    Four particles sit at every bin centre of an 8 x 8 core grid, so the
    noise-free fit is exactly ``L_xy = 1``; each particle's velocity noise is
    an AR(1) of ``tau`` samples and unit variance per component.
    """
    dom = FlowDomain(3.2, 0.8, 0.8, 0.2, 2)
    field = simple_shear(1.0, x_c=dom.center)
    s = FlowFieldSampler(dom, field, bin_size=0.4, block_samples=block)
    pos = np.repeat(s.centres, 4, axis=0)
    n = pos.shape[0]
    u = ar1(seed, (n, 2, n_samples), tau)
    v0 = field(pos)
    v = v0.copy()
    one = np.ones(n)
    for t in range(n_samples):
        v[:, :2] = v0[:, :2] + u[:, :, t]
        s.sample(pos, v, one, one)
    fit = s.fit_gradient()
    return float((fit["L"][0, 1] - 1.0) / fit["stderr"][0, 1])


def t_coverage(dof: int) -> float:
    """P(|t| < 1) of Student's t with ``dof`` degrees of freedom."""
    return float(student_t.cdf(1.0, dof) - student_t.cdf(-1.0, dof))


def test_flow_sampler_jackknife_with_20_blocks_covers():
    z = [flow_sampler_z([SEED, 6, i], 400, 20, 1.0) for i in range(N_SAMPLER_SEEDS)]
    assert_nominal("FlowFieldSampler L_xy, 20 blocks of 20, tau=1", np.array(z))


def test_flow_sampler_jackknife_with_10_blocks_is_a_t_statistic():
    # 10 blocks of white noise: z follows Student's t with 9 degrees of freedom,
    # P(|t| < 1) = 0.657 and <z^2> = 9/7: the 1-sigma interval is short of 68 %
    n = 2 * N_SAMPLER_SEEDS
    z = np.array([flow_sampler_z([SEED, 7, i], 100, 10, 0.2) for i in range(n)])
    report("FlowFieldSampler L_xy, 10 blocks of 10, white noise", z)
    assert abs(coverage(z)[0] - t_coverage(9)) <= band(n, t_coverage(9))


class SyntheticCurrents:
    """Stands in for a filled ``TransverseCurrentSampler``: complex AR(1) currents
    ``j_a(k, t)`` of decay rate ``nu k^2`` for the 2D pairs (x, y), (y, x)."""

    def __init__(self, seed, n: int, nu: float, modes=(1, 2), L=8.0, dt=0.01):
        self.modes = tuple(modes)
        self.pairs = [(0, 1), (1, 0)]
        self.L = np.array([L, L, 1.0])
        self.dt_sample = dt
        self.n_mobile, self.mass = 1, 1.0
        seeds = np.random.SeedSequence(seed).spawn(2 * len(modes))
        j = np.empty((n, 2, len(modes)), dtype=np.complex128)
        for q, m in enumerate(self.modes):
            tau = 1.0 / (nu * (2.0 * math.pi * m / L) ** 2 * dt)  # in samples
            re = ar1(seeds[2 * q], (2, n), tau)
            im = ar1(seeds[2 * q + 1], (2, n), tau)
            j[:, :, q] = ((re + 1j * im) / math.sqrt(2.0)).T
        self._j = j

    def series(self) -> np.ndarray:
        return self._j


def transverse_z(seed, n: int, n_blocks: int, nu: float = 3.0) -> np.ndarray:
    res = transverse_viscosity(SyntheticCurrents(seed, n, nu), 1.0, 1.0, n_blocks)
    return np.array([(r.nu - nu) / r.nu_err for r in res])


def test_transverse_viscosity_jackknife_with_20_blocks_covers():
    # 2e4 samples, decay times 54 (n = 1) and 13.5 samples (n = 2)
    n = N_SAMPLER_SEEDS
    z = np.array([transverse_z([SEED, 8, i], 20_000, 20) for i in range(n)])
    for q in range(2):
        assert_nominal(f"transverse_viscosity n={q + 1}, 20 blocks", z[:, q])


def test_transverse_viscosity_default_5_blocks_is_a_t_statistic():
    # the default n_blocks = 5: Student's t with 4 degrees of freedom, P(|t| < 1)
    # = 0.626 and var(z) = 2: the error bar is a 63 % interval
    n = N_SAMPLER_SEEDS
    z = np.array([transverse_z([SEED, 9, i], 20_000, 5) for i in range(n)])
    for q in range(2):
        f, v = report(f"transverse_viscosity n={q + 1}, 5 blocks", z[:, q])
        assert abs(f - t_coverage(4)) <= band(n, t_coverage(4))
        assert v > 1.0 + VAR_TOL


# -- first-order propagation -----------------------------------------------------------
@pytest.mark.parametrize("rel", [0.01, 0.05, 0.1])
def test_ratio_and_difference_of_exact_estimates_cover(rel):
    # independent Gaussian estimates with exact sems (relative error rel)
    rng = np.random.default_rng([SEED, 10, int(1000 * rel)])
    num, den = 12.0, 3.0
    a = num * (1.0 + rel * rng.standard_normal(N_SEEDS))
    b = den * (1.0 + rel * rng.standard_normal(N_SEEDS))
    zr, zd = [], []
    for x, y in zip(a, b, strict=True):
        mx, my = MeanWithError(x, num * rel), MeanWithError(y, den * rel)
        r, d = ratio_of(mx, my), difference_of(mx, my)
        zr.append((r.mean - num / den) / r.sem)
        zd.append((d.mean - (num - den)) / d.sem)
    assert_nominal(f"ratio_of, exact inputs, rel {rel}", np.array(zr))
    assert_nominal(f"difference_of, exact inputs, rel {rel}", np.array(zd))


def test_ratio_and_difference_of_conservative_estimates_cover():
    # end to end: two AR(1) series (n = 1000, tau = 10), relative sems ~4 % / 2 %
    X, _, _ = ar1_case([SEED, 11, 1], N_SEEDS, 1000, 10)
    Y, _, _ = ar1_case([SEED, 11, 2], N_SEEDS, 1000, 10)
    X, Y = 4.0 * (X - MU) + 12.0, 0.5 * (Y - MU) + 3.0
    zr, zd = [], []
    for x, y in zip(X, Y, strict=True):
        kw = {"equilibrate": False, "method": "conservative", "min_n_eff": 0.0}
        mx, my = mean_with_error(x, **kw), mean_with_error(y, **kw)
        r, d = ratio_of(mx, my), difference_of(mx, my)
        zr.append((r.mean - 4.0) / r.sem)
        zd.append((d.mean - 9.0) / d.sem)
    assert_nominal("ratio_of, conservative inputs", np.array(zr))
    assert_nominal("difference_of, conservative inputs", np.array(zd))
