"""A stress table for cells that behave Newtonian: fewer micro calls.

An HMM solver asks its cells for the stress at every macro step. When the
fluid is Newtonian, the answer is known once its viscosity is:

.. math::
    \\boldsymbol\\sigma(\\mathbf L) = -p\\,\\mathbf I + 2\\eta\\,\\mathbf D,
    \\qquad \\mathbf D = (\\mathbf L + \\mathbf L^T)/2.

:class:`NewtonianTable` collects the cells' responses, estimates ``eta``
from each (``eta_k = tau_k : D_k / (2 D_k : D_k)`` with ``tau_k`` the
deviatoric stress) and ``p``, and answers in the cells' place once it is
*ready*:

* at least ``min_entries`` entries with ``D != 0``, at two or more rates
  ``|D|`` at least a factor 1.5 apart;
* the viscosity known to ``tolerance`` (``sem(eta) <= tolerance eta``);
* Newtonian within ``tolerance``: every entry's ``eta_k`` within
  ``tolerance eta + n_sigma sem(eta_k)`` of ``eta``, and the entries of the
  upper and lower half of the rates agreeing within
  ``tolerance eta + n_sigma`` of their combined errors (shear thinning or
  thickening fails this).

It answers only for rates up to the largest it has seen (no extrapolation),
and keeps checking new entries: an entry that breaks the Newtonian test
makes it not ready again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..flow.schedule import as_gradient
from .cell import CellResponse, MicroCell


@dataclass(frozen=True)
class TableEntry:
    """One response's viscosity estimate."""

    rate: float  # |D| = sqrt(D:D) [1/time]
    eta: float
    eta_error: float
    pressure: float
    pressure_error: float


def _strain_rate(L: np.ndarray) -> np.ndarray:
    return 0.5 * (L + L.T)


def entry_from(L: np.ndarray, resp: CellResponse) -> TableEntry:
    """The viscosity and pressure estimates of one response at gradient ``L``."""
    D = resp.stress.shape[0]
    S = _strain_rate(np.asarray(L)[:D, :D])
    sig, err = resp.stress, resp.stress_error
    p = -float(np.trace(sig)) / D
    p_err = float(np.sqrt(np.sum(np.diag(err) ** 2))) / D
    dd = float(np.sum(S * S))
    if dd == 0.0:
        return TableEntry(0.0, math.nan, math.nan, p, p_err)
    tau = sig + p * np.eye(D)
    eta = float(np.sum(tau * S)) / (2.0 * dd)
    eta_err = float(np.sqrt(np.sum((S * err) ** 2))) / (2.0 * dd)
    return TableEntry(math.sqrt(dd), eta, eta_err, p, p_err)


def _weighted(values: np.ndarray, errors: np.ndarray) -> tuple[float, float]:
    """Inverse-variance weighted mean and its error."""
    ok = np.isfinite(values) & np.isfinite(errors) & (errors > 0)
    if not ok.any():
        return math.nan, math.nan
    w = 1.0 / errors[ok] ** 2
    return float(np.sum(w * values[ok]) / w.sum()), float(1.0 / math.sqrt(w.sum()))


