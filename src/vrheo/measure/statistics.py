"""Time-series statistics: equilibration, statistical inefficiency, error bars.

Built on pymbar's ``timeseries`` module (Chodera 2016, "A simple method for
automated equilibration detection in molecular simulations", J. Chem. Theory
Comput. 12, 1799): ``detect_equilibration`` picks the start ``t0`` that
maximises the number of effectively uncorrelated samples, and
``statistical_inefficiency`` gives ``g = 1 + 2 tau_int`` (in samples). The
standard error of the mean of ``n`` correlated samples is

.. math::
    \\mathrm{sem} = \\sqrt{\\frac{g\\,\\mathrm{Var}(A)}{n}},
    \\qquad n_\\mathrm{eff} = n / g .

On short or slowly decorrelating series this estimate is optimistic: the
sample autocorrelation is biased low by the subtracted mean, pymbar stops
summing it at its first zero crossing, and a slow component of small amplitude
is cut off there. ``mean_with_error(method=...)`` therefore offers two more
estimators of the same ``sem`` (the mean is the same for all); the default,
used for every error bar vrheo reports, is ``"conservative"``:

* ``"blocks"``: Flyvbjerg-Petersen blocking (Flyvbjerg & Petersen 1989,
  J. Chem. Phys. 91, 461), ``block_sem``;
* ``"conservative"``: the largest of the pymbar estimate (with the bias of the
  sample variance, ``1 - g/n``, removed), the autocorrelation summed over
  Sokal's automatic window with the bias of the subtracted mean removed
  (``windowed_sem``) and the block estimate. Never smaller than pymbar's.

Their coverage (how often the 1-sigma interval holds the true mean) over
AR(1) and two-time-scale series is measured in docs/validation.md, "Error
bars: coverage of the estimators" (``tests/unit/test_error_coverage.py``).
For every method ``g = n sem^2 / Var`` and ``n_eff = n / g``.

Errors of quantities derived from two independent runs (e.g. a Trouton ratio
of an extension run over a shear run) are propagated to first order
(``ratio_of``).
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError


def _timeseries():
    """pymbar.timeseries, imported lazily and without its import banner."""
    logger = logging.getLogger("pymbar")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        from pymbar import timeseries
    finally:
        logger.setLevel(level)
    return timeseries


@dataclass(frozen=True)
class MeanWithError:
    """A mean with its standard error.

    Attributes:
        mean: the mean of the production part ``A[t0:]``.
        sem: standard error of the mean (1 sigma).
        g: statistical inefficiency (>= 1; 1 + 2 tau_int in samples).
        n_eff: number of effectively uncorrelated samples, ``n / g``.
        t0: index of the first sample used (equilibration discarded).
        n: number of samples used.
    """

    mean: float
    sem: float
    g: float = 1.0
    n_eff: float = float("nan")
    t0: int = 0
    n: int = 0

    @property
    def rel_sem(self) -> float:
        """sem / |mean|."""
        return self.sem / abs(self.mean) if self.mean != 0 else float("inf")

    @property
    def tau(self) -> float:
        """Integrated autocorrelation time in samples, (g - 1)/2."""
        return 0.5 * (self.g - 1.0)

    def covers(self, value: float, n_sigma: float = 2.0) -> bool:
        """True when ``|mean - value| <= n_sigma sem``."""
        return abs(self.mean - value) <= n_sigma * self.sem

    def scaled(self, factor: float) -> MeanWithError:
        """The same estimate multiplied by a constant."""
        return MeanWithError(
            self.mean * factor,
            self.sem * abs(factor),
            self.g,
            self.n_eff,
            self.t0,
            self.n,
        )

    def __str__(self) -> str:
        return f"{self.mean:.6g} ± {self.sem:.2g} (g={self.g:.3g}, n={self.n})"


def statistical_inefficiency(a: np.ndarray) -> float:
    """Statistical inefficiency ``g >= 1`` of a 1D series (pymbar)."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape[0] < 3 or not np.ptp(a) > 0:
        return 1.0
    ts = _timeseries()
    return float(max(1.0, ts.statistical_inefficiency(a, fast=False)))


