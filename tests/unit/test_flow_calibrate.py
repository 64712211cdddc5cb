"""Calibration helpers: velocity decay (N_u) and the Omega_bc check (l_bc)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import make_fluid_sim
from vrheo.flow.calibrate import (
    DecayResult,
    bc_velocity_check,
    choose_l_bc,
    choose_update_period,
    reverse_poiseuille,
    velocity_decay,
)
from vrheo.flow.domain import FlowDomain
from vrheo.flow.fields import planar_extension
from vrheo.flow.metrics import FlowFieldSampler


def test_reverse_poiseuille_profile():
    f = reverse_poiseuille(2.0, 4.0)
    y = np.array([0.0, 1.0, 2.0, 3.0, 3.5])
    x = np.zeros((5, 3))
    x[:, 1] = y
    np.testing.assert_allclose(f(x)[:, 0], [0.0, 2.0, 0.0, -2.0, -1.5])


def test_update_period_logic():
    steps = np.arange(0, 60, 10)
    r = DecayResult(steps, steps * 1e-3, np.array([1, 0.99, 0.97, 0.96, 0.94, 0.9]))
    assert r.update_period(0.95) == 30
    assert r.update_period(0.5) == 50
    r2 = DecayResult(steps, steps * 1e-3, np.array([1, 0.9, 0.8, 0.7, 0.6, 0.5]))
    assert choose_update_period({1.0: r, 3.0: r2}) == 0


def test_velocity_decay_follows_viscous_relaxation():
    # free decay of a reverse Poiseuille flow in a periodic box; the first
    # Fourier mode (99.9 % of the profile's energy) decays as exp(-nu k^2 t)
    sim = make_fluid_sim(dim=2, edge=4.8, seed=3, dt=None)
    L = sim.state.box.lengths[1]
    res = velocity_decay(sim, reverse_poiseuille(8.0, L), n_steps=300, sample_every=10)
    assert res.ratio[0] == 1.0
    assert res.steps[-1] == 300 and res.times[1] == pytest.approx(10 * sim.dt)
    tau_theory = 1.0 / (sim.fluid.nu * (2 * np.pi / L) ** 2)
    assert res.relaxation_time() == pytest.approx(tau_theory, rel=0.25)
    n_u = res.update_period(0.95)
    # exp(-t/tau) >= 0.95 for t <= 0.051 tau
    assert 0.5 * 0.051 * tau_theory <= n_u * sim.dt <= 2 * 0.051 * tau_theory


def test_bc_velocity_check_on_synthetic_samples():
    dom = FlowDomain(1.6, 0.8, 0.8, 0.2, 2)
    f = planar_extension(1.0, x_c=dom.center)
    checks = {}
    for l_bc, factor in ((0.8, 0.9), (1.6, 0.97), (2.4, 1.0)):
        s = FlowFieldSampler(dom, f, bin_size=0.4, region="bc")
        pos = np.repeat(s.centres, 2, axis=0)
        s.sample(pos, factor * f(pos), np.ones(len(pos)), np.ones(len(pos)))
        checks[l_bc] = bc_velocity_check(s)
        assert checks[l_bc]["ratio"] == pytest.approx(factor)
        assert checks[l_bc]["min_bin_ratio"] == pytest.approx(factor)
    assert checks[0.8]["passed"] == 0.0 and checks[1.6]["passed"] == 1.0
    assert choose_l_bc(checks) == 1.6
    assert choose_l_bc({0.8: checks[0.8]}) is None
