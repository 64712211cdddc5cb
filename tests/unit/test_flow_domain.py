"""FlowDomain: geometry, region classification and counts, filling."""

from __future__ import annotations

import numpy as np
import pytest

import vrheo as vr
from vrheo.errors import ConfigError
from vrheo.flow.domain import (
    REGION_BC,
    REGION_BUFFER,
    REGION_CORE,
    FlowDomain,
)
from vrheo.flow.fields import simple_shear


def _classify_numpy(pos, dom):
    d = dom.dim
    x = pos[:, :d]
    core = np.all((x >= dom.core_lo[:d]) & (x < dom.core_hi[:d]), axis=1)
    inner = np.all((x >= dom.bc_lo[:d]) & (x < dom.bc_hi[:d]), axis=1)
    return np.where(core, REGION_CORE, np.where(inner, REGION_BC, REGION_BUFFER))


def test_box_and_bounds_per_axis():
    dom = FlowDomain([6.4, 4.0], 1.6, [3.0, 2.0], 0.2, 2)
    np.testing.assert_allclose(dom.box.lengths, [6.4 + 3.2 + 6.0, 4.0 + 3.2 + 4.0])
    np.testing.assert_allclose(dom.core_lo[:2], [4.6, 3.6])
    np.testing.assert_allclose(dom.core_hi[:2], [11.0, 7.6])
    np.testing.assert_allclose(dom.bc_lo[:2], [3.0, 2.0])
    np.testing.assert_allclose(dom.bc_hi[:2], [12.6, 9.2])
    np.testing.assert_allclose(dom.center[:2], 0.5 * np.asarray(dom.box.lengths))
    with pytest.raises(ConfigError, match="l_bc"):
        FlowDomain(6.4, -1.0, 3.0, 0.2, 2)
    with pytest.raises(ConfigError, match="l"):
        FlowDomain([1.0, 2.0, 3.0], 1.0, 1.0, 0.2, 2)


@pytest.mark.parametrize(
    ("dim", "l", "l_bc", "l_0"), [(2, 6.4, 1.6, 3.0), (3, 1.6, 0.8, 0.4)]
)
def test_lattice_counts_match_geometry(dim, l, l_bc, l_0):
    dom = FlowDomain(l, l_bc, l_0, 0.2, dim)
    fluid = vr.SDPDFluid(dim, 0.8)
    st = dom.build(fluid, seed=1)
    c = dom.counts(st.pos)
    # commensurate lattice: counts are exactly the volume fractions
    n_core = round((l / 0.2) ** dim)
    n_inner = round(((l + 2 * l_bc) / 0.2) ** dim)
    assert c["N_core"] == n_core
    assert c["N_bc"] == n_inner - n_core
    assert c["N_0"] == st.n - n_inner
    exp = dom.expected_counts()
    assert c["N_bc"] == pytest.approx(exp["bc"], rel=1e-9)
    assert c["buffer_overhead"] == pytest.approx(c["N_0"] / c["N_core"])
    assert c["total_overhead"] == pytest.approx((c["N_bc"] + c["N_0"]) / c["N_core"])
    # docs/theory.md section 8 scaling of the counts
    L = l + 2 * l_bc + 2 * l_0
    assert c["N_0"] / c["N_core"] == pytest.approx(
        (L**dim - (l + 2 * l_bc) ** dim) / l**dim, rel=1e-9
    )


@pytest.mark.parametrize("dim", [2, 3])
def test_classification_of_random_positions(rng, dim):
    dom = FlowDomain([2.0, 3.0, 2.5][:dim], [0.8, 0.5, 1.0][:dim], 0.7, 0.2, dim)
    pos = np.zeros((4000, 3))
    pos[:, :dim] = rng.uniform(0, 1, (4000, dim)) * np.asarray(dom.box.lengths)
    np.testing.assert_array_equal(dom.classify(pos), _classify_numpy(pos, dom))
    # membership follows the positions: move every particle into the core
    moved = pos.copy()
    moved[:, :dim] = dom.center[:dim]
    assert np.all(dom.classify(moved) == REGION_CORE)


def test_build_mass_velocities_and_flow_init():
    dom = FlowDomain(3.2, 1.6, 1.6, 0.2, 2)
    fluid = vr.SDPDFluid(2, 0.8, rho0=0.9)
    f = simple_shear(1.0, x_c=dom.center)
    st0 = dom.build(fluid, seed=4)
    assert st0.mass[0] == pytest.approx(0.9 * dom.box.volume / st0.n)
    np.testing.assert_allclose(st0.mass.sum(), 0.9 * dom.box.volume)
    st = dom.build(fluid, seed=4, field=f, flow_init="bc")
    region = dom.classify(st.pos)
    dv = st.vel - st0.vel
    bc = region == REGION_BC
    np.testing.assert_allclose(dv[bc], f(st.pos[bc]), atol=1e-12)
    np.testing.assert_array_equal(dv[~bc], 0.0)
    st2 = dom.build(fluid, seed=4, field=f, flow_init="inner")
    inner = region != REGION_BUFFER
    np.testing.assert_allclose((st2.vel - st0.vel)[inner], f(st.pos[inner]))
    with pytest.raises(ConfigError, match="flow_init"):
        dom.build(fluid, seed=4, field=f, flow_init="core")


def test_stagnation_point_placement():
    dom = FlowDomain(6.4, 1.6, 3.0, 0.2, 2)
    inside = dom.stagnation_point("core")
    outside = dom.stagnation_point("outside")
    assert dom.classify(inside[None, :])[0] == REGION_CORE
    assert dom.classify(outside[None, :] + 1e-9)[0] == REGION_BC
    assert np.all(outside[:2] < dom.core_lo[:2])
    with pytest.raises(ConfigError, match="placement"):
        dom.stagnation_point("middle")
