"""FlowFieldSampler: binned maps, L2 error, gradient fit, error estimates."""

from __future__ import annotations

import numpy as np
import pytest

from vrheo.errors import ConfigError
from vrheo.flow.domain import FlowDomain
from vrheo.flow.fields import mixed_flow, uniaxial_extension
from vrheo.flow.metrics import FlowFieldSampler, fit_linear_field


def _at_bin_centres(s, per_bin=3):
    """Positions: ``per_bin`` copies of every bin centre."""
    return np.repeat(s.centres, per_bin, axis=0)


@pytest.mark.parametrize("dim", [2, 3])
def test_exact_field_gives_zero_error_and_exact_gradient(dim):
    dom = FlowDomain(3.2, 0.8, 0.8, 0.2, dim)
    f = (
        mixed_flow(0.7, 1.1, -0.4, x_c=dom.center)
        if dim == 2
        else uniaxial_extension(1.3, x_c=dom.center)
    )
    s = FlowFieldSampler(dom, f, bin_size=0.4)
    assert s.grid_shape == (8,) * dim
    pos = _at_bin_centres(s)
    n = pos.shape[0]
    s.sample(pos, f(pos), np.ones(n), np.ones(n))
    assert s.l2_error() < 1e-13
    fit = s.fit_gradient()
    np.testing.assert_allclose(fit["L"], f.gradient, atol=1e-12)
    assert s.temperature() == pytest.approx(0.0, abs=1e-20)
    np.testing.assert_allclose(s.density_map(flat=True), 1.0)
    assert s.density_fluctuation()["max"] < 1e-12


def test_offset_error_temperature_density():
    dom = FlowDomain(3.2, 0.8, 0.8, 0.2, 2)
    f = mixed_flow(1.0, 0.5, 0.5, x_c=dom.center)
    s = FlowFieldSampler(dom, f, bin_size=0.4)
    pos = _at_bin_centres(s, 4)
    n = pos.shape[0]
    u = np.array([0.3, -0.1, 0.0])
    dens = np.ones(n)
    dens[: 4 * 5] = 1.1  # the first five bins 10 % denser
    mass = np.full(n, 2.0)
    s.sample(pos, f(pos) + u, mass, dens)
    vt = f(s.centres)[:, :2]
    expect = np.sqrt(len(vt) * (u[:2] ** 2).sum() / (vt**2).sum())
    assert s.l2_error() == pytest.approx(expect, rel=1e-12)
    assert s.temperature() == pytest.approx(2.0 * (u**2).sum() / 2, rel=1e-12)
    rho = s.density_map(flat=True)
    np.testing.assert_allclose(rho[:5], 2.2)
    dfl = s.density_fluctuation()
    assert dfl["max"] == pytest.approx(2.2 / dfl["mean"] - 1.0)
    np.testing.assert_allclose(s.density_map(kind="count", flat=True), 4 / 0.16)
    with pytest.raises(ConfigError, match="kind"):
        s.density_map(kind="mass")


def test_noise_estimate_and_jackknife_for_pure_noise(rng):
    dom = FlowDomain(3.2, 0.8, 0.8, 0.2, 2)
    f = mixed_flow(1.0, 0.0, 0.0, x_c=dom.center)
    s = FlowFieldSampler(dom, f, bin_size=0.4, block_samples=10)
    pos = _at_bin_centres(s, 4)
    n = pos.shape[0]
    for _ in range(200):
        v = f(pos) + np.pad(rng.normal(0.0, 1.0, (n, 2)), ((0, 0), (0, 1)))
        s.sample(pos, v, np.ones(n), np.ones(n))
    es = s.error_stats()
    vt = f(s.centres)[:, :2]
    # independent samples: E^2 = 2 K sigma^2 / (4 * 200) / ||v_bar||^2
    expect = np.sqrt(2 * len(vt) / (4 * 200) / (vt**2).sum())
    assert es["error"] == pytest.approx(expect, rel=0.1)
    assert es["noise"] == pytest.approx(expect, rel=0.15)
    assert es["systematic"] < 0.5 * expect
    assert 0 < es["stderr"] < 0.2 * expect
    assert es["n_blocks"] == 20
    assert s.temperature() == pytest.approx(1.0 / 2 * 2, rel=0.05)
    se = s.fit_gradient()["stderr"]
    assert np.all(np.isfinite(se)) and np.all(se > 0)


