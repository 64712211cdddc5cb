"""Slab profiles: slab stresses average to the region stress; density, T, v."""

from __future__ import annotations

import numpy as np

from tests.conftest import make_fluid_sim
from vrheo.measure.profiles import SlabProfile
from vrheo.measure.stress import StressSampler


def test_slab_profile_consistent_with_region_sampler():
    sim = make_fluid_sim(dim=2, edge=3.2, seed=21, dt=None, jitter=0.05)
    sim.run(50)
    region = ((0.4, 0.4), (2.8, 2.8))
    prof = SlabProfile(region, axis=1, n_bins=6, period=3)
    samp = StressSampler(region, period=3)
    sim.add(prof)
    sim.add(samp)
    sim.run(60)
    assert prof.n_samples == samp.n_samples == 20
    # slabs tile the region: their mean stress is the region stress
    np.testing.assert_allclose(
        prof.stress_parts.mean(axis=0), samp.mean[0], rtol=0, atol=1e-10
    )
    n_mean = sim.state.n / sim.state.box.volume
    assert np.all(np.abs(prof.number_density / n_mean - 1) < 0.15)
    assert np.all(np.abs(prof.temperature - 1.0) < 0.3)
    assert np.all(np.abs(prof.velocity[:, :2]) < 1.0)
    assert prof.velocity_series.shape == (20, 6, 3)
    assert prof.edges.shape == (7,)
    np.testing.assert_allclose(np.diff(prof.edges), 0.4)
