"""Boundary-free viscosity of the SDPD fluid (docs/theory.md section 10).

Two measurements of the same quantity, the decay rate nu k^2 of a transverse
velocity mode:

* shear-wave regression (CI): a transverse wave v_x = U sin(k y) is imposed
  on an equilibrated fluid and its amplitude decays as exp(-nu k^2 t)
  (Onsager regression: the same law as the equilibrium autocorrelation),
  averaged over independent replicas;
* equilibrium transverse-current autocorrelation (slow, by hand): no
  perturbation at all, docs/theory.md section 10.
"""

import numpy as np
import pytest

from tests.conftest import make_fluid_sim
from vrheo.measure.correlation import (
    TransverseCurrentSampler,
    fit_decay_rate,
    transverse_viscosity,
)
from vrheo.measure.statistics import MeanWithError

from .checks import FLUID_ETA_OVER_INPUT, check_below, check_close, t_sigma
from .checks import seed as run_seed


def shear_wave_rate(seed, edge=8.0, U=4.0, t_end=0.6, every=10):
    sim = make_fluid_sim(dim=2, edge=edge, dt=None, seed=run_seed(seed))
    sim.run(300)  # thermalise the lattice
    st = sim.state
    k = 2 * np.pi / edge
    st.vel[:, 0] += U * np.sin(k * st.pos[:, 1])
    sim.invalidate_forces()
    amps = []
    n_samples = int(t_end / (every * sim.dt))
    for _ in range(n_samples + 1):
        a = (
            2
            * (st.mass * st.vel[:, 0] * np.sin(k * st.pos[:, 1])).sum()
            / st.mass.sum()
        )
        amps.append(a)
        sim.run(every)
    return np.array(amps), every * sim.dt, k


@pytest.mark.validation
def test_shear_wave_decay_recovers_input_viscosity():
    amps = []
    for seed in range(24):
        a, dts, k = shear_wave_rate(seed)
        amps.append(a)
    amps = np.array(amps)
    rates = np.array([fit_decay_rate(a, dts, floor=0.3) for a in amps])
    nu_rep = rates / k**2
    nu = fit_decay_rate(amps.mean(axis=0), dts, floor=0.3) / k**2
    err = nu_rep.std(ddof=1) / np.sqrt(len(nu_rep))
    eta = 1.0 * nu  # rho0 = 1
    print(f"shear wave kh = {k * 0.8:.3f}: eta = {eta:.3f} +- {err:.3f} (input 3)")
    # the same quantity as the k -> 0 reference (kh = 0.63 read 1.038 +- 0.006
    # with 320 replicas, docs/validation.md); CI tolerance 10 % of eta
    est = MeanWithError(eta / 3.0, err / 3.0, n=len(nu_rep))
    check_close(
        "shear-wave eta/eta_in (kh 0.63)", est, FLUID_ETA_OVER_INPUT, 0.10,
        n_sigma=t_sigma(len(nu_rep) - 1),
    )  # fmt: skip


ACF_BLOCKS = 8


def transverse_current_eta(steps, seed=3):
    sim = make_fluid_sim(dim=2, edge=8.0, dt=None, seed=run_seed(seed))
    sim.run(1000)
    sampler = TransverseCurrentSampler(modes=(1, 2), period=10)
    sim.add(sampler)
    sim.run(steps)
    res = transverse_viscosity(sampler, rho=1.0, kT=1.0, n_blocks=ACF_BLOCKS)
    for r in res:
        print(
            f"\nn={r.n} kh={r.k * 0.8:.3f}: eta = {r.eta:.3f} +- {r.eta_err:.3f}, "
            f"<|j|^2>/NmkT = {r.c0_over_NmkT:.3f}"
        )
    return res[0]


def check_transverse_current(steps, eta_tol, sum_rule_tol):
    """eta of the smallest-k mode against the fluid's own viscosity (Student-t
    3-sigma quantile of the block jackknife), and the static sum rule."""
    r1 = transverse_current_eta(steps)
    est = MeanWithError(r1.eta / 3.0, r1.eta_err / 3.0)
    check_close(
        "transverse ACF eta/eta_in (kh 0.63)", est, FLUID_ETA_OVER_INPUT, eta_tol,
        n_sigma=t_sigma(ACF_BLOCKS - 1),
    )  # fmt: skip
    check_below("|<|j|^2>/NmkT - 1|", abs(r1.c0_over_NmkT - 1.0), sum_rule_tol)


