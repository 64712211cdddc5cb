"""Analysis of time-dependent rheometry, with error bars (docs/theory.md section 12).

* Transient curves (start-up ``eta+(t)``, relaxation ``G(t)``, creep ``J(t)``):
  the samples are averaged in time bins; a bin's standard error is
  ``sqrt(g Var/n)``, ``Var`` the scatter inside the bin about its mean and
  ``g`` the statistical inefficiency of the residuals of the whole series
  about the bin means (the conservative estimate of
  ``statistics.mean_with_error``), so the correlation of neighbouring samples
  is counted once for the run.
* Oscillatory shear: each whole cycle ``k`` after the transient is fitted by
  least squares to ``c_0 + sum_n [a_n sin(n omega t) + b_n cos(n omega t)]``
  (odd ``n``); with the strain ``gamma(t) = gamma_0 sin(omega t)``,
  ``G' = a_1/gamma_0``, ``G'' = b_1/gamma_0`` and the harmonic content
  ``I_n/I_1 = |c_n|/|c_1|`` of the cycle-mean coefficients (so the noise
  of single cycles does not bias it upward). Standard errors are over the
  cycles (one independent estimate each when the stress decorrelates within
  a cycle): the scatter of ``G', G''`` and a leave-one-cycle-out jackknife of
  ``I_n/I_1``.
* The stress overshoot of a start-up: the largest bin of ``eta+`` against
  its plateau, with its error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .statistics import MeanWithError, mean_with_error


@dataclass(frozen=True)
class Curve:
    """A binned transient curve: bin centres ``x``, ``mean`` and ``error``
    (standard errors), ``count`` samples per bin."""

    x: np.ndarray
    mean: np.ndarray
    error: np.ndarray
    count: np.ndarray

    def as_dict(self, x_name: str, y_name: str) -> dict[str, list[float]]:
        """JSON-ready columns."""
        return {
            x_name: self.x.tolist(),
            y_name: self.mean.tolist(),
            f"{y_name}_error": self.error.tolist(),
            "n_samples": self.count.astype(int).tolist(),
        }


def binned_curve(x: np.ndarray, y: np.ndarray, n_bins: int) -> Curve:
    """Bin ``y`` in ``n_bins`` equal intervals of ``x`` (time or strain).

    The error of each bin is ``sqrt(g s^2/n)`` with ``g`` the statistical
    inefficiency of the residuals ``y - <y>_bin`` over the whole series.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.size < 2:
        e = np.zeros(0)
        return Curve(e, e, e, e)
    edges = np.linspace(x.min(), x.max(), n_bins + 1)
    k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, n_bins - 1)
    count = np.bincount(k, minlength=n_bins).astype(np.float64)
    s = np.bincount(k, weights=y, minlength=n_bins)
    mean = np.divide(s, count, out=np.full(n_bins, np.nan), where=count > 0)
    resid = y - mean[k]
    g = 1.0
    if resid.size > 3 and np.ptp(resid) > 0:
        g = mean_with_error(resid, equilibrate=False, min_n_eff=0.0).g
    ss = np.bincount(k, weights=resid**2, minlength=n_bins)
    var = np.divide(ss, count - 1, out=np.full(n_bins, np.nan), where=count > 1)
    err = np.sqrt(g * var / np.maximum(count, 1))
    centres = 0.5 * (edges[1:] + edges[:-1])
    keep = count > 0
    return Curve(centres[keep], mean[keep], err[keep], count[keep])


def overshoot(curve: Curve, plateau: MeanWithError) -> dict[str, float]:
    """The largest point of a start-up curve against its plateau: ``ratio``
    ``max/plateau`` with its error (both errors, first order), its ``x``
    (strain or time), ``excess_sigma`` = ``(max - plateau)`` in units of its
    own standard error, and ``threshold_sigma``: the 99 % quantile of the
    largest of ``n`` standard normal deviates, ``Phi^-1(0.99^(1/n))`` (the
    largest of ``n`` noisy bins lies above the plateau by chance: an
    overshoot is real when ``excess_sigma`` exceeds this)."""
    from scipy.stats import norm

    n = int(curve.mean.size)
    thr = float(norm.ppf(0.99 ** (1.0 / max(n, 1))))
    if n == 0 or plateau.mean == 0:
        return {"ratio": math.nan, "ratio_error": math.nan, "x": math.nan,
                "excess_sigma": math.nan, "threshold_sigma": thr}  # fmt: skip
    i = int(np.nanargmax(curve.mean))
    m, e = float(curve.mean[i]), float(curve.error[i])
    p, pe = float(plateau.mean), float(plateau.sem)
    ratio = m / p
    ratio_err = abs(ratio) * math.hypot(e / m if m else 0.0, pe / p)
    sig = math.hypot(e, pe)
    return {
        "ratio": ratio,
        "ratio_error": ratio_err,
        "x": float(curve.x[i]),
        "excess_sigma": (m - p) / sig if sig > 0 else math.nan,
        "threshold_sigma": thr,
    }


