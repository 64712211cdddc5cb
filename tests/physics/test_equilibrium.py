"""Equilibrium validation of the SDPD fluid (paper parameters), physics.md 10.

Targets (issue 2): m<|v|^2>/D = kT within 2 % in 2D and 3D, with both noise
distributions; density uniform to the expected (compressibility) fluctuation.
"""

import numpy as np
import pytest

from tests.conftest import make_fluid_sim
from vrheo.measure.thermo import kinetic_temperature


def run_equilibrium(dim, noise, steps, sample_every, edge):
    sim = make_fluid_sim(dim=dim, edge=edge, dt=None, seed=21, noise=noise)
    sim.run(steps // 5)  # relax the lattice
    st = sim.state
    kts, comp = [], []
    nbins = 2
    V_bin = sim.state.box.volume / nbins**dim
    for _ in range(steps // sample_every):
        sim.run(sample_every)
        kts.append(kinetic_temperature(st.vel, st.mass, dim))
        comp.append(st.vel[:, :dim].copy())
        idx = np.floor(st.pos[:, :dim] / (edge / nbins)).astype(int).clip(0, nbins - 1)
        flat = np.ravel_multi_index(idx.T, (nbins,) * dim)
        counts = np.bincount(flat, minlength=nbins**dim)
        comp[-1] = counts
    kts = np.array(kts)
    counts = np.array(comp)
    return sim, kts, counts, V_bin


@pytest.mark.validation
@pytest.mark.parametrize("noise", ["uniform", "gaussian"])
@pytest.mark.parametrize(("dim", "edge", "steps"), [(2, 6.4, 3000), (3, 2.4, 1200)])
def test_equipartition_and_uniform_density(dim, edge, steps, noise):
    sim, kts, counts, V_bin = run_equilibrium(dim, noise, steps, 20, edge)
    kT = sim.fluid.kT
    mean = kts.mean()
    # samples 20 steps apart are nearly independent for this observable
    sem = kts.std(ddof=1) / np.sqrt(len(kts))
    print(f"{dim}D {noise}: kT_kin = {mean:.4f} +- {sem:.4f} (target {kT})")
    assert abs(mean - kT) < 0.02 * kT
    assert abs(mean - kT) < 4 * sem + 0.005
    # bin-count variance / mean -> S(0) = kT/(m c^2) for a fluid of sound
    # speed c (compressibility route); the discrete lattice memory and finite
    # bins allow a factor of a few either way, a Poisson fluid (S = 1) fails
    m = sim.state.mass[0]
    s0 = kT / (m * sim.fluid.c**2)
    s_bin = counts.var(axis=0).mean() / counts.mean()
    print(f"  S_bin = {s_bin:.4g}, kT/(m c^2) = {s0:.4g}")
    assert s_bin < 5 * s0
    rel = np.abs(counts.mean(axis=0) / counts.mean() - 1).max()
    assert rel < 0.01
    rho = sim.state.mass * sim.state.d
    assert abs(rho.mean() - 1.0) < 0.03
