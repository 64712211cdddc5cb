"""Equilibrium validation of the paper's SDPD fluid (docs/theory.md section 10).

Targets: m<|v|^2>/D = kT within 2 % in 2D and 3D, with both noise
distributions; density uniform to the expected (compressibility) fluctuation.
"""

import numpy as np
import pytest

from tests.conftest import make_fluid_sim
from vrheo.measure.statistics import mean_with_error
from vrheo.measure.thermo import kinetic_temperature

from .checks import check_close
from .checks import seed as run_seed


def run_equilibrium(dim, noise, steps, sample_every, edge):
    sim = make_fluid_sim(dim=dim, edge=edge, dt=None, seed=run_seed(21), noise=noise)
    sim.run(steps // 5)  # relax the lattice
    st = sim.state
    # the smallest wavevectors of the box: (1,0,0), (0,1,0), (1,1,0) 2 pi / L
    ks = [np.array(v) * 2 * np.pi / edge for v in ([1, 0, 0], [0, 1, 0], [1, 1, 0])]
    kts, sk = [], []
    for _ in range(steps // sample_every):
        sim.run(sample_every)
        kts.append(kinetic_temperature(st.vel, st.mass, dim))
        sk.append([abs(np.exp(1j * (st.pos @ k)).sum()) ** 2 / st.n for k in ks])
    return sim, np.array(kts), np.array(sk)


@pytest.mark.validation
@pytest.mark.parametrize("noise", ["uniform", "gaussian"])
@pytest.mark.parametrize(("dim", "edge", "steps"), [(2, 6.4, 3000), (3, 2.4, 1200)])
def test_equipartition_and_uniform_density(dim, edge, steps, noise):
    sim, kts, sk = run_equilibrium(dim, noise, steps, 20, edge)
    kT = sim.fluid.kT
    est = mean_with_error(kts, equilibrate=False)
    print(f"{dim}D {noise}: kT_kin = {est} (target {kT})")
    check_close(f"{dim}D {noise} kT_kin/kT", est.scaled(1 / kT), 1.0, max_tol=0.02)
    # density uniform to the expected fluctuation: the long-wavelength static
    # structure factor S(k -> 0) = kT/(m c^2) (isothermal compressibility of a
    # fluid of sound speed c); a random (Poisson) arrangement would give S = 1
    m = sim.state.mass[0]
    s0 = kT / (m * sim.fluid.c**2)
    s_k = sk.mean()
    s_err = sk.mean(axis=1).std(ddof=1) / np.sqrt(sk.shape[0])
    print(f"  S(k_min) = {s_k:.4g} +- {s_err:.2g}, kT/(m c^2) = {s0:.4g}")
    # in the 2.4^3 box (3D) the smallest k has k h = 2.1, beyond the
    # long-wavelength limit, where S(k) rises above S(0): a looser upper bound
    kh = 2 * np.pi / edge * sim.fluid.h
    assert 0.6 * s0 < s_k < (1.7 if kh < 1.5 else 2.5) * s0
    rho = sim.state.mass * sim.state.d
    assert abs(rho.mean() - 1.0) < 0.03
