"""Constitutive models fitted to what vrheo measured: the sequential route
beside HMM (docs/coupling.md, "Fitted models").

Models (SI-free: vrheo's units), each with ``shear_stress(gamma_dot)`` so the
channel solver can run on it (``ModelStress``):

* :class:`CarreauYasuda`: ``eta = eta_inf + (eta_0 - eta_inf)
  [1 + (lam gamma_dot)^a]^((n - 1)/a)``;
* :class:`Cross`: ``eta = eta_inf + (eta_0 - eta_inf) / [1 + (lam gamma_dot)^m]``;
* :class:`MaxwellSpectrum`: ``G(t) = sum_i g_i exp(-t/lam_i)``,
  ``G' = sum g_i (w lam_i)^2 / (1 + (w lam_i)^2)``,
  ``G'' = sum g_i w lam_i / (1 + (w lam_i)^2)``, ``eta_0 = sum g_i lam_i``;
* :class:`Giesekus`: ``tau_p + lam tau_p^(nabla) + (alpha lam / eta_p)
  tau_p . tau_p = 2 eta_p D`` plus a Newtonian solvent ``eta_s``; steady
  shear in closed form (Bird, Armstrong & Hassager, Dynamics of Polymeric
  Liquids vol. 1, 2nd ed., 1987) and steady extension from the diagonal
  conformation equations, one quadratic per axis.

Fits (:func:`fit_flow_curve`, :func:`fit_maxwell`, :func:`fit_giesekus`)
weight each point by its standard error, return the parameters with the
errors of their covariance (scaled by the reduced chi-square when it
exceeds 1, so that a poor model does not get tight parameters) and the fit
quality: chi-square, degrees of freedom, its p-value and the largest
relative residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import curve_fit, lsq_linear
from scipy.stats import chi2 as chi2_dist

from ..errors import ConfigError


@dataclass
class Fit:
    """A fitted model with its uncertainties and quality."""

    model: Any
    names: tuple[str, ...]
    values: np.ndarray
    errors: np.ndarray
    covariance: np.ndarray
    chi2: float
    dof: int
    max_relative_residual: float
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def p_value(self) -> float:
        """Probability of a chi-square this large if the model were right."""
        return float(chi2_dist.sf(self.chi2, self.dof)) if self.dof > 0 else math.nan

    @property
    def reduced_chi2(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else math.nan

    def parameters(self) -> dict[str, dict[str, float]]:
        """``{name: {value, error}}``."""
        return {
            n: {"value": float(v), "error": float(e)}
            for n, v, e in zip(self.names, self.values, self.errors, strict=True)
        }

    def quality(self) -> dict[str, float]:
        """chi2, dof, reduced chi2, p-value, largest relative residual."""
        return {
            "chi2": self.chi2,
            "dof": self.dof,
            "reduced_chi2": self.reduced_chi2,
            "p_value": self.p_value,
            "max_relative_residual": self.max_relative_residual,
        }


def _arrays(*xs: Any) -> list[np.ndarray]:
    out = [np.asarray(x, dtype=np.float64).ravel() for x in xs]
    n = out[0].size
    for name, a in zip(("x", "y", "error"), out, strict=False):
        if a.size != n:
            raise ConfigError(name, a.size, f"{n} values, one per point")
        if not np.all(np.isfinite(a)):
            raise ConfigError(name, a.tolist(), "finite values")
    if np.any(out[-1] <= 0):
        raise ConfigError("error", out[-1].tolist(), "standard errors > 0")
    return out


def _finish(model, names, popt, pcov, resid_rel, chi2, dof, data) -> Fit:
    """Scale the covariance by max(1, chi2/dof) and build the ``Fit``."""
    scale = max(1.0, chi2 / dof) if dof > 0 else 1.0
    cov = np.atleast_2d(pcov) * scale
    err = np.sqrt(np.clip(np.diag(cov), 0, None))
    return Fit(model, tuple(names), np.asarray(popt, float), err, cov, float(chi2),
               int(dof), float(np.max(np.abs(resid_rel))), data)  # fmt: skip


# -- generalized Newtonian ------------------------------------------------------
class _ViscosityModel:
    """``shear_stress = viscosity(rate) rate`` for models with ``viscosity``."""

    def viscosity(self, rate: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def shear_stress(self, rate: np.ndarray) -> np.ndarray:
        return self.viscosity(rate) * np.asarray(rate, dtype=np.float64)


@dataclass
class CarreauYasuda(_ViscosityModel):
    """Carreau-Yasuda viscosity (module docstring)."""

    eta_0: float
    eta_inf: float
    lam: float
    a: float
    n: float

    def viscosity(self, rate: np.ndarray) -> np.ndarray:
        x = np.abs(np.asarray(rate, dtype=np.float64)) * self.lam
        return self.eta_inf + (self.eta_0 - self.eta_inf) * (1 + x**self.a) ** (
            (self.n - 1) / self.a
        )


@dataclass
class Cross(_ViscosityModel):
    """Cross viscosity (module docstring)."""

    eta_0: float
    eta_inf: float
    lam: float
    m: float

    def viscosity(self, rate: np.ndarray) -> np.ndarray:
        x = np.abs(np.asarray(rate, dtype=np.float64)) * self.lam
        return self.eta_inf + (self.eta_0 - self.eta_inf) / (1 + x**self.m)


_GNF = {
    "carreau_yasuda": (CarreauYasuda, ("eta_0", "eta_inf", "lam", "a", "n")),
    "cross": (Cross, ("eta_0", "eta_inf", "lam", "m")),
}


def fit_flow_curve(
    rate: Any, eta: Any, error: Any, model: str = "carreau_yasuda",
    eta_inf: float | None = 0.0,
) -> Fit:  # fmt: skip
    """Fit a generalized-Newtonian model to a flow curve ``eta(gamma_dot)``.

    Args:
        rate, eta, error: shear rates, viscosities and their standard errors.
        model: ``"carreau_yasuda"`` or ``"cross"``.
        eta_inf: hold ``eta_inf`` at this value (default 0: a flow curve
            rarely reaches the second plateau); None fits it too.
    """
    if model not in _GNF:
        raise ConfigError("model", model, " or ".join(repr(k) for k in _GNF))
    x, y, s = _arrays(rate, eta, error)
    cls, names = _GNF[model]
    free = [n for n in names if not (n == "eta_inf" and eta_inf is not None)]
    if len(x) <= len(free):
        raise ConfigError("rate", len(x), f"more than {len(free)} points")

    def full(p):
        d = dict(zip(free, p, strict=True))
        if eta_inf is not None:
            d["eta_inf"] = eta_inf
        return cls(**{n: d[n] for n in names})

    def f(xx, *p):
        return full(p).viscosity(xx)

    guess = {"eta_0": float(y[np.argmin(x)]), "eta_inf": 0.5 * float(y.min()),
             "lam": 1 / float(np.median(x)), "a": 2.0, "n": 0.5, "m": 1.0}  # fmt: skip
    lo = {"eta_0": 0, "eta_inf": 0, "lam": 0, "a": 0.1, "n": -1.0, "m": 0.1}
    hi = {"eta_0": np.inf, "eta_inf": np.inf, "lam": np.inf, "a": 10, "n": 1.5,
          "m": 10}  # fmt: skip
    # a guess inside the bounds whatever the data (noisy points may be < 0)
    p0 = [min(max(guess[n], lo[n] + 1e-9), hi[n] - 1e-9) for n in free]
    if "eta_0" in free:
        p0[free.index("eta_0")] = max(float(np.median(np.abs(y))), 1e-12)
    popt, pcov = curve_fit(
        f, x, y, p0=p0, sigma=s, absolute_sigma=True,
        bounds=([lo[n] for n in free], [hi[n] for n in free]), maxfev=20000,
    )  # fmt: skip
    res = (f(x, *popt) - y) / s
    return _finish(full(popt), free, popt, pcov, (f(x, *popt) - y) / y,
                   float(np.sum(res**2)), len(x) - len(free),
                   {"rate": x, "eta": y, "error": s})  # fmt: skip


# -- linear viscoelasticity -----------------------------------------------------
@dataclass
class MaxwellSpectrum:
    """A discrete relaxation spectrum (module docstring)."""

    g: np.ndarray  # mode moduli [pressure]
    lam: np.ndarray  # relaxation times [time]

    def relaxation(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        return np.sum(self.g[None, :] * np.exp(-t[:, None] / self.lam[None, :]), 1)

    def moduli(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        wl = np.asarray(omega, dtype=np.float64)[:, None] * self.lam[None, :]
        d = 1 + wl**2
        return np.sum(self.g * wl**2 / d, 1), np.sum(self.g * wl / d, 1)

    @property
    def eta_0(self) -> float:
        return float(np.sum(self.g * self.lam))

    def shear_stress(self, rate: np.ndarray) -> np.ndarray:
        """Steady shear (linear): ``eta_0 gamma_dot``."""
        return self.eta_0 * np.asarray(rate, dtype=np.float64)


def maxwell_times(lo: float, hi: float, per_decade: float = 1.0) -> np.ndarray:
    """Log-spaced relaxation times spanning ``[lo, hi]``."""
    n = max(1, round(per_decade * math.log10(hi / lo)) + 1)
    return np.logspace(math.log10(lo), math.log10(hi), n)


def fit_maxwell(
    omega: Any = None, storage: Any = None, storage_error: Any = None,
    loss: Any = None, loss_error: Any = None, times: Any = None,
    relaxation: Any = None, relaxation_error: Any = None,
    lam: np.ndarray | None = None, per_decade: float = 1.0,
) -> Fit:  # fmt: skip
    """Fit ``g_i >= 0`` of a spectrum with fixed log-spaced ``lam_i`` to
    ``G'(omega), G''(omega)`` and/or ``G(t)`` (bounded linear least squares).

    ``lam`` defaults to :func:`maxwell_times` over ``[1/omega_max,
    1/omega_min]`` (or the times' range), ``per_decade`` per decade. The
    errors are those of the modes left free (``g_i > 0``); a mode at the
    bound ``g_i = 0`` has error 0.
    """
    rows, ys, ss = [], [], []
    if omega is not None:
        w, gp, sp = _arrays(omega, storage, storage_error)
        _, gpp, spp = _arrays(omega, loss, loss_error)
    if times is not None:
        t, gt, st = _arrays(times, relaxation, relaxation_error)
    if lam is None:
        if omega is not None:
            lam = maxwell_times(1 / w.max(), 1 / w.min(), per_decade)
        elif times is not None:
            lam = maxwell_times(max(t[t > 0].min(), 1e-12), t.max(), per_decade)
        else:
            raise ConfigError("omega", None, "moduli G', G'' or a relaxation G(t)")
    lam = np.asarray(lam, dtype=np.float64)
    if omega is not None:
        wl = w[:, None] * lam[None, :]
        rows += [wl**2 / (1 + wl**2), wl / (1 + wl**2)]
        ys += [gp, gpp]
        ss += [sp, spp]
    if times is not None:
        rows.append(np.exp(-t[:, None] / lam[None, :]))
        ys.append(gt)
        ss.append(st)
    A, y, s = np.vstack(rows), np.concatenate(ys), np.concatenate(ss)
    Aw, yw = A / s[:, None], y / s
    sol = lsq_linear(Aw, yw, bounds=(0, np.inf))
    g = sol.x
    free = g > 1e-12 * max(g.max(), 1e-300)
    cov = np.zeros((lam.size, lam.size))
    if free.any():
        J = Aw[:, free]
        cov[np.ix_(free, free)] = np.linalg.pinv(J.T @ J)
    resid = A @ g - y
    chi2 = float(np.sum((resid / s) ** 2))
    names = tuple(f"g_{i}" for i in range(lam.size))
    return _finish(MaxwellSpectrum(g, lam), names, g, cov, resid / np.abs(y),
                   chi2, y.size - int(free.sum()), {"lam": lam})  # fmt: skip


# -- Giesekus -------------------------------------------------------------------
@dataclass
class Giesekus(_ViscosityModel):
    """The Giesekus model with a Newtonian solvent (module docstring)."""

    eta_p: float
    lam: float
    alpha: float
    eta_s: float = 0.0

    def viscosity(self, rate: np.ndarray) -> np.ndarray:
        """Steady shear viscosity (closed form, ``0 < alpha < 1``)."""
        a = self.alpha
        L2 = (self.lam * np.asarray(rate, dtype=np.float64)) ** 2
        with np.errstate(invalid="ignore", divide="ignore"):
            q = 8 * a * (1 - a) * L2
            chi = np.sqrt(np.where(q > 0, (np.sqrt(1 + 2 * q) - 1) / q, 1.0))
        f = (1 - chi) / (1 + (1 - 2 * a) * chi)
        return self.eta_s + self.eta_p * (1 - f) ** 2 / (1 + (1 - 2 * a) * f)

    def diagonal_stress(self, rates: np.ndarray) -> np.ndarray:
        """Polymer stress ``tau_ii`` of a steady diagonal flow ``L_ii =
        rates[i]``: ``alpha x^2 + (1 - 2 lam L_ii) x - 2 lam L_ii = 0`` for
        ``x = c_ii - 1`` (the root that is 0 at rest), ``tau_ii = eta_p x /
        lam``; nan beyond the model's steady range."""
        k = 2 * self.lam * np.asarray(rates, dtype=np.float64)
        b = 1 - k
        a = self.alpha
        with np.errstate(invalid="ignore"):
            x = (-b + np.sqrt(b * b + 4 * a * k)) / (2 * a)
        return self.eta_p * x / self.lam

    def planar_viscosity(self, eps_dot: np.ndarray) -> np.ndarray:
        """``(sigma_xx - sigma_yy) / eps_dot`` in ``L = diag(e, -e, 0)``."""
        e = np.asarray(eps_dot, dtype=np.float64)
        t = [self.diagonal_stress(e), self.diagonal_stress(-e)]
        return (t[0] - t[1]) / e + 4 * self.eta_s

    def uniaxial_viscosity(self, eps_dot: np.ndarray) -> np.ndarray:
        """``(sigma_xx - (sigma_yy + sigma_zz)/2) / eps_dot`` in ``L =
        diag(e, -e/2, -e/2)``."""
        e = np.asarray(eps_dot, dtype=np.float64)
        t = [self.diagonal_stress(e), self.diagonal_stress(-e / 2)]
        return (t[0] - t[1]) / e + 3 * self.eta_s


def fit_giesekus(
    shear: tuple[Any, Any, Any],
    planar: tuple[Any, Any, Any] | None = None,
    uniaxial: tuple[Any, Any, Any] | None = None,
    eta_s: float | None = None,
) -> Fit:
    """Fit ``eta_p, lam, alpha`` (and ``eta_s`` unless given) to the steady
    shear viscosity and, together, planar and/or uniaxial extensional
    viscosities; each data set is ``(rates, values, errors)``."""
    sets = [("shear", shear), ("planar", planar), ("uniaxial", uniaxial)]
    used = [(k, _arrays(*v)) for k, v in sets if v is not None]
    x = np.concatenate([a[0] for _, a in used])
    y = np.concatenate([a[1] for _, a in used])
    s = np.concatenate([a[2] for _, a in used])
    kind = np.concatenate([np.full(a[0].size, i) for i, (_, a) in enumerate(used)])
    methods = [{"shear": "viscosity", "planar": "planar_viscosity",
                "uniaxial": "uniaxial_viscosity"}[k] for k, _ in used]  # fmt: skip
    names = ("eta_p", "lam", "alpha") + (() if eta_s is not None else ("eta_s",))

    def model(p):
        return Giesekus(p[0], p[1], p[2], eta_s if eta_s is not None else p[3])

    def f(_x, *p):
        m = model(p)
        out = np.empty_like(x)
        for i, meth in enumerate(methods):
            sel = kind == i
            out[sel] = getattr(m, meth)(x[sel])
        return np.nan_to_num(out, nan=1e30)

    shear_eta = used[0][1][1]
    p0 = [float(shear_eta.max()), 1.0 / float(np.median(used[0][1][0])), 0.2]
    lo, hi = [0, 0, 1e-4], [np.inf, np.inf, 0.5]
    if eta_s is None:
        p0.append(0.05 * p0[0])
        lo.append(0)
        hi.append(np.inf)
    popt, pcov = curve_fit(f, x, y, p0=p0, sigma=s, absolute_sigma=True,
                           bounds=(lo, hi), maxfev=20000)  # fmt: skip
    fit = f(x, *popt)
    return _finish(model(popt), names, popt, pcov, (fit - y) / y,
                   float(np.sum(((fit - y) / s) ** 2)), y.size - len(names),
                   {k: dict(zip(("rate", "value", "error"), a, strict=True))
                    for k, a in used})  # fmt: skip