def detect_equilibration(a: np.ndarray, nskip: int = 1) -> tuple[int, float, float]:
    """``(t0, g, n_eff)`` of pymbar's automated equilibration detection."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape[0] < 3 or not np.ptp(a) > 0:
        return 0, 1.0, float(a.shape[0])
    ts = _timeseries()
    t0, g, n_eff = ts.detect_equilibration(a, fast=True, nskip=nskip)
    return int(t0), float(max(g, 1.0)), float(n_eff)


#: error estimators of :func:`mean_with_error` (``method=``)
METHODS = ("pymbar", "blocks", "conservative")


def block_sem(a: np.ndarray, min_blocks: int = 8) -> float:
    """Standard error of the mean by Flyvbjerg-Petersen blocking.

    The series is averaged into blocks of 1, 2, 4, ... samples (an odd last
    sample is dropped at each halving); at a level of ``m`` blocks
    ``sem^2 = Var(block means) / m``. The estimates rise with the block size
    until the blocks are longer than the correlations and then stay on a
    plateau, within their relative error ``1/sqrt(2 (m - 1))``. Returned is
    the largest estimate over the levels with at least ``min_blocks`` blocks:
    the plateau taken from its upper side, which also keeps a slow component
    that only the largest blocks resolve.

    Args:
        a: 1D series of samples (equally spaced).
        min_blocks: fewest blocks a level may have to count (the unblocked
            series always counts).
    """
    y = np.asarray(a, dtype=np.float64).ravel()
    n = y.shape[0]
    if n < 2:
        return float("nan")
    best = float(y.var(ddof=1)) / n
    while True:
        if y.shape[0] % 2:
            y = y[:-1]
        y = 0.5 * (y[0::2] + y[1::2])
        m = y.shape[0]
        if m < max(min_blocks, 2):
            break
        best = max(best, float(y.var(ddof=1)) / m)
    return math.sqrt(best)


def windowed_sem(a: np.ndarray, c: float = 5.0) -> float:
    """Standard error of the mean from the autocovariance over Sokal's window.

    ``sem^2 = [C_0 + 2 sum_{t=1}^{W} C_t] / (n - 1 - 2W + W(W+1)/n)`` with
    ``C_t = (1/n) sum_i (a_i - abar)(a_{i+t} - abar)`` and the window ``W``
    the smallest lag with ``W >= c tau_int(W)`` (Sokal's automatic window:
    A. D. Sokal, "Monte Carlo methods in statistical mechanics: foundations
    and new algorithms", 1997). The denominator removes, to
    first order, the bias of the subtracted sample mean (each ``C_t`` is low by
    ``(1 - t/n) sem^2``), which dominates on short series. When no window
    shorter than half the series exists the correlations are not resolved and
    the sample standard deviation is returned (``n_eff = 1``).
    """
    x = np.asarray(a, dtype=np.float64).ravel()
    n = x.shape[0]
    if n < 2:
        return float("nan")
    d = x - x.mean()
    c0 = float(d @ d) / n
    if n < 4 or not c0 > 0:
        return math.sqrt(float(x.var(ddof=1)) / n)
    f = np.fft.rfft(d, 2 * n)
    acov = np.fft.irfft(f * np.conj(f), 2 * n)[:n] / n
    tau = 0.5 + np.cumsum(acov[1:]) / c0  # tau[W - 1] = tau_int(W)
    lags = np.arange(1, n)
    ok = lags >= c * tau
    W = int(lags[np.argmax(ok)]) if ok.any() else n
    if n <= 2 * W:
        return math.sqrt(float(x.var(ddof=1)))
    s = c0 + 2.0 * float(acov[1 : W + 1].sum())
    den = n - 1.0 - 2.0 * W + W * (W + 1.0) / n
    return math.sqrt(max(s, 0.0) / den)


def _sem_of(x: np.ndarray, var: float, method: str) -> tuple[float, float]:
    """``(sem, g)`` of ``x`` by ``method``, ``g = n sem^2 / var``."""
    n = x.shape[0]
    if method == "blocks" and var > 0:
        s2 = block_sem(x) ** 2
    else:
        g = statistical_inefficiency(x)
        if method == "pymbar" or not var > 0:
            return math.sqrt(g * var / n), g
        # pymbar with the bias of the sample variance, E[s^2] = Var (n-g)/(n-1),
        # removed; then the largest of it, the windowed and the block estimate,
        # at most the sample variance itself (n_eff >= 1)
        p2 = g * var / n
        pc2 = p2 * (n - 1.0) / (n - g) if n > g + 1.0 else var
        s2 = max(p2, min(var, max(pc2, windowed_sem(x) ** 2, block_sem(x) ** 2)))
    g = max(1.0, n * s2 / var)
    return math.sqrt(g * var / n), g


def mean_with_error(
    a: np.ndarray,
    equilibrate: bool = True,
    t0: int | None = None,
    nskip: int = 1,
    max_discard: float = 0.5,
    min_n_eff: float = 10.0,
    method: str = "conservative",
) -> MeanWithError:
    """Mean and standard error of a correlated time series.

    Args:
        a: 1D series of samples (equally spaced).
        equilibrate: detect and discard the equilibration part (pymbar).
        t0: first sample to use (overrides ``equilibrate``).
        nskip: stride of pymbar's equilibration scan (speed).
        max_discard: largest fraction of the series the equilibration
            detection may discard. On a series only a few correlation times
            long pymbar's maximum-``N_eff`` rule can pick a ``t0`` near the end,
            where the few remaining samples look uncorrelated and the error
            bar is meaningless; the cap keeps at least ``1 - max_discard``.
        min_n_eff: warn (``RuntimeWarning``) when fewer effectively
            uncorrelated samples remain: the error bar is then unreliable.
        method: the error estimator, one of :data:`METHODS`: ``"pymbar"``
            (pymbar's statistical inefficiency), ``"blocks"``
            (:func:`block_sem`) or ``"conservative"`` (the default: the
            largest of the bias-corrected pymbar, :func:`windowed_sem` and
            :func:`block_sem` estimates; its 1-sigma interval covers 68 % from
            about 20 effectively independent samples, docs/validation.md).
            The equilibration detection, ``t0`` and the mean do not depend on
            it.

    Returns:
        ``MeanWithError`` with ``sem = sqrt(g Var/n)`` over ``a[t0:]``.
    """
    a = np.asarray(a, dtype=np.float64).ravel()
    if a.shape[0] == 0:
        raise ConfigError("series", "empty", "at least one sample")
    if method not in METHODS:
        raise ConfigError("method", method, " or ".join(repr(m) for m in METHODS))
    if t0 is None:
        t0 = 0
        if equilibrate:
            t0 = min(detect_equilibration(a, nskip)[0], int(max_discard * a.shape[0]))
    if not 0 <= t0 < a.shape[0]:
        raise ConfigError("t0", t0, f"0 <= t0 < {a.shape[0]}")
    x = a[t0:]
    n = x.shape[0]
    var = float(x.var(ddof=1)) if n > 1 else float("nan")
    sem, g = _sem_of(x, var, method) if n > 1 else (float("nan"), 1.0)
    if n / g < min_n_eff and var > 0:
        warnings.warn(
            f"mean_with_error: only {n / g:.1f} effectively uncorrelated samples "
            f"(n = {n}, g = {g:.3g}); the error bar is unreliable: run longer",
            RuntimeWarning,
            stacklevel=2,
        )
    return MeanWithError(
        float(x.mean()),
        sem,
        g,
        n / g,
        int(t0),
        int(n),
    )


def _smaller(a: float, b: float) -> float:
    """The smaller of two counts, ignoring unknown ones (0 or nan)."""
    known = [v for v in (a, b) if v == v and v > 0]
    return min(known) if known else 0


def block_mean(values: np.ndarray) -> MeanWithError:
    """Mean and standard error of nearly independent block estimates or
    replicas (``sd / sqrt(n)``, ``g = 1``)."""
    a = np.asarray(values, dtype=np.float64)
    n = a.shape[0]
    sem = float(a.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return MeanWithError(float(a.mean()), sem, 1.0, float(n), 0, n)


def ratio_of(num: MeanWithError, den: MeanWithError) -> MeanWithError:
    """``num / den`` of two independent estimates, first-order error.

    ``sem^2 = (s_n/d)^2 + (n s_d/d^2)^2``; ``g`` and ``t0`` are not defined
    for a ratio (set to nan / 0), ``n_eff`` is the smaller of the two.
    """
    r = num.mean / den.mean
    s = math.hypot(num.sem / den.mean, num.mean * den.sem / den.mean**2)
    return MeanWithError(
        r,
        abs(s),
        float("nan"),
        _smaller(num.n_eff, den.n_eff),
        0,
        int(_smaller(num.n, den.n)),
    )


def difference_of(x: MeanWithError, y: MeanWithError) -> MeanWithError:
    """``x - y`` of two independent estimates, ``sem = hypot(s_x, s_y)``."""
    return MeanWithError(
        x.mean - y.mean,
        math.hypot(x.sem, y.sem),
        float("nan"),
        min(x.n_eff, y.n_eff),
        0,
        min(x.n, y.n),
    )


def agree_within(x: MeanWithError, y: MeanWithError, n_sigma: float = 2.0) -> bool:
    """True when independent ``x`` and ``y`` agree within ``n_sigma`` combined sem."""
    d = difference_of(x, y)
    return abs(d.mean) <= n_sigma * d.sem
