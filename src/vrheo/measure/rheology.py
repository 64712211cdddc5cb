"""Rheological quantities from stress time series, with error bars.

docs/theory.md section 7 (flow ``x``, gradient ``y``, neutral ``z``; Cauchy
stress ``sigma``, first index = force component):

* shear viscosity ``eta_s = sigma_xy / gamma_dot``;
* normal stress differences ``N1 = sigma_xx - sigma_yy``,
  ``N2 = sigma_yy - sigma_zz``;
* planar extensional viscosity ``eta_E = (sigma_xx - sigma_yy)/eps_dot``
  (``= 4 eta`` Newtonian) or from the principal in-plane stresses
  ``eta_E = (sigma_1 - sigma_2)/lambda_E``,
  ``sigma_{1,2} = (s_xx+s_yy)/2 +- sqrt(((s_xx-s_yy)/2)^2 + s_xy^2)``,
  ``lambda_E = sqrt(eps_dot^2 + (gamma_x + gamma_y)^2/4)`` the largest
  in-plane strain-rate eigenvalue;
* uniaxial extensional viscosity (3D)
  ``eta_U = [sigma_xx - (sigma_yy + sigma_zz)/2]/eps_dot`` (``= 3 eta``);
* Trouton ratio ``eta_E / eta_s`` (4 planar, 3 uniaxial);
* any linear flow: the deviatoric stress against ``eta (L + L^T)``
  component by component.

Every function takes a series of stress tensors ``(n_samples, 3, 3)`` (the
whole-region total stress of ``StressSampler.total_series()``), forms the
derived quantity sample by sample and analyses that series
(``statistics.mean_with_error``), so the error bar carries the correlations
of the derived quantity itself. Rates are floats (imposed) or
``MeanWithError`` (measured, e.g. from a core-gradient fit); a measured rate's
error is propagated to first order.

Units: stress force/length^(D-1), rates 1/time, viscosities
mass length^(2-D)/time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .statistics import MeanWithError, block_mean, mean_with_error, ratio_of

Rate = float | MeanWithError


def _series(stress: np.ndarray) -> np.ndarray:
    s = np.asarray(stress, dtype=np.float64)
    if s.ndim == 2:
        s = s[None]
    if s.ndim != 3 or s.shape[1:] != (3, 3):
        raise ConfigError("stress", s.shape, "an (n_samples, 3, 3) stress series")
    return s


def flow_signal(stress: np.ndarray, family: str) -> np.ndarray:
    """The stress combination of a flow family, per sample (n,):
    ``sigma_xx - sigma_yy`` (planar extension), ``sigma_xx - (sigma_yy +
    sigma_zz)/2`` (uniaxial extension), else the shear stress ``sigma_xy``."""
    s = _series(stress)
    if family == "planar_extension":
        return s[:, 0, 0] - s[:, 1, 1]
    if family == "uniaxial_extension":
        return s[:, 0, 0] - 0.5 * (s[:, 1, 1] + s[:, 2, 2])
    return s[:, 0, 1]


def _divide(x: MeanWithError, rate: Rate, name: str) -> MeanWithError:
    if isinstance(rate, MeanWithError):
        if rate.mean == 0:
            raise ConfigError(name, rate.mean, "a non-zero rate")
        return ratio_of(x, rate)
    if rate == 0:
        raise ConfigError(name, rate, "a non-zero rate")
    return x.scaled(1.0 / float(rate))


def _analyse(a: np.ndarray, equilibrate: bool, t0: int | None) -> MeanWithError:
    return mean_with_error(a, equilibrate=equilibrate, t0=t0)


def strain_rates(L: np.ndarray) -> dict[str, float]:
    """Rates of a velocity-gradient tensor ``L_ab = d vbar_a / d x_b``.

    Returns ``eps_dot = L_xx``, ``gamma_x = L_xy``, ``gamma_y = L_yx``,
    ``gamma_dot = L_xy + L_yx`` (the shear rate of the symmetric part, twice
    the off-diagonal strain rate), ``lambda_E`` (largest in-plane strain-rate
    eigenvalue, docs/theory.md section 7) and ``q`` (3D, from L_yy, L_zz; nan in
    2D-like L).
    """
    L = np.asarray(L, dtype=np.float64)
    Lf = np.zeros((3, 3))
    Lf[: L.shape[0], : L.shape[1]] = L
    eps = Lf[0, 0]
    gx, gy = Lf[0, 1], Lf[1, 0]
    q = float("nan")
    if eps != 0 and Lf[2, 2] != 0:
        q = -2.0 * Lf[1, 1] / eps - 1.0
    return {
        "eps_dot": float(eps),
        "gamma_x": float(gx),
        "gamma_y": float(gy),
        "gamma_dot": float(gx + gy),
        "lambda_E": float(math.sqrt(eps * eps + 0.25 * (gx + gy) ** 2)),
        "q": q,
    }


def shear_viscosity(
    stress: np.ndarray,
    gamma_dot: Rate,
    equilibrate: bool = False,
    t0: int | None = None,
) -> MeanWithError:
    """``eta_s = <sigma_xy> / gamma_dot`` with its standard error."""
    s = _series(stress)
    return _divide(_analyse(s[:, 0, 1], equilibrate, t0), gamma_dot, "gamma_dot")


def normal_stress_differences(
    stress: np.ndarray, equilibrate: bool = False, t0: int | None = None
) -> tuple[MeanWithError, MeanWithError]:
    """``(N1, N2) = (sigma_xx - sigma_yy, sigma_yy - sigma_zz)`` (N2 is 0 in 2D)."""
    s = _series(stress)
    n1 = _analyse(s[:, 0, 0] - s[:, 1, 1], equilibrate, t0)
    n2 = _analyse(s[:, 1, 1] - s[:, 2, 2], equilibrate, t0)
    return n1, n2


def principal_stresses(stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane principal stresses ``(sigma_1 >= sigma_2)`` per sample.

    Uses the symmetric part of the xy block (docs/theory.md section 7).
    """
    s = _series(stress)
    sxx, syy = s[:, 0, 0], s[:, 1, 1]
    sxy = 0.5 * (s[:, 0, 1] + s[:, 1, 0])
    c = 0.5 * (sxx + syy)
    r = np.sqrt((0.5 * (sxx - syy)) ** 2 + sxy**2)
    return c + r, c - r


