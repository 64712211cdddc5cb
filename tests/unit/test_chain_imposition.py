"""The chain-aware imposition: chains in the shell reset at their centre of mass."""

from __future__ import annotations

import numpy as np
import pytest

import vrheo as vr
from vrheo.errors import ConfigError
from vrheo.flow.chain_reset import chain_centres
from vrheo.flow.domain import REGION_BC, FlowDomain
from vrheo.flow.fields import simple_shear
from vrheo.flow.imposition import VelocityImposition
from vrheo.io.config import validate_experiment
from vrheo.io.problems import ConfigProblems
from vrheo.polymers import place_on_state
from vrheo.rng import STREAM_VELOCITY_RESET, particle_gaussians


def _melt(n_chain=4, phi_p=1.0, seed=5):
    """A 2D boundary-condition box (3136 particles) with FENE chains."""
    dom = FlowDomain(3.2, 3.2, 0.8, 0.2, 2)
    fluid = vr.SDPDFluid(2, 0.8)
    st = dom.build(fluid, seed=seed)
    n = st.pos.shape[0]
    bonds = place_on_state(st, 0.2, n_chain, round(phi_p * n / n_chain), seed,
                           0.8, 1.0, None, None)  # fmt: skip
    sim = vr.Simulation(st, fluid, dt=None, seed=seed, v_flow=3.0)
    return dom, sim, bonds


def _centres(sim, tags):
    st = sim.state
    n = tags.shape[0]
    com, vcom, m = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    chain_centres(st.pos, st.vel, st.mass, st.index_of_tag, tags, sim.L, 2, com,
                  vcom, m)  # fmt: skip
    return com, vcom, m


def test_chain_centres_unwrap_across_the_box_faces():
    dom, sim, bonds = _melt()
    st = sim.state
    tags = bonds.chain_tags
    com, vcom, m = _centres(sim, tags)
    rows = st.index_of_tag[tags]
    np.testing.assert_allclose(m, st.mass[rows].sum(axis=1), rtol=1e-14)
    np.testing.assert_allclose(
        vcom[:, :2], (st.vel[rows, :2] * st.mass[rows, None]).sum(1) / m[:, None],
        rtol=1e-12, atol=1e-12,
    )  # fmt: skip
    # every bead lies within the chain's extent of its (wrapped) centre
    d = st.pos[rows, :2] - com[:, None, :2]
    d -= sim.L[:2] * np.round(d / sim.L[:2])
    assert np.all(np.abs(d) < 4 * 0.2 + 1e-9)
    assert np.all((com[:, :2] >= 0) & (com[:, :2] < sim.L[:2]))
    # chains that cross a box face are among them
    raw = st.pos[rows, :2]
    assert np.any(raw.max(axis=1) - raw.min(axis=1) > sim.L[:2] / 2)


def test_centre_of_mass_reset_keeps_the_motion_about_the_centre():
    dom, sim, bonds = _melt()
    st = sim.state
    f = simple_shear(1.0, x_c=dom.center)
    imp = VelocityImposition(f, dom, period=10, chain_tags=bonds.chain_tags,
                             chain_mode="centre_of_mass")  # fmt: skip
    sim.add(imp)
    tags = bonds.chain_tags
    rows = st.index_of_tag[tags]
    com0, v0, m = _centres(sim, tags)
    before = st.vel.copy()
    imp(sim)
    com1, v1, _ = _centres(sim, tags)
    np.testing.assert_array_equal(com0, com1)  # positions untouched
    where = dom.classify(com0)
    sel = where == REGION_BC
    assert sel.sum() > 300
    # chains whose centre is not in the shell: untouched, bead by bead
    np.testing.assert_array_equal(st.vel[rows[~sel]], before[rows[~sel]])
    # reset chains: the bead velocities about the centre are kept
    rel0 = before[rows[sel], :2] - v0[sel, None, :2]
    rel1 = st.vel[rows[sel], :2] - v1[sel, None, :2]
    np.testing.assert_allclose(rel1, rel0, rtol=0, atol=1e-12)
    # and the centre gets v_bar(R_c) + sqrt(kT/M_c) xi, keyed on the first tag
    xi = particle_gaussians(sim.seed, STREAM_VELOCITY_RESET, 0, tags[sel, 0], 2)
    want = f(com0[sel])[:, :2] + np.sqrt(1.0 / m[sel])[:, None] * xi
    np.testing.assert_allclose(v1[sel, :2], want, rtol=1e-12, atol=1e-12)
    # statistics of the drawn centres: mean v_bar, variance kT/M_c
    pec = (v1[sel, :2] - f(com0[sel])[:, :2]) * np.sqrt(m[sel])[:, None]
    n = pec.size
    assert abs(pec.mean()) < 4 / np.sqrt(n)
    assert (pec**2).mean() == pytest.approx(1.0, abs=4 * np.sqrt(2.0 / n))


