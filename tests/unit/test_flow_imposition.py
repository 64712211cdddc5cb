"""VelocityImposition: Omega_bc reset, variants, buffer thermostat, seeds."""

from __future__ import annotations

import numpy as np
import pytest

import vrheo as vr
from vrheo.errors import ConfigError
from vrheo.flow.domain import REGION_BC, REGION_BUFFER, FlowDomain
from vrheo.flow.fields import planar_extension, simple_shear
from vrheo.flow.imposition import VelocityImposition, cell_means
from vrheo.rng import STREAM_VELOCITY_RESET, particle_gaussians


def _sim(dom, seed=5, field=None):
    fluid = vr.SDPDFluid(dom.dim, 0.8)
    st = dom.build(fluid, seed=seed, field=field)
    return vr.Simulation(st, fluid, dt=None, seed=seed, v_flow=3.0)


@pytest.fixture
def wide_bc():
    # many Omega_bc particles for the statistics: 2048 of 3136
    return FlowDomain(3.2, 3.2, 0.8, 0.2, 2)


def test_reset_sets_mean_and_peculiar_variance(wide_bc):
    dom = wide_bc
    f = simple_shear(1.0, x_c=dom.center)
    sim = _sim(dom)
    st = sim.state
    st.frozen[::7] = 1  # frozen particles must be left alone
    imp = VelocityImposition(f, dom, period=10)
    sim.add(imp)
    before = st.vel.copy()
    imp(sim)  # step 0: 0 % 10 == 0, imposes
    region = dom.classify(st.pos)
    bc = (region == REGION_BC) & (st.frozen == 0)
    assert imp.n_impositions == 1 and bc.sum() > 1500
    np.testing.assert_array_equal(st.vel[~bc], before[~bc])
    pec = st.vel[bc, :2] - f(st.pos[bc])[:, :2]
    m = st.mass[0]
    # exactly v_bar + sqrt(kT/m) xi with the tag-keyed Gaussians of the stream
    xi = particle_gaussians(sim.seed, STREAM_VELOCITY_RESET, 0, st.tag[bc], 2)
    np.testing.assert_allclose(pec, np.sqrt(1.0 / m) * xi, rtol=1e-12, atol=1e-12)
    n = bc.sum()
    sig = np.sqrt(1.0 / m)
    assert np.all(np.abs(pec.mean(axis=0)) < 4 * sig / np.sqrt(n))
    kT = m * (pec**2).mean()
    assert kT == pytest.approx(1.0, abs=4 * np.sqrt(2.0 / (2 * n)))
    assert np.all(st.vel[:, 2] == 0.0)


def test_period_and_reproducibility(wide_bc):
    dom = wide_bc
    f = planar_extension(1.0, x_c=dom.center)

    def run(seed, n_u):
        sim = _sim(dom, seed=3, field=f)
        imp = VelocityImposition(f, dom, period=n_u, seed=seed)
        sim.add(imp)
        sim.run(20)
        return sim.state.by_tag("vel"), imp.n_impositions

    v1, n1 = run(11, 10)
    v2, _ = run(11, 10)
    v3, _ = run(12, 10)
    _, n4 = run(11, 1)
    assert n1 == 2 and n4 == 20
    np.testing.assert_array_equal(v1, v2)
    assert not np.allclose(v1, v3)


def test_keep_peculiar_corrects_only_the_cell_mean(wide_bc):
    dom = wide_bc
    f = simple_shear(1.0, x_c=dom.center)
    sim = _sim(dom)
    st = sim.state
    imp = VelocityImposition(f, dom, period=1, keep_peculiar=True)
    sim.add(imp)
    before = st.vel.copy()
    imp(sim)
    bc = np.flatnonzero(dom.classify(st.pos) == REGION_BC)
    dev = np.zeros_like(st.vel)
    dev[bc] = st.vel[bc] - f(st.pos[bc])
    mean = np.empty((bc.size, 3))
    count = np.empty(bc.size, dtype=np.int64)
    cell_means(st.pos, dev, st.mass, bc, np.zeros(3), imp._cell, imp._ncell, 2,
               mean, count)  # fmt: skip
    np.testing.assert_allclose(mean[:, :2], 0.0, atol=1e-10)
    shift = st.vel[bc] - before[bc]
    # within a cell every particle is shifted by the same vector
    cid = np.floor(st.pos[bc, :2] / imp._cell[:2]).astype(int)
    cid = cid[:, 0] * imp._ncell[1] + cid[:, 1]
    for c in np.unique(cid):
        sel = shift[cid == c, :2]
        np.testing.assert_allclose(sel, sel[:1].repeat(len(sel), 0), atol=1e-12)
    assert len(np.unique(cid)) > 50
    # the thermal spread about the cell mean is untouched
    m = st.mass[0]
    assert m * np.var(dev[bc, :2]) == pytest.approx(1.0, rel=0.15)


def test_buffer_thermostat_conserves_cell_momentum_and_sets_kT(wide_bc):
    dom = FlowDomain(1.6, 0.8, 3.2, 0.2, 2)  # mostly buffer
    sim = _sim(dom)
    st = sim.state
    st.vel[:, 0] += 2.0 * np.sin(st.pos[:, 1])  # a buffer flow to preserve
    imp = VelocityImposition(simple_shear(0.0), dom, period=5, buffer_kT=4.0)
    sim.add(imp)
    buf = np.flatnonzero(dom.classify(st.pos) == REGION_BUFFER)
    p_before = (st.mass[buf, None] * st.vel[buf]).sum(axis=0)
    u = np.empty((buf.size, 3))
    c = np.empty(buf.size, dtype=np.int64)
    cell_means(st.pos, st.vel, st.mass, buf, np.zeros(3), imp._cell, imp._ncell, 2,
               u, c)  # fmt: skip
    imp.thermostat(st, buf)
    u2 = np.empty((buf.size, 3))
    cell_means(st.pos, st.vel, st.mass, buf, np.zeros(3), imp._cell, imp._ncell, 2,
               u2, c)  # fmt: skip
    np.testing.assert_allclose(u2, u, atol=1e-10)  # every cell's momentum
    p_after = (st.mass[buf, None] * st.vel[buf]).sum(axis=0)
    np.testing.assert_allclose(p_after, p_before, atol=1e-9)
    kT0 = st.mass[0] * np.mean((st.vel[buf, :2] - u2[:, :2]) ** 2)
    # E|v - u_c|^2 = (1 - 1/n_c) sigma^2 n_c/(n_c-1) = sigma^2
    assert kT0 == pytest.approx(4.0, rel=0.08)


def test_bad_arguments(wide_bc):
    f = simple_shear(1.0)
    with pytest.raises(ConfigError, match="period"):
        VelocityImposition(f, wide_bc, period=0)
    with pytest.raises(ConfigError, match="buffer_kT"):
        VelocityImposition(f, wide_bc, buffer_kT=-1.0)
    other = FlowDomain(3.2, 1.6, 0.8, 0.2, 2)
    sim = _sim(other)
    with pytest.raises(ConfigError, match=r"domain\.box"):
        sim.add(VelocityImposition(f, wide_bc))
