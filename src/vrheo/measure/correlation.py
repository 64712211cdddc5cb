"""Equilibrium viscosity from transverse-current autocorrelations.

docs/theory.md section 10.

For a wavevector ``k = 2 pi n / L_b`` along axis b and a velocity component a
perpendicular to it,

.. math::  j_a(k,t) = \\sum_i m_i v_{a,i} e^{i k r_{b,i}},\\qquad
    \\frac{\\langle j_a(k,t) j_a^*(k,0)\\rangle}{\\langle|j_a(k)|^2\\rangle}
    = e^{-\\nu k^2 t},\\qquad \\langle|j_a|^2\\rangle = N m k_BT

in the hydrodynamic limit, so the decay rate gives the kinematic viscosity
``nu = eta/rho`` with no boundary condition at all (Palmer 1994; Hess 2002).
At finite ``k h`` the SDPD viscosity is wavenumber dependent: report several
``n`` and extrapolate to ``k -> 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class TransverseCurrentSampler:
    """Post-step operation recording ``j_a(k_b, t)`` for the transverse pairs (a, b).

    Args:
        modes: wavenumber indices n (k = 2 pi n / L_b).
        period: sampling interval [steps].
    """

    category = "sampler"

    def __init__(self, modes: tuple[int, ...] = (1, 2), period: int = 10) -> None:
        self.modes = tuple(int(n) for n in modes)
        self.period = int(period)
        self.samples: list[np.ndarray] = []
        self.times: list[float] = []
        self.pairs: list[tuple[int, int]] = []
        self.dt_sample = 0.0
        self.L = np.ones(3)
        self.n_mobile = 0
        self.mass = 1.0

    def attach(self, sim) -> None:
        """Set up the (velocity component, wavevector axis) pairs for the box."""
        dim = sim.state.dim
        self.pairs = [(a, b) for a in range(dim) for b in range(dim) if a != b]
        self.L = sim.L.copy()
        self.dt_sample = self.period * sim.dt
        self.n_mobile = int(sim.state.mobile.sum())
        self.mass = float(sim.state.mass[sim.state.mobile].mean())

    def __call__(self, sim) -> None:
        """Record one sample of every (a, b, n) current."""
        st = sim.state
        mob = st.mobile
        mv = st.mass[mob, None] * st.vel[mob]
        x = st.pos[mob]
        row = np.empty((len(self.pairs), len(self.modes)), dtype=np.complex128)
        for p, (a, b) in enumerate(self.pairs):
            for q, n in enumerate(self.modes):
                k = 2.0 * np.pi * n / self.L[b]
                row[p, q] = np.sum(mv[:, a] * np.exp(1j * k * x[:, b]))
        self.samples.append(row)
        self.times.append(sim.time)

    def series(self) -> np.ndarray:
        """(n_samples, n_pairs, n_modes) complex currents."""
        return np.array(self.samples)


@dataclass(frozen=True)
class TransverseViscosity:
    """Result of a transverse-current fit for one wavenumber index."""

    n: int
    k: float
    nu: float
    nu_err: float
    eta: float
    eta_err: float
    c0_over_NmkT: float


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Time-origin averaged <x(t) x*(0)> (real part) for lags 0..max_lag-1, via FFT."""
    n = x.shape[0]
    f = np.fft.fft(x - 0.0, n=2 * n, axis=0)
    acf = np.fft.ifft(f * np.conj(f), axis=0)[:max_lag].real
    norm = (n - np.arange(max_lag)).reshape((-1,) + (1,) * (x.ndim - 1))
    return acf / norm


def fit_decay_rate(c: np.ndarray, dt: float, floor: float = 0.3) -> float:
    """Rate lambda of c(t)/c(0) = exp(-lambda t) from a log-linear fit through
    the origin over the lags where c/c(0) stays above ``floor``."""
    g = c / c[0]
    stop = np.argmax(g < floor) if np.any(g < floor) else len(g)
    stop = max(stop, 3)
    t = np.arange(stop) * dt
    y = np.log(np.clip(g[:stop], 1e-12, None))
    return float(-(t @ y) / (t @ t))


def transverse_viscosity(
    sampler: TransverseCurrentSampler,
    rho: float,
    kT: float,
    n_blocks: int = 5,
    equilibration: int = 0,
    floor: float = 0.3,
) -> list[TransverseViscosity]:
    """Kinematic and shear viscosity per wavenumber index, with jackknife errors.

    The time series is cut into ``n_blocks`` blocks; each block gives an
    autocorrelation (all time origins, lags up to a quarter of the block).
    The block-averaged, mode-averaged normalised correlation is fitted by
    ``exp(-nu k^2 t)`` over the lags where it exceeds ``floor``; the error is
    the leave-one-block-out jackknife. The statistical error is fundamental:
    about ``sqrt(2/(nu k^2 T))`` per real mode for a run of duration T.

    Args:
        sampler: a filled ``TransverseCurrentSampler``.
        rho: mean mass density (eta = rho nu).
        kT: thermal energy, for the static check <|j|^2> = N m kT.
        n_blocks: number of blocks (>= 2).
        equilibration: samples discarded at the start.
        floor: lower bound of c(t)/c(0) used in the fit.
    """
    j = sampler.series()[equilibration:]
    block_len = j.shape[0] // n_blocks
    max_lag = max(8, block_len // 4)
    out = []
    for q, n in enumerate(sampler.modes):
        k2 = np.array([(2 * np.pi * n / sampler.L[b]) ** 2 for (_, b) in sampler.pairs])
        acfs = np.array(
            [
                autocorrelation(j[b * block_len : (b + 1) * block_len, :, q], max_lag)
                for b in range(n_blocks)
            ]
        )  # (blocks, lags, pairs)

        def nu_of(blocks: np.ndarray, k2: np.ndarray = k2) -> float:
            c = blocks.mean(axis=0)  # (lags, pairs)
            # scale each mode's time axis by its k^2 (non-cubic boxes): fit the
            # rate per mode on the averaged correlation, then nu = rate / k^2
            nus = [
                fit_decay_rate(c[:, p], sampler.dt_sample, floor) / k2[p]
                for p in range(c.shape[1])
            ]
            return float(np.mean(nus))

        nu = nu_of(acfs)
        jack = np.array([nu_of(np.delete(acfs, b, axis=0)) for b in range(n_blocks)])
        err = float(
            np.sqrt((n_blocks - 1) / n_blocks * ((jack - jack.mean()) ** 2).sum())
        )
        static = float(acfs[:, 0, :].mean() / (sampler.n_mobile * sampler.mass * kT))
        k = float(np.sqrt(k2.mean()))
        out.append(TransverseViscosity(n, k, nu, err, rho * nu, rho * err, static))
    return out