@pytest.mark.validation
def test_transverse_current_autocorrelation_ci():
    """Equilibrium transverse-current ACF, 8 x 8, 40000 steps (~2 min).

    No flow at all: eta from the decay of the smallest-k mode against the
    fluid's own viscosity at the Student-t (7 dof) 3-sigma quantile of
    its 8-block jackknife error. At CI precision that error is ~15 % of eta
    (it is fundamental, ~sqrt(2/(nu k^2 T))), so the documented CI tolerance
    is 80 %: a check of the method and its pipeline, not of the 10 % claim,
    which needs ~2e6 steps. The static <|j|^2> = N m kT within 15 %
    (a sanity bound).
    """
    # the static sum rule has no error bar of its own: the mode amplitudes
    # decorrelate in ~0.5 time units, so 4e4 steps (30 units) scatter it by
    # ~5 %; 0.15 is a sanity bound (half the noise, kT/2, reads 0.5)
    check_transverse_current(40_000, eta_tol=0.8, sum_rule_tol=0.15)


@pytest.mark.validation
@pytest.mark.slow
def test_transverse_current_autocorrelation_recovers_eta():
    # ~5 min on 2 cores; 2.97 +- 0.25 (5 blocks). The error (~7 % of eta)
    # resolves 40 % at 3 sigma (Student t, 7 dof); 10 % needs ~2e6 steps
    check_transverse_current(200_000, eta_tol=0.4, sum_rule_tol=0.10)


def shear_wave_viscosity(edge, n_rep, seed0=100):
    """eta (mean, sem over replicas) of shear waves of wavelength ``edge``.

    The decay is followed down to 0.3 of the initial amplitude; t_end scales
    with 1/(nu k^2) so every edge samples the same part of the decay.
    """
    t_end = 0.6 * (edge / 8.0) ** 2
    amps = []
    for r in range(n_rep):
        a, dts, k = shear_wave_rate(seed0 + r, edge=edge, t_end=t_end)
        amps.append(a)
    amps = np.array(amps)
    nu = np.array([fit_decay_rate(a, dts, floor=0.3) for a in amps]) / k**2
    return nu.mean(), nu.std(ddof=1) / np.sqrt(n_rep), k


@pytest.mark.validation
@pytest.mark.slow
def test_shear_wave_viscosity_extrapolated_to_zero_wavenumber():
    """Boundary-free eta at k -> 0 to ~2 % (reference for the BC method; ~15 min).

    SDPD's transverse viscosity depends on k (docs/validation.md: the
    equilibrium ACF reads 2.79 at kh = 1.26, 2.97 at kh = 0.63). Shear waves
    at kh = 0.63 (8 x 8, 320 replicas) and 1.26 (4 x 4, 120 replicas),
    extrapolated with eta(k) = eta_0 + a k^2: eta_0 = (4 eta(k_1) - eta(2 k_1))/3.
    """
    e8, s8, k8 = shear_wave_viscosity(8.0, 320)
    e4, s4, k4 = shear_wave_viscosity(4.0, 120, seed0=1000)
    eta0 = (4 * e8 - e4) / 3
    err0 = np.hypot(4 * s8, s4) / 3
    print(
        f"\nshear waves: kh = {k8 * 0.8:.3f}: eta = {e8:.4f} +- {s8:.4f}; "
        f"kh = {k4 * 0.8:.3f}: eta = {e4:.4f} +- {s4:.4f}; "
        f"k -> 0: eta_0 = {eta0:.4f} +- {err0:.4f} (eta_0/eta = {eta0 / 3:.4f})"
    )
    # the reference value of the CI tests (checks.FLUID_ETA_OVER_INPUT) is
    # this measurement: a new run must reproduce it at 3 combined sigma
    est = MeanWithError(eta0 / 3.0, err0 / 3.0)
    check_close("shear waves k -> 0 eta/eta_in", est, FLUID_ETA_OVER_INPUT, 0.06)
    check_below("shear waves k -> 0 relative error", err0 / eta0, 0.02)