def test_solvent_gets_the_bead_reset_and_chain_beads_do_not():
    dom, sim, bonds = _melt(n_chain=8, phi_p=0.3)
    st = sim.state
    f = simple_shear(1.0, x_c=dom.center)
    imp = VelocityImposition(f, dom, period=1, chain_tags=bonds.chain_tags,
                             chain_mode="centre_of_mass")  # fmt: skip
    sim.add(imp)
    in_chain = np.zeros(st.pos.shape[0], dtype=bool)
    in_chain[st.index_of_tag[bonds.chain_tags].ravel()] = True
    solvent_bc = (dom.classify(st.pos) == REGION_BC) & ~in_chain
    imp(sim)
    xi = particle_gaussians(sim.seed, STREAM_VELOCITY_RESET, 0,
                            st.tag[solvent_bc], 2)  # fmt: skip
    want = (
        f(st.pos[solvent_bc])[:, :2] + np.sqrt(1.0 / st.mass[solvent_bc])[:, None] * xi
    )
    np.testing.assert_allclose(st.vel[solvent_bc, :2], want, rtol=1e-12, atol=1e-12)


def test_bead_mode_resets_chain_beads_like_single_particles():
    dom, sim, bonds = _melt()
    st = sim.state
    f = simple_shear(1.0, x_c=dom.center)
    imp = VelocityImposition(f, dom, period=1, chain_tags=bonds.chain_tags,
                             chain_mode="beads")  # fmt: skip
    plain = VelocityImposition(f, dom, period=1)
    sim.add(imp)
    v0 = st.vel.copy()
    imp(sim)
    v_chain_mode = st.vel.copy()
    st.vel[:] = v0
    plain.attach(sim)
    plain(sim)
    np.testing.assert_array_equal(v_chain_mode, st.vel)


def test_bad_chain_modes_are_refused():
    dom = FlowDomain(3.2, 3.2, 0.8, 0.2, 2)
    with pytest.raises(ConfigError, match="chain_mode"):
        VelocityImposition(np.zeros((2, 2)), dom, chain_mode="rings")
    with pytest.raises(ConfigError, match="keep_peculiar"):
        VelocityImposition(np.zeros((2, 2)), dom, keep_peculiar=True,
                           chain_mode="centre_of_mass")  # fmt: skip


def _melt_experiment(**flow):
    return {
        "fluid": {"chains": {"N": 4, "phi_p": 1.0}},
        "geometry": {"dim": 2, "l": [3.2], "l_bc": 0.8, "l_0": 0.8, "dx": 0.2},
        "flow": {"preset": "simple_shear", "gamma_dot": 1.0, **flow},
        "run": {"steps": 10},
    }


def test_the_experiment_key_and_its_refusal():
    cfg = validate_experiment(_melt_experiment())
    assert cfg.flow.chain_imposition == "centre_of_mass"
    with pytest.raises(ConfigProblems) as e:
        validate_experiment(_melt_experiment(keep_peculiar=True))
    assert "flow.chain_imposition" in str(e.value)
    validate_experiment(_melt_experiment(keep_peculiar=True, chain_imposition="beads"))
    # a Lees-Edwards melt has no shell: the reset keys do not matter there
    validate_experiment(_melt_experiment(keep_peculiar=True, method="lees_edwards"))
    with pytest.raises(ConfigProblems) as e:
        validate_experiment(_melt_experiment(chain_imposition="rings"))
    assert "flow.chain_imposition" in str(e.value)


def test_melt_experiment_resets_whole_chains_and_restarts_exactly():
    from vrheo.experiment import Experiment

    cfg = validate_experiment(_melt_experiment(N_u=2))
    a = Experiment(cfg)
    assert a.imposition.chain_tags is a.bonds.chain_tags
    a.run_to(6)
    snap = a.state_dict()
    a.run_to(10)
    b = Experiment(cfg)
    b.load_state_dict(snap)
    assert b.imposition.chain_tags is not None
    np.testing.assert_array_equal(b.imposition.chain_tags, a.bonds.chain_tags)
    b.run_to(10)
    np.testing.assert_array_equal(a.sim.state.by_tag("vel"), b.sim.state.by_tag("vel"))
