"""Boundary-free viscosity of the SDPD fluid (issue 2; physics.md section 10).

Two measurements of the same quantity, the decay rate nu k^2 of a transverse
velocity mode:

* shear-wave regression (CI): a transverse wave v_x = U sin(k y) is imposed
  on an equilibrated fluid and its amplitude decays as exp(-nu k^2 t)
  (Onsager regression: the same law as the equilibrium autocorrelation),
  averaged over independent replicas;
* equilibrium transverse-current autocorrelation (slow, by hand): no
  perturbation at all, physics.md section 10.
"""

import numpy as np
import pytest

from tests.conftest import make_fluid_sim
from vrheo.measure.correlation import (
    TransverseCurrentSampler,
    fit_decay_rate,
    transverse_viscosity,
)


def shear_wave_rate(seed, edge=8.0, U=4.0, t_end=0.6, every=10):
    sim = make_fluid_sim(dim=2, edge=edge, dt=None, seed=seed)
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
    for seed in range(5):
        a, dts, k = shear_wave_rate(seed)
        amps.append(a)
    amps = np.array(amps)
    rates = np.array([fit_decay_rate(a, dts, floor=0.3) for a in amps])
    nu_rep = rates / k**2
    nu = fit_decay_rate(amps.mean(axis=0), dts, floor=0.3) / k**2
    err = nu_rep.std(ddof=1) / np.sqrt(len(nu_rep))
    eta = 1.0 * nu  # rho0 = 1
    print(f"shear wave kh = {k * 0.8:.3f}: eta = {eta:.3f} +- {err:.3f} (input 3)")
    assert abs(eta - 3.0) < 0.10 * 3.0
    assert err < 0.05 * 3.0


@pytest.mark.validation
@pytest.mark.slow
def test_transverse_current_autocorrelation_recovers_eta():
    sim = make_fluid_sim(dim=2, edge=8.0, dt=None, seed=3)
    sim.run(1000)
    sampler = TransverseCurrentSampler(modes=(1, 2), period=10)
    sim.add(sampler)
    sim.run(200_000)  # ~5 min on 2 cores; measured eta = 2.97 +- 0.25 (n = 1)
    res = transverse_viscosity(sampler, rho=1.0, kT=1.0, n_blocks=8)
    for r in res:
        print(
            f"n={r.n} kh={r.k * 0.8:.3f}: eta = {r.eta:.3f} +- {r.eta_err:.3f}, "
            f"<|j|^2>/NmkT = {r.c0_over_NmkT:.3f}"
        )
    r1 = res[0]
    assert abs(r1.eta - 3.0) < 0.10 * 3.0
    assert abs(r1.c0_over_NmkT - 1.0) < 0.1
