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


def mean_with_error(
    a: np.ndarray,
    equilibrate: bool = True,
    t0: int | None = None,
    nskip: int = 1,
    max_discard: float = 0.5,
    min_n_eff: float = 10.0,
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

    Returns:
        ``MeanWithError`` with ``sem = sqrt(g Var/n)`` over ``a[t0:]``.
    """
    a = np.asarray(a, dtype=np.float64).ravel()
    if a.shape[0] == 0:
        raise ConfigError("series", "empty", "at least one sample")
    if t0 is None:
        t0 = 0
        if equilibrate:
            t0 = min(detect_equilibration(a, nskip)[0], int(max_discard * a.shape[0]))
    if not 0 <= t0 < a.shape[0]:
        raise ConfigError("t0", t0, f"0 <= t0 < {a.shape[0]}")
    x = a[t0:]
    n = x.shape[0]
    g = statistical_inefficiency(x)
    var = float(x.var(ddof=1)) if n > 1 else float("nan")
    if n / g < min_n_eff and var > 0:
        warnings.warn(
            f"mean_with_error: only {n / g:.1f} effectively uncorrelated samples "
            f"(n = {n}, g = {g:.3g}); the error bar is unreliable: run longer",
            RuntimeWarning,
            stacklevel=2,
        )
    return MeanWithError(
        float(x.mean()),
        math.sqrt(g * var / n) if n > 1 else float("nan"),
        g,
        n / g,
        int(t0),
        int(n),
    )


def _smaller(a: float, b: float) -> float:
    """The smaller of two counts, ignoring unknown ones (0 or nan)."""
    known = [v for v in (a, b) if v == v and v > 0]
    return min(known) if known else 0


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
