"""FENE bond kernels and the FENEBonds force operation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vrheo as vr
from vrheo.errors import SimulationUnstable
from vrheo.physics.bonds import (
    BONDS_OK,
    add_fene_forces,
    fene_energy,
    fene_pair_forces,
)
from vrheo.polymers import FENEBonds, build_melt, build_solution


def _random_chain_system(dim, rng, n_chain=5, N=4, edge=3.0):
    box = vr.Box((edge,) * dim)
    n = n_chain * N
    pos = np.zeros((n, 3))
    for c in range(n_chain):
        x = rng.uniform(0, edge, 3)
        for s in range(N):
            pos[c * N + s, :dim] = x[:dim]
            x = x + rng.normal(0, 0.25, 3)
    pos = box.wrap(pos)
    bonds = np.array(
        [(c * N + s, c * N + s + 1) for c in range(n_chain) for s in range(N - 1)],
        dtype=np.int64,
    )
    return box, pos, bonds


def _energy(pos, bonds, k, lam2, L, dim):
    f = np.zeros_like(pos)
    status, e = add_fene_forces(
        pos, np.arange(pos.shape[0]), bonds, k, lam2, L, dim, 0.0, f
    )
    assert status == BONDS_OK
    return e


@pytest.mark.parametrize("dim", [2, 3])
def test_fene_force_is_minus_energy_gradient(dim, rng):
    box, pos, bonds = _random_chain_system(dim, rng)
    k, lam = 17.0, 1.2
    L = box.L3
    force = np.zeros_like(pos)
    status, e0 = add_fene_forces(
        pos, np.arange(len(pos)), bonds, k, lam**2, L, dim, 0.0, force
    )
    assert status == BONDS_OK and e0 > 0
    eps = 1e-6
    for i in range(pos.shape[0]):
        for a in range(dim):
            p1, p2 = pos.copy(), pos.copy()
            p1[i, a] += eps
            p2[i, a] -= eps
            g = (
                _energy(p1, bonds, k, lam**2, L, dim)
                - _energy(p2, bonds, k, lam**2, L, dim)
            ) / (2 * eps)
            assert force[i, a] == pytest.approx(-g, rel=1e-5, abs=1e-6)


def test_fene_scalar_values():
    # U(r) = -1/2 k lam^2 ln(1 - r^2/lam^2); f = k r / (1 - r^2/lam^2)
    k, lam, r = 25.0 / 1.44, 1.2, 0.6
    assert fene_energy(r * r, k, lam * lam) == pytest.approx(
        -0.5 * k * lam**2 * math.log(1 - (r / lam) ** 2)
    )
    box = vr.Box((4.0, 4.0))
    pos = np.array([[1.0, 1.0, 0.0], [1.0 + r, 1.0, 0.0]])
    f = np.zeros_like(pos)
    add_fene_forces(pos, np.arange(2), np.array([[0, 1]]), k, lam**2, box.L3, 2, 0.0, f)
    mag = k * r / (1 - (r / lam) ** 2)
    assert f[0, 0] == pytest.approx(mag)  # pulled towards particle 1 (+x)
    assert f[1, 0] == pytest.approx(-mag)


def test_minimum_image_bond_across_face():
    box = vr.Box((4.0, 4.0))
    pos = np.array([[0.1, 2.0, 0.0], [3.9, 2.0, 0.0]])  # 0.2 apart through x face
    f = np.zeros_like(pos)
    st, _ = add_fene_forces(
        pos, np.arange(2), np.array([[0, 1]]), 10.0, 1.0, box.L3, 2, 0.0, f
    )
    assert st == BONDS_OK
    # r_01 = +0.2 x: particle 0 pulled in -x
    assert f[0, 0] == pytest.approx(-10.0 * 0.2 / (1 - 0.04))


def test_pair_forces_match_accumulated(rng):
    box, pos, bonds = _random_chain_system(3, rng)
    n = pos.shape[0]
    perm = rng.permutation(n)  # rows != tags
    pos_rows = pos[perm]
    index_of_tag = np.empty(n, dtype=np.int64)
    index_of_tag[perm] = np.arange(n)
    f = np.zeros_like(pos)
    add_fene_forces(pos_rows, index_of_tag, bonds, 12.0, 1.44, box.L3, 3, 0.0, f)
    m = bonds.shape[0]
    i_rows, j_rows, f_ij = (
        np.zeros(m, np.int64),
        np.zeros(m, np.int64),
        np.zeros((m, 3)),
    )
    assert (
        fene_pair_forces(
            pos_rows,
            index_of_tag,
            bonds,
            12.0,
            1.44,
            box.L3,
            3,
            0.0,
            i_rows,
            j_rows,
            f_ij,
        )
        == BONDS_OK
    )
    g = np.zeros_like(pos)
    np.add.at(g, i_rows, f_ij)
    np.add.at(g, j_rows, -f_ij)
    np.testing.assert_allclose(g, f, atol=1e-12)
    # and f is the tag-space force permuted to the rows
    f_tags = np.zeros_like(pos)
    add_fene_forces(pos, np.arange(n), bonds, 12.0, 1.44, box.L3, 3, 0.0, f_tags)
    np.testing.assert_allclose(f[index_of_tag], f_tags, atol=1e-12)


def _melt_sim(N=4, seed=2, edge=2.4):
    box = vr.Box((edge, edge))
    st, bonds = build_melt(box, 0.2, N, seed=seed)
    fl = vr.SDPDFluid(dim=2, h=0.8, eta=3.0, c=80.0, kT=1.0)
    sim = vr.Simulation(st, fl, dt=5e-4, seed=seed)
    sim.add(bonds)
    return sim, bonds


def test_momentum_conserved_with_bonds():
    sim, bonds = _melt_sim()
    st = sim.state
    p0 = (st.mass[:, None] * st.vel).sum(axis=0)
    sim.run(300)
    p1 = (st.mass[:, None] * st.vel).sum(axis=0)
    assert np.all(np.abs(p1 - p0) < 1e-12)
    assert bonds.energy > 0
    # bond forces alone sum to zero
    f = np.zeros_like(st.pos)
    add_fene_forces(
        st.pos, st.index_of_tag, bonds.bonds, bonds.k, bonds.lam2, sim.L, 2, 0.0, f
    )
    assert np.abs(f.sum(axis=0)).max() < 1e-10


def test_bond_table_survives_resorting():
    sim, bonds = _melt_sim()
    builds0 = sim.nlist.n_builds
    sim.run(400)
    assert sim.nlist.n_builds > builds0  # particles were re-sorted
    st = sim.state
    assert not np.array_equal(st.tag, np.arange(st.n))
    # bonds by tag still short (they would be ~box size if rows were used)
    i = st.index_of_tag[bonds.bonds[:, 0]]
    j = st.index_of_tag[bonds.bonds[:, 1]]
    r = np.linalg.norm(st.box.minimum_image(st.pos[i] - st.pos[j])[:, :2], axis=1)
    assert r.max() < bonds.lambda_max
    # force operation result independent of the row order
    f_rows = np.zeros_like(st.pos)
    add_fene_forces(
        st.pos, st.index_of_tag, bonds.bonds, bonds.k, bonds.lam2, sim.L, 2, 0.0, f_rows
    )
    pos_t = st.by_tag("pos")
    f_tags = np.zeros_like(pos_t)
    add_fene_forces(
        pos_t, np.arange(st.n), bonds.bonds, bonds.k, bonds.lam2, sim.L, 2, 0.0, f_tags
    )
    np.testing.assert_allclose(f_rows[st.index_of_tag], f_tags, atol=1e-10)


def test_overstretched_bond_raises_clear_error():
    box = vr.Box((4.0, 4.0))
    st, bonds = build_solution(box, 0.2, 4, 0.1, seed=5)
    fl = vr.SDPDFluid(dim=2, h=0.8, eta=3.0, c=80.0, kT=1.0)
    sim = vr.Simulation(st, fl, dt=5e-4, seed=5)
    sim.add(bonds)
    sim.run(2)
    # pull one bead of chain 3 far away from its neighbour
    tag = bonds.chain_tags[3, 0]
    st.pos[st.index_of_tag[tag], 0] += 1.3
    st.pos[:] = st.box.wrap(st.pos)
    sim.invalidate_forces()
    with pytest.raises(SimulationUnstable) as err:
        sim.run(1)
    msg = str(err.value)
    assert "chain 3" in msg and "step" in msg
    assert "smaller dt" in msg and "lambda_max" in msg and "flow rate" in msg
    assert not np.isnan(st.force).any()


def test_fenebonds_rejects_bad_input():
    with pytest.raises(vr.ConfigError):
        FENEBonds(np.array([[0, 0]]), 1.0, 1.0)
    with pytest.raises(vr.ConfigError):
        FENEBonds(np.array([[0, 1]]), -1.0, 1.0)
    with pytest.raises(vr.ConfigError):
        FENEBonds(np.array([0, 1]), 1.0, 1.0)


def test_defaults_and_types():
    box = vr.Box((2.4, 2.4))
    st, bonds = build_solution(box, 0.2, 4, 0.25, seed=1)
    assert bonds.lambda_max == pytest.approx(1.2)
    assert bonds.k == pytest.approx(25.0 / 1.44)
    n_chain_beads = bonds.chain_tags.size
    assert (st.typeid == 1).sum() == n_chain_beads
    assert n_chain_beads == 4 * round(0.25 * st.n / 4)
    assert set(np.unique(st.typeid[st.index_of_tag[bonds.chain_tags.ravel()]])) == {1}


def test_pair_forces_feed_the_stress_hook():
    from vrheo.measure.stress import PART_BONDED, global_virial_stress, ik_stress

    sim, bonds = _melt_sim()
    sim.run(50)
    st = sim.state
    sig = global_virial_stress(sim, bonded=bonds.pair_forces)[PART_BONDED]
    # independent: sigma_b = -(1/V) sum_b f_ij (x) r_ij, f_ij = -phi r_ij
    i = st.index_of_tag[bonds.bonds[:, 0]]
    j = st.index_of_tag[bonds.bonds[:, 1]]
    r = st.box.minimum_image(st.pos[i] - st.pos[j])
    phi = bonds.k / (1 - np.sum(r * r, axis=1) / bonds.lam2)
    ref = np.einsum("b,ba,bc->ac", phi, r, r) / st.box.volume  # -(1/V)(-phi r r)
    np.testing.assert_allclose(sig, ref, rtol=1e-10, atol=1e-12)
    assert np.allclose(sig, sig.T)
    # binned IK stress (4 x 3 bins) averages to the same bond stress
    binned = ik_stress(sim, bins=(4, 3), bonded=bonds.pair_forces)[:, PART_BONDED]
    np.testing.assert_allclose(binned.mean(axis=0), ref, rtol=1e-9, atol=1e-10)
