"""Chain placement and chain statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vrheo as vr
from vrheo.geometry.chains import place_chains, snake_order
from vrheo.measure.chains import (
    ISOTROPIC_THETA,
    ChainSampler,
    chain_snapshot,
    orientation_angles,
)
from vrheo.polymers import build_melt, build_solution


@pytest.mark.parametrize(
    ("dim", "edge", "N", "phi"),
    [(2, 4.0, 4, 1.0), (2, 4.0, 16, 1.0), (2, 4.0, 8, 0.1), (3, 2.0, 4, 1.0)],
)
def test_placement_bonds_short_and_disjoint(dim, edge, N, phi):
    box = vr.Box((edge,) * dim)
    if phi == 1.0:
        st, bonds = build_melt(box, 0.2, N, seed=11)
    else:
        st, bonds = build_solution(box, 0.2, N, phi, seed=11)
    ct = bonds.chain_tags
    assert ct.shape[1] == N
    assert np.unique(ct).size == ct.size  # self-avoiding, disjoint
    if phi == 1.0:
        assert ct.size == st.n
    i = st.index_of_tag[bonds.bonds[:, 0]]
    j = st.index_of_tag[bonds.bonds[:, 1]]
    r = np.linalg.norm(st.box.minimum_image(st.pos[i] - st.pos[j])[:, :dim], axis=1)
    # nearest lattice neighbours: bond = dx, well inside lambda_max = 1.5 h = 6 dx
    np.testing.assert_allclose(r, 0.2, rtol=0.02)
    assert r.max() < bonds.lambda_max / 5


def test_placement_reproducible_and_seed_dependent():
    box = vr.Box((3.2, 3.2))
    pos = vr.lattice_positions(box, 0.2)
    a = place_chains(pos, box, 8, 20, seed=4)
    b = place_chains(pos, box, 8, 20, seed=4)
    c = place_chains(pos, box, 8, 20, seed=5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_placement_crosses_periodic_faces():
    # some chains of a melt must use the periodic bonds (minimum image)
    box = vr.Box((2.0, 2.0))
    st, bonds = build_melt(box, 0.2, 10, seed=3)
    i = st.index_of_tag[bonds.bonds[:, 0]]
    j = st.index_of_tag[bonds.bonds[:, 1]]
    raw = np.linalg.norm((st.pos[i] - st.pos[j])[:, :2], axis=1)
    assert raw.max() > 1.0  # a bond through a face, 0.2 by minimum image


def test_snake_fallback_is_nearest_neighbour():
    for dim, edge in ((2, 1.8), (3, 1.2)):
        box = vr.Box((edge,) * dim)
        pos = vr.lattice_positions(box, 0.2)
        o = snake_order(pos, box)
        d = box.minimum_image(pos[o[1:]] - pos[o[:-1]])
        np.testing.assert_allclose(np.linalg.norm(d, axis=1), 0.2, rtol=1e-9)


def test_melt_rejects_non_divisor():
    with pytest.raises(vr.ConfigError, match="N_chain"):
        build_melt(vr.Box((4.0, 4.0)), 0.2, 32, seed=1)


class _FakeSim:
    def __init__(self, box, pos, le_offset=0.0):
        self.state = vr.State(box, pos)
        self.L = box.L3
        self.le_offset = le_offset


def test_end_to_end_and_gyration_exact():
    box = vr.Box((4.0, 4.0))
    # straight chain of 3 beads through the x face, spacing 0.3
    pos = np.array([[3.8, 1.0, 0], [0.1, 1.0, 0], [0.4, 1.0, 0]])
    sim = _FakeSim(box, pos)
    R, rg2 = chain_snapshot(sim, np.array([[0, 1, 2]]))
    np.testing.assert_allclose(R[0], [0.6, 0.0, 0.0], atol=1e-12)
    assert rg2[0] == pytest.approx((0.3**2 + 0 + 0.3**2) / 3)
    _, _, com = chain_snapshot(sim, np.array([[0, 1, 2]]), with_centres=True)
    np.testing.assert_allclose(com[0], [0.1, 1.0, 0.0], atol=1e-12)
    assert orientation_angles(R, [1, 0, 0])[0] == pytest.approx(0.0)
    assert orientation_angles(R, [0, 1, 0])[0] == pytest.approx(math.pi / 2)


def test_orientation_isotropic_references(rng):
    for dim, ref in ((2, math.pi / 4), (3, 1.0)):
        R = np.zeros((200000, 3))
        R[:, :dim] = rng.standard_normal((200000, dim))
        th = orientation_angles(R, [1, 0, 0]).mean()
        assert th == pytest.approx(ref, abs=5e-3)
        assert ISOTROPIC_THETA[dim] == pytest.approx(ref)


def test_sampler_accumulates(rng):
    box = vr.Box((4.0, 4.0))
    st, bonds = build_solution(box, 0.2, 4, 0.2, seed=9)
    sim = _FakeSim(box, st.pos)
    sim.state = st
    cs = ChainSampler(
        bonds.chain_tags, period=1, lambda_max=bonds.lambda_max, r2_reference=0.18
    )
    cs(sim)
    cs(sim)
    assert cs.n_samples == 2
    # lattice walks: every bond 0.2, R^2 >= 0.04
    assert cs.bond_hist.sum() == 2 * bonds.n_bonds
    c, p = cs.bond_length_distribution()
    assert c[np.argmax(p)] == pytest.approx(0.2, abs=0.02)
    RR = cs.conformation_tensor()
    assert np.trace(RR) == pytest.approx(cs.R2[0])
    assert cs.R2_ratio().mean == pytest.approx(cs.R2[0] / 0.18)


def test_sampler_region_selects_chains():
    box = vr.Box((4.0, 4.0))
    # chain A (centre x = 0.1, through the face) and chain B (centre x = 2.0)
    pos = np.array(
        [
            [3.8, 1.0, 0],
            [0.1, 1.0, 0],
            [0.4, 1.0, 0],
            [2.0, 2.0, 0],
            [2.0, 2.5, 0],
            [2.0, 3.0, 0],
        ]
    )
    sim = _FakeSim(box, pos)
    ct = np.array([[0, 1, 2], [3, 4, 5]])
    cs = ChainSampler(ct, period=1, region=([1.0, 1.0, 0.0], [3.0, 3.0, 0.0]))
    cs(sim)
    assert cs.R2[0] == pytest.approx(1.0)  # chain B only: R = (0, 1)
    assert cs.theta[0] == pytest.approx(math.pi / 2)
    cs_a = ChainSampler(ct, period=1, region=([0.0, 0.0, 0.0], [0.5, 2.0, 0.0]))
    cs_a(sim)
    assert cs_a.R2[0] == pytest.approx(0.36)  # chain A only
    cs_none = ChainSampler(ct, period=1, region=([3.0, 3.5, 0.0], [3.5, 4.0, 0.0]))
    cs_none(sim)
    assert cs_none.n_samples == 0


def test_end_to_end_relaxation_time_of_an_ornstein_uhlenbeck_process():
    """C(t) and tau of vectors with exact exponential memory exp(-t/tau)."""
    from vrheo.measure.chains import end_to_end_autocorrelation, relaxation_time

    rng = np.random.default_rng(1)
    tau, dt, n, nc = 0.5, 0.02, 20000, 50
    a = np.exp(-dt / tau)
    R = np.zeros((n, nc, 3))
    R[0] = rng.normal(size=(nc, 3))
    for t in range(1, n):
        R[t] = a * R[t - 1] + np.sqrt(1 - a * a) * rng.normal(size=(nc, 3))
    C = end_to_end_autocorrelation(R, 400)
    assert C[0] == 1.0
    np.testing.assert_allclose(C[:20], np.exp(-dt / tau * np.arange(20)), atol=0.01)
    assert abs(relaxation_time(C, dt) / tau - 1) < 0.05
    with pytest.raises(ValueError, match="does not decay"):
        relaxation_time(C[:5], dt)


def test_orientation_angles_equal_numpys_arccos_to_round_off():
    R = np.random.default_rng(3).normal(size=(500, 3))
    R[0] = 0.0  # a zero vector: pi/2
    n = np.array([1.0, 2.0, -0.5])
    c = (
        np.abs(R @ n)
        / np.linalg.norm(n)
        / np.where(np.linalg.norm(R, axis=1) > 0, np.linalg.norm(R, axis=1), 1.0)
    )
    ref = np.arccos(np.clip(c, 0.0, 1.0))
    got = orientation_angles(R, n)
    assert np.allclose(got, ref, rtol=0, atol=1e-12)
    assert got[0] == pytest.approx(math.pi / 2)
    # 2D vectors (two columns) read as z = 0
    assert np.array_equal(
        orientation_angles(R[:, :2], n[:2]),
        orientation_angles(
            np.column_stack([R[:, :2], np.zeros(500)]), np.array([1.0, 2.0, 0.0])
        ),
    )