class NewtonianTable:
    """Answers ``sigma(L)`` for a Newtonian fluid once it has seen enough.

    Args:
        tolerance: relative precision and linearity required of ``eta``
            (default 3 %).
        min_entries: entries with ``D != 0`` needed before it answers.
        n_sigma: statistical allowance of the Newtonian test.
    """

    def __init__(
        self, tolerance: float = 0.03, min_entries: int = 8, n_sigma: float = 3.0
    ) -> None:
        if not (0 < tolerance < 1):
            raise ConfigError("tolerance", tolerance, "a fraction in (0, 1)")
        if not (isinstance(min_entries, int) and min_entries >= 2):
            raise ConfigError("min_entries", min_entries, "an integer >= 2")
        self.tolerance = float(tolerance)
        self.min_entries = int(min_entries)
        self.n_sigma = float(n_sigma)
        self.entries: list[TableEntry] = []
        self.answered = 0

    def calibrate(
        self,
        cell: MicroCell,
        gradients: list[object],
        duration: float,
        calls: int = 4,
        discard: float = 0.0,
    ) -> None:
        """Fill the table up front: ``calls`` calls of ``duration`` at each
        gradient (in turn), run on ``cell`` (e.g. a warm copy of the relaxed
        cell); the first call at each gradient also discards ``discard``."""
        for L in gradients:
            for k in range(calls):
                r = cell.advance(L, duration, discard=discard if k == 0 else 0.0)
                self.add(L, r)

    def add(self, L: object, resp: CellResponse) -> None:
        """Add a simulated response at gradient ``L``."""
        D = resp.stress.shape[0]
        self.entries.append(entry_from(as_gradient(L, D)[:D, :D], resp))

    def _arrays(self) -> tuple[np.ndarray, ...]:
        e = [x for x in self.entries if x.rate > 0 and math.isfinite(x.eta)]
        return (
            np.array([x.rate for x in e]),
            np.array([x.eta for x in e]),
            np.array([x.eta_error for x in e]),
        )

    def viscosity(self) -> tuple[float, float]:
        """``(eta, sem)``: the weighted mean of the entries' estimates."""
        _, eta, err = self._arrays()
        return _weighted(eta, err)

    def pressure(self) -> tuple[float, float]:
        """``(p, sem)`` over every entry."""
        p = np.array([x.pressure for x in self.entries])
        e = np.array([x.pressure_error for x in self.entries])
        return _weighted(p, e)

    @property
    def max_rate(self) -> float:
        """The largest ``|D|`` seen (the table does not extrapolate)."""
        rates = self._arrays()[0]
        return float(rates.max()) if rates.size else 0.0

    def status(self) -> tuple[bool, str]:
        """``(ready, reason)``."""
        rate, eta_k, err_k = self._arrays()
        if rate.size < self.min_entries:
            return False, f"{rate.size} of {self.min_entries} entries"
        if rate.max() < 1.5 * rate.min():
            return False, "all entries at one rate"
        eta, sem = self.viscosity()
        tol = self.tolerance * abs(eta)
        if not sem <= tol:
            return False, f"eta = {eta:.4g} +- {sem:.2g}, wider than {tol:.2g}"
        worst = np.abs(eta_k - eta) - self.n_sigma * err_k
        if np.any(worst > tol):
            return (
                False,
                f"an entry off by {worst.max() + self.n_sigma:.3g} > tolerance",
            )
        mid = float(np.median(rate))
        lo, hi = rate <= mid, rate > mid
        if lo.any() and hi.any():
            a, ea = _weighted(eta_k[lo], err_k[lo])
            b, eb = _weighted(eta_k[hi], err_k[hi])
            if abs(a - b) > tol + self.n_sigma * math.hypot(ea, eb):
                return False, f"eta depends on the rate ({a:.4g} vs {b:.4g})"
        return True, f"eta = {eta:.4g} +- {sem:.2g}"

    @property
    def ready(self) -> bool:
        """True when the table answers (see the module docstring)."""
        return self.status()[0]

    def covers(self, L: object, dim: int) -> bool:
        """True when the table is ready and ``|D(L)|`` is within its rates."""
        S = _strain_rate(as_gradient(L, dim)[:dim, :dim])
        return math.sqrt(float(np.sum(S * S))) <= self.max_rate and self.ready

    def stress(self, L: object, dim: int, time: float = math.nan) -> CellResponse:
        """``-p I + 2 eta D(L)`` with its error, as a ``CellResponse`` of
        ``source = "table"``."""
        Lm = as_gradient(L, dim)[:dim, :dim]
        S = _strain_rate(Lm)
        eta, sem = self.viscosity()
        p, p_err = self.pressure()
        sig = -p * np.eye(dim) + 2.0 * eta * S
        err = np.sqrt((2.0 * sem * S) ** 2 + (p_err * np.eye(dim)) ** 2)
        self.answered += 1
        return CellResponse(
            stress=sig, stress_error=err, n_eff=math.inf, n_samples=0,
            gradient=Lm.copy(), imposed=Lm.copy(), time=time, steps=0,
            wall_s=0.0, source="table",
        )  # fmt: skip