def principal_difference_series(stress: np.ndarray) -> np.ndarray:
    """Linearised series of ``sigma_1 - sigma_2`` of the time-mean stress.

    ``sigma_1 - sigma_2 = 2R``, ``R = sqrt(((s_xx - s_yy)/2)^2 + s_xy^2)``
    (symmetric part of s_xy) is non-linear: evaluated sample by sample its
    mean is biased upward by the fluctuations (by ~var/R). This returns
    ``2R(<s>) + grad(2R)(<s>) . (s_t - <s>)``, whose mean is exactly
    ``sigma_1 - sigma_2`` of the mean stress and whose standard error is the
    first-order (delta-method) error with the correlations of the series.
    """
    s = _series(stress)
    d = s[:, 0, 0] - s[:, 1, 1]
    q = 0.5 * (s[:, 0, 1] + s[:, 1, 0])
    md, mq = d.mean(), q.mean()
    R = math.sqrt(0.25 * md * md + mq * mq)
    if R == 0.0:
        return np.full(d.shape, 0.0)
    return 2.0 * R + (md / (2.0 * R)) * (d - md) + (2.0 * mq / R) * (q - mq)


def planar_extensional_viscosity(
    stress: np.ndarray,
    rate: Rate,
    method: str = "difference",
    equilibrate: bool = False,
    t0: int | None = None,
) -> MeanWithError:
    """Planar extensional viscosity ``eta_E`` (Newtonian: 4 eta).

    Args:
        stress: (n, 3, 3) stress series.
        rate: ``eps_dot`` for ``method="difference"``
            (``(sigma_xx - sigma_yy)/eps_dot``), ``lambda_E`` for
            ``method="principal"`` (``(sigma_1 - sigma_2)/lambda_E``; use
            ``strain_rates(L)["lambda_E"]``).
        method: ``"difference"`` or ``"principal"``. The principal stresses
            are those of the time-mean stress (``principal_difference_series``;
            per-sample principal stresses are biased upward by the noise).
    """
    s = _series(stress)
    if method == "difference":
        a = flow_signal(s, "planar_extension")
    elif method == "principal":
        a = principal_difference_series(s)
    else:
        raise ConfigError("method", method, "'difference' or 'principal'")
    return _divide(_analyse(a, equilibrate, t0), rate, "eps_dot")


def uniaxial_extensional_viscosity(
    stress: np.ndarray, eps_dot: Rate, equilibrate: bool = False, t0: int | None = None
) -> MeanWithError:
    """``eta_U = <sigma_xx - (sigma_yy + sigma_zz)/2> / eps_dot`` (3D; 3 eta)."""
    a = flow_signal(stress, "uniaxial_extension")
    return _divide(_analyse(a, equilibrate, t0), eps_dot, "eps_dot")


def trouton_ratio(eta_E: MeanWithError, eta_s: MeanWithError) -> MeanWithError:
    """``Tr = eta_E / eta_s`` of independent runs (first-order error)."""
    return ratio_of(eta_E, eta_s)


@dataclass(frozen=True)
class NewtonianComparison:
    """Deviatoric stress against ``eta (L + L^T)``, component by component.

    Attributes:
        measured: (D, D) array of ``MeanWithError`` (object dtype) of the
            deviatoric stress ``sigma - tr(sigma)/D I``.
        predicted: (D, D) deviatoric part of ``eta (L + L^T)``.
        eta: the viscosity used.
    """

    measured: np.ndarray
    predicted: np.ndarray
    eta: float

    def deviation(self) -> np.ndarray:
        """(D, D) measured mean minus prediction."""
        m = np.vectorize(lambda x: x.mean)(self.measured)
        return m - self.predicted

    def n_sigma(self) -> np.ndarray:
        """(D, D) |deviation| / sem."""
        s = np.vectorize(lambda x: x.sem)(self.measured)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.abs(self.deviation()) / s