def _design(t: np.ndarray, omega: float, harmonics: tuple[int, ...]) -> np.ndarray:
    cols = [np.ones_like(t)]
    for n in harmonics:
        cols += [np.sin(n * omega * t), np.cos(n * omega * t)]
    return np.column_stack(cols)


@dataclass(frozen=True)
class OscillatoryFit:
    """Per-cycle fits of an oscillatory stress: ``G'``, ``G''``, ``I_n/I_1``
    with standard errors over ``n_cycles`` whole cycles."""

    G_storage: MeanWithError
    G_loss: MeanWithError
    harmonic_ratio: dict[int, MeanWithError]
    n_cycles: int
    per_cycle: np.ndarray  # (n_cycles, 1 + 2 n_harmonics) coefficients


def _over_cycles(values: np.ndarray) -> MeanWithError:
    n = values.size
    mean = float(np.mean(values)) if n else math.nan
    sem = float(np.std(values, ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return MeanWithError(mean, sem, g=1.0, n_eff=float(n), t0=0, n=n)


def oscillatory_fit(
    t: np.ndarray,
    stress: np.ndarray,
    omega: float,
    gamma_0: float,
    skip_cycles: int = 1,
    harmonics: tuple[int, ...] = (1, 3, 5),
) -> OscillatoryFit:
    """Fit whole cycles ``k >= skip_cycles`` of ``stress(t)`` (strain
    ``gamma_0 sin(omega t)``, ``gamma_0`` signed): ``G' = a_1/gamma_0``,
    ``G'' = b_1/gamma_0``, ``I_n/I_1`` for the other harmonics."""
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(stress, dtype=np.float64)
    period = 2.0 * math.pi / omega
    cycle = np.floor(t / period + 1e-9).astype(np.int64)
    last = int(cycle.max()) if cycle.size else -1
    rows = []
    for k in range(skip_cycles, last + 1):
        sel = cycle == k
        # a whole cycle only: it must reach (nearly) its end
        # (and hold at least twice as many samples as coefficients)
        if (
            sel.sum() < 2 * (2 * len(harmonics) + 1)
            or t[sel].max() < (k + 0.95) * period
        ):
            continue
        A = _design(t[sel], omega, harmonics)
        coef, *_ = np.linalg.lstsq(A, y[sel], rcond=None)
        rows.append(coef)
    per = np.array(rows).reshape(len(rows), 1 + 2 * len(harmonics))
    a1, b1 = per[:, 1], per[:, 2]
    ratios = {n: _harmonic_ratio(per, j) for j, n in enumerate(harmonics[1:], 1)}
    return OscillatoryFit(
        G_storage=_over_cycles(a1 / gamma_0),
        G_loss=_over_cycles(b1 / gamma_0),
        harmonic_ratio=ratios,
        n_cycles=len(rows),
        per_cycle=per,
    )


def _harmonic_ratio(per: np.ndarray, j: int) -> MeanWithError:
    """``|c_j|/|c_1|`` of the cycle-mean coefficients, with a leave-one-cycle-
    out jackknife error."""
    n = per.shape[0]

    def ratio(rows: np.ndarray) -> float:
        c = rows.mean(axis=0)
        a1 = math.hypot(c[1], c[2])
        return math.hypot(c[1 + 2 * j], c[2 + 2 * j]) / a1 if a1 > 0 else math.nan

    full = ratio(per) if n else math.nan
    if n < 2:
        return MeanWithError(full, math.nan, g=1.0, n_eff=float(n), t0=0, n=n)
    jk = np.array([ratio(np.delete(per, k, axis=0)) for k in range(n)])
    sem = math.sqrt((n - 1) / n * float(np.sum((jk - jk.mean()) ** 2)))
    return MeanWithError(full, sem, g=1.0, n_eff=float(n), t0=0, n=n)