def test_bc_region_bins_exclude_the_core(rng):
    dom = FlowDomain(1.6, 0.8, 0.8, 0.2, 2)
    f = mixed_flow(1.0, 0.0, 0.0, x_c=dom.center)
    s = FlowFieldSampler(dom, f, bin_size=0.4, region="bc")
    assert s.grid_shape == (8, 8)
    pos = np.zeros((20000, 3))
    pos[:, :2] = rng.uniform(0, 1, (20000, 2)) * np.asarray(dom.box.lengths)
    s.sample(pos, f(pos), np.ones(20000), np.ones(20000))
    counts = s.count.reshape(8, 8)
    assert np.all(counts[2:6, 2:6] == 0)  # the core
    assert np.all(np.delete(counts.ravel(), [r * 8 + c for r in range(2, 6)
                                             for c in range(2, 6)]) > 0)  # fmt: skip


def test_fit_linear_field_weights():
    x = np.zeros((5, 3))
    x[:, 0] = np.arange(5.0)
    v = np.zeros((5, 2))
    v[:, 0] = 2.0 * x[:, 0] + 1.0
    v[4, 0] = 100.0  # zero weight: ignored
    G, v0, xr = fit_linear_field(x, v, np.array([1, 1, 1, 1, 0]), 2)
    assert G[0, 0] == pytest.approx(2.0)
    assert v0[0] == pytest.approx(2.0 * xr[0] + 1.0)


def test_velocity_map_l2_stats_separate_a_bias_from_noise(rng):
    """The velocity map's blocks: with a uniform bias b on top of unit noise,
    the systematic part tends to |b| / ||v_bar|| and the noise part to the
    independent-sample value; the curve against samples ends at the error."""
    from vrheo.measure.profiles import VelocityMap

    vm = VelocityMap(np.zeros(3), np.array([2.0, 2.0, 0.0]), 2, 0.5, 16, 25)
    cen = vm.centres()
    target = np.zeros_like(cen)
    target[:, 0] = cen[:, 1] - 1.0  # shear-like field, ||v_bar|| of order 1
    K = cen.shape[0]
    bias = np.array([0.05, 0.0, 0.0])
    for _ in range(400):  # one particle per bin and sample, unit noise
        v = target + bias + np.pad(rng.normal(0.0, 1.0, (K, 2)), ((0, 0), (0, 1)))
        vm.accumulate(cen, v, np.ones(K), np.ones(K, dtype=bool))
    st = vm.l2_error_stats(target)
    norm = np.sqrt((target[:, :2] ** 2).sum())
    noise = np.sqrt(2 * K / 400) / norm
    sys_ = np.sqrt(K) * 0.05 / norm
    assert st["noise"] == pytest.approx(noise, rel=0.25)
    assert st["systematic"] == pytest.approx(sys_, rel=0.3)
    assert st["error"] == pytest.approx(np.hypot(noise, sys_), rel=0.15)
    assert st["cumulative"][-1] == pytest.approx(st["error"], rel=1e-12)
    assert st["cumulative_samples"] == [25 * (b + 1) for b in range(16)]
    # the error falls with samples towards the systematic part
    assert st["cumulative"][0] > 2 * st["cumulative"][-1]
    assert 0 < st["stderr"] < 0.2 * st["error"]


def test_velocity_map_last_block_takes_the_remainder(rng):
    from vrheo.measure.profiles import VelocityMap

    vm = VelocityMap(np.zeros(3), np.ones(3), 2, 0.5, 4, 3)
    cen = vm.centres()
    for _ in range(17):
        vm.accumulate(cen, rng.normal(size=(4, 3)), np.ones(4), np.ones(4, dtype=bool))
    np.testing.assert_allclose(vm.b_mass.sum(axis=0), vm.mass)
    np.testing.assert_allclose(vm.b_mom.sum(axis=0), vm.mom)
    st = vm.l2_error_stats(np.ones_like(cen))
    assert st["cumulative_samples"] == [3, 6, 9, 17]


def test_error_stats_before_the_first_block_is_complete(rng):
    dom = FlowDomain(3.2, 0.8, 0.8, 0.2, 2)
    f = mixed_flow(1.0, 0.0, 0.0, x_c=dom.center)
    s = FlowFieldSampler(dom, f, bin_size=0.4, block_samples=10)
    pos = _at_bin_centres(s, 4)
    for _ in range(3):  # fewer samples than one block
        s.sample(pos, f(pos), np.ones(pos.shape[0]), np.ones(pos.shape[0]))
    es = s.error_stats()
    assert es["error"] < 1e-12 and es["n_blocks"] == 0
    assert np.isnan(es["stderr"]) and np.isnan(es["noise"])