def newtonian_comparison(
    stress: np.ndarray,
    L: np.ndarray,
    eta: float,
    dim: int,
    equilibrate: bool = False,
    t0: int | None = None,
) -> NewtonianComparison:
    """Compare the deviatoric stress with the Newtonian ``eta (L + L^T)``.

    The isotropic part (pressure, and ``zeta tr(L)``) is removed from both,
    so the comparison does not need the pressure.
    """
    s = _series(stress)[:, :dim, :dim]
    Lm = np.zeros((dim, dim))
    La = np.asarray(L, dtype=np.float64)
    Lm[:, :] = La[:dim, :dim]
    E = eta * (Lm + Lm.T)
    E -= np.trace(E) / dim * np.eye(dim)
    tr = np.trace(s, axis1=1, axis2=2) / dim
    dev = s - tr[:, None, None] * np.eye(dim)[None]
    meas = np.empty((dim, dim), dtype=object)
    for a in range(dim):
        for b in range(dim):
            meas[a, b] = _analyse(dev[:, a, b], equilibrate, t0)
    return NewtonianComparison(meas, E, float(eta))


def reverse_poiseuille_viscosity(
    y_edges: np.ndarray,
    vx_series: np.ndarray,
    L_y: float,
    g: float,
    rho: float,
    equilibrate: bool = False,
    t0: int | None = None,
    blocks: bool = False,
) -> tuple[MeanWithError, MeanWithError]:
    """Viscosity from a reverse-Poiseuille profile fit (docs/theory.md section 10).

    The bin-averaged profile is fitted sample by sample as
    ``v_x(y) = A phi(y) + c`` (linear least squares; ``phi`` the unit
    piecewise parabola of ``flow.poiseuille.reverse_poiseuille_shape``,
    averaged over each bin), ``A = rho g / (2 eta)``. The series ``A(t)`` is
    analysed for its mean and error, ``eta = rho g / (2 A)`` (first-order
    error).

    Args:
        y_edges: (n_bins + 1,) bin edges along y, inside ``[0, L_y]``.
        vx_series: (n_samples, n_bins) bin mean ``v_x``.
        L_y: period. g: body acceleration on ``y < L_y/2`` (``-g`` above).
        rho: mean mass density.
        blocks: the rows of ``vx_series`` are block means (nearly
            independent): ``A`` is their plain mean and standard error
            (:func:`block_mean`) instead of the correlated-series estimate.

    Returns:
        ``(eta, A)`` as ``MeanWithError``.
    """
    from ..flow.poiseuille import reverse_poiseuille_shape_bin_average

    v = np.asarray(vx_series, dtype=np.float64)
    phi = reverse_poiseuille_shape_bin_average(np.asarray(y_edges), L_y)
    if v.ndim != 2 or v.shape[1] != phi.shape[0]:
        raise ConfigError("vx_series", v.shape, f"(n_samples, {phi.shape[0]})")
    X = np.stack([phi, np.ones_like(phi)], axis=1)
    w = np.linalg.pinv(X)[0]  # A(t) = w . v(t)
    A = block_mean(v @ w) if blocks else _analyse(v @ w, equilibrate, t0)
    eta = rho * g / (2.0 * A.mean)
    sem = eta * A.sem / abs(A.mean)
    return MeanWithError(eta, sem, A.g, A.n_eff, A.t0, A.n), A


def poiseuille_viscosity(
    y: np.ndarray, vx_blocks: np.ndarray, g: float, rho: float
) -> tuple[MeanWithError, MeanWithError]:
    """Viscosity of walled Poiseuille flow from block profiles
    (docs/theory.md section 10).

    Each block's profile is fitted with a free parabola ``v_x = c2 y^2 + c1 y
    + c0`` (so a slip at the walls does not bias it); the Newtonian profile
    ``rho g (y - y_lo)(y_hi - y) / (2 eta)`` has ``c2 = -rho g / (2 eta)``.

    Args:
        y: (n_bins,) bin centres inside the channel (half a kernel off the
            walls). vx_blocks: (n_blocks, n_bins) block mean ``v_x``.
        g: body acceleration along x. rho: mean mass density.

    Returns:
        ``(eta, c2)``: ``c2`` over the blocks (:func:`block_mean`), ``eta =
        -rho g / (2 c2)`` with its first-order error.
    """
    v = np.asarray(vx_blocks, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != len(y) or len(y) < 3:
        raise ConfigError("vx_blocks", v.shape, f"(n_blocks, {len(y)} >= 3 bins)")
    c2 = block_mean(np.polyfit(np.asarray(y, dtype=np.float64), v.T, 2)[0])
    eta = -rho * g / (2.0 * c2.mean)
    return MeanWithError(
        eta, abs(eta) * c2.sem / abs(c2.mean), 1.0, c2.n_eff, 0, c2.n
    ), c2
