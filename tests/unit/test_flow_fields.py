"""Target velocity fields: presets, interpolation, grid validation, divergence."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from vrheo.errors import ConfigError
from vrheo.flow.domain import FlowDomain
from vrheo.flow.fields import (
    CallableField,
    GridField,
    LinearFlow,
    NodalField,
    check_divergence,
    flow_gradient,
    mixed_flow,
    planar_extension,
    simple_shear,
    uniaxial_extension,
)


def _points(rng, n, lo, hi, dim):
    x = np.zeros((n, 3))
    x[:, :dim] = rng.uniform(lo, hi, size=(n, dim))
    return x


def _random_traceless(rng, dim):
    L = rng.normal(size=(dim, dim))
    L[-1, -1] = -np.trace(L[:-1, :-1])
    return L


def test_presets_give_physics_md_gradient():
    eps, gx, gy, q = 0.7, 1.3, -0.4, 0.25
    np.testing.assert_array_equal(simple_shear(2.0).gradient, [[0, 2.0], [0, 0]])
    np.testing.assert_array_equal(planar_extension(1.5).gradient, [[1.5, 0], [0, -1.5]])
    np.testing.assert_array_equal(
        planar_extension(1.5, dim=3).gradient, np.diag([1.5, -1.5, 0.0])
    )
    np.testing.assert_allclose(
        uniaxial_extension(2.0).gradient, np.diag([2.0, -1.0, -1.0])
    )
    np.testing.assert_allclose(
        mixed_flow(eps, gx, gy, q=q, dim=3).gradient,
        [
            [eps, gx, 0],
            [gy, -0.5 * eps * (1 + q), 0],
            [0, 0, -0.5 * eps * (1 - q)],
        ],
    )
    np.testing.assert_allclose(
        mixed_flow(eps, gx, gy).gradient, [[eps, gx], [gy, -eps]]
    )
    with pytest.raises(ConfigError, match="q"):
        flow_gradient(eps, q=0.5, dim=2)


def test_linear_flow_values_and_centre():
    f = simple_shear(1.0, x_c=(2.0, 3.0), v_c=(0.5, 0.0))
    v = f(np.array([[2.0, 3.0, 0.0], [0.0, 5.0, 0.0]]))
    np.testing.assert_allclose(v, [[0.5, 0, 0], [2.5, 0, 0]])
    assert f([[1.0, 1.0]]).shape == (1, 3)  # (N, D) input accepted


def test_compressible_linear_flow_warns():
    with pytest.warns(UserWarning, match="divergence-free"):
        LinearFlow(np.diag([1.0, 1.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        planar_extension(1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_multilinear_interpolation_exact_for_linear_fields(rng, dim):
    L = _random_traceless(rng, dim)
    f = LinearFlow(L, x_c=rng.normal(size=dim), v_c=rng.normal(size=dim))
    lo, hi = np.full(dim, 1.0), np.full(dim, 4.0) + np.arange(dim)
    x = _points(rng, 500, -1.0, 7.0, dim)  # also outside: extrapolation
    for shape in [(2,) * dim, (5, 3, 4)[:dim]]:
        g = GridField.sample(f, lo, hi, shape)
        np.testing.assert_allclose(g(x), f(x), atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_nodal_conventions_exact_and_consistent(rng, dim):
    dom = FlowDomain(6.4, 1.6, 3.0, 0.2, dim)
    L = _random_traceless(rng, dim)
    f = LinearFlow(L, x_c=dom.center[:dim])
    x = _points(rng, 300, dom.bc_lo[0], dom.bc_hi[0], dim)
    outer = NodalField.from_field(f, dom, nodes="outer")
    core = NodalField.from_field(f, dom, nodes="core")
    np.testing.assert_allclose(outer(x), f(x), atol=1e-12)
    np.testing.assert_allclose(core(x), f(x), atol=1e-12)
    np.testing.assert_allclose(outer.lo[:dim], dom.l_0)
    np.testing.assert_allclose(core.lo[:dim], dom.l_0 + dom.l_bc)
    # mixing conventions (core-corner target values on outer nodes) under-
    # imposes the gradient by l / (l + 2 l_bc) (docs/theory.md section 8)
    mixed = NodalField(core.node_values, outer.lo[:dim], outer.hi[:dim])
    G = mixed.gradient_at(dom.center[None, :], 1e-3)[0, :dim, :dim]
    np.testing.assert_allclose(G, L * 6.4 / (6.4 + 3.2), rtol=1e-9, atol=1e-12)


def test_seed_node_numbering_2d():
    # seed eq. (9): 1=(x1,y2), 2=(x2,y2), 3=(x2,y1), 4=(x1,y1)
    v1, v2, v3, v4 = [1.0, 0], [2.0, 0], [3.0, 0], [4.0, 0]
    nf = NodalField.from_seed_nodes(v1, v2, v3, v4, [0, 0], [1, 1])
    corners = np.array([[0, 1, 0], [1, 1, 0], [1, 0, 0], [0, 0, 0]], dtype=float)
    np.testing.assert_allclose(nf(corners)[:, 0], [1, 2, 3, 4])
    # seed eq. (9) at an interior point
    x, y = 0.3, 0.6
    expect = y * (1 * (1 - x) + 2 * x) + (1 - y) * (4 * (1 - x) + 3 * x)
    assert nf([[x, y]])[0, 0] == pytest.approx(expect)


def test_grid_field_shape_errors_name_expected_shape():
    with pytest.raises(ConfigError, match=r"\(n_x, n_y, 2\)"):
        GridField(np.zeros((4, 1, 2)), [0, 0], [1, 1])
    with pytest.raises(ConfigError, match=r"\(n_x, n_y, n_z, 3\)"):
        GridField(np.zeros((4, 4, 4, 2)), [0, 0, 0], [1, 1, 1])
    with pytest.raises(ConfigError, match="values"):
        GridField(np.zeros(5), [0], [1])
    with pytest.raises(ConfigError, match="hi"):
        GridField(np.zeros((3, 3, 2)), [0, 0], [0, 1])
    with pytest.raises(ConfigError, match="corner_values"):
        NodalField(np.zeros((3, 2, 2)), [0, 0], [1, 1])


def test_callable_field_and_divergence_check():
    rot = CallableField(lambda x: np.stack([-x[:, 1], x[:, 0]], axis=1), 2)
    assert check_divergence(rot, [0, 0], [1, 1]) < 1e-9
    source = CallableField(lambda x: x[:, :2].copy(), 2)
    with pytest.warns(UserWarning, match="not divergence-free"):
        rel = check_divergence(source, [0, 0], [1, 1])
    assert rel == pytest.approx(np.sqrt(2.0), rel=1e-6)
    bad = CallableField(lambda x: np.zeros((x.shape[0], 5)), 2)
    with pytest.raises(ConfigError, match="CallableField output"):
        bad(np.zeros((3, 3)))
