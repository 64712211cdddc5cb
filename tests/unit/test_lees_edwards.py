"""Lees-Edwards simulation: offset, neighbour list vs brute force, shear profile."""

from __future__ import annotations

import numpy as np
import pytest

import vrheo as vr
from vrheo.neighbors.brute_force import brute_force_pairs
from vrheo.simulation.lees_edwards import LeesEdwardsSimulation


def _le_sim(gamma_dot, edges=(3.2, 3.2), seed=1, add_profile=True, kT=1.0):
    box = vr.Box(edges)
    pos = vr.lattice_positions(box, 0.2)
    n = pos.shape[0]
    m = box.volume / n
    vel = vr.maxwell_boltzmann(n, box.dim, kT, m, seed)
    st = vr.State(box, pos, vel, mass=m)
    fluid = vr.SDPDFluid(box.dim, 0.8, kT=kT)
    return LeesEdwardsSimulation(
        st, fluid, gamma_dot, add_profile=add_profile, seed=seed
    )


def test_offset_advances_and_wraps():
    sim = _le_sim(5.0)
    Lx, Ly = sim.L[0], sim.L[1]
    assert sim.le_dv == pytest.approx(5.0 * Ly)
    sim.run(200)
    expect = (5.0 * Ly * sim.dt * 200) % Lx
    assert sim.le_offset == pytest.approx(expect, abs=1e-9)
    assert 0.0 <= sim.le_offset < Lx


def test_neighbor_list_equals_brute_force_with_offset():
    sim = _le_sim(4.0, edges=(3.2, 4.0), seed=3)
    sim.run(150)
    assert sim.le_offset > 0.3
    st = sim.state
    ref = brute_force_pairs(st.pos, sim.L, 2, sim.fluid.h, sim.le_offset)
    got = sim.nlist.pairs()
    # the list radius is h + skin: its pairs within h are exactly the brute ones
    d = st.pos[got[:, 0]] - st.pos[got[:, 1]]
    cross = np.rint(d[:, 1] / sim.L[1])
    d[:, 1] -= cross * sim.L[1]
    d[:, 0] -= cross * sim.le_offset
    d[:, 0] -= sim.L[0] * np.rint(d[:, 0] / sim.L[0])
    within = (d[:, :2] ** 2).sum(axis=1) < sim.fluid.h**2
    np.testing.assert_array_equal(got[within], ref)


def test_momentum_is_conserved_across_the_sliding_face():
    sim = _le_sim(3.0, seed=4)
    st = sim.state
    p0 = (st.mass[:, None] * st.vel).sum(axis=0)
    sim.run(300)
    p1 = (st.mass[:, None] * st.vel).sum(axis=0)
    # a particle crossing the face changes v_x by -+ gamma_dot L_y: momentum in
    # the streaming frame is conserved, i.e. up to multiples of m gamma_dot L_y
    jump = st.mass[0] * sim.le_dv
    k = (p1[0] - p0[0]) / jump
    assert abs(k - round(k)) < 1e-6
    assert abs(p1[1] - p0[1]) < 1e-9


def test_linear_profile_develops_from_rest():
    gamma_dot = 2.0
    sim = _le_sim(gamma_dot, seed=5, add_profile=False, kT=0.05)
    Ly = sim.L[1]
    # viscous time L_y^2 / (pi^2 nu) ~ 0.35; run ~ 6 of them
    sim.run(int(2.0 / sim.dt))
    st = sim.state
    y = st.pos[:, 1]
    v = st.vel[:, 0]
    slope, icpt = np.polyfit(y, v, 1)
    assert slope == pytest.approx(gamma_dot, rel=0.1)
    resid = v - (slope * y + icpt)
    assert np.sqrt(np.mean(resid**2)) < 0.25 * gamma_dot * Ly
