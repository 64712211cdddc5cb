"""Counter-based random numbers: symmetry, statistics, independence."""

import numpy as np
import pytest

from vrheo.rng import (
    NOISE_GAUSSIAN,
    NOISE_UNIFORM,
    STREAM_SDPD,
    STREAM_VELOCITY_RESET,
    pair_noise_array,
    particle_gaussians,
)


@pytest.mark.parametrize("kind", [NOISE_GAUSSIAN, NOISE_UNIFORM])
def test_pair_noise_symmetric_and_unit_variance(kind):
    rng = np.random.default_rng(1)
    i = rng.integers(0, 10**6, 200_000)
    j = rng.integers(0, 10**6, 200_000)
    a = pair_noise_array(7, STREAM_SDPD, 12, i, j, 0, kind)
    b = pair_noise_array(7, STREAM_SDPD, 12, j, i, 0, kind)
    np.testing.assert_array_equal(a, b)
    assert abs(a.mean()) < 5 / np.sqrt(a.size)
    assert a.var() == pytest.approx(1.0, abs=0.01)
    if kind == NOISE_GAUSSIAN:
        # fourth moment of N(0,1) is 3
        assert (a**4).mean() == pytest.approx(3.0, abs=0.05)
    else:
        assert np.abs(a).max() <= np.sqrt(3.0)


def test_draws_uncorrelated_across_steps_pairs_and_seeds():
    i = np.arange(100_000)
    j = i + 1
    base = pair_noise_array(3, STREAM_SDPD, 0, i, j, 0, NOISE_GAUSSIAN)
    others = [
        pair_noise_array(3, STREAM_SDPD, 1, i, j, 0, NOISE_GAUSSIAN),
        pair_noise_array(4, STREAM_SDPD, 0, i, j, 0, NOISE_GAUSSIAN),
        pair_noise_array(3, STREAM_VELOCITY_RESET, 0, i, j, 0, NOISE_GAUSSIAN),
        pair_noise_array(3, STREAM_SDPD, 0, i, j, 1, NOISE_GAUSSIAN),
        pair_noise_array(3, STREAM_SDPD, 0, i, j + 1, 0, NOISE_GAUSSIAN),
    ]
    for o in others:
        assert abs(np.corrcoef(base, o)[0, 1]) < 0.02
    # neighbouring pairs are not correlated either
    assert abs(np.corrcoef(base[:-1], base[1:])[0, 1]) < 0.02


def test_particle_gaussians_keyed_on_tag():
    tag = np.arange(1000, dtype=np.int64)
    g = particle_gaussians(5, STREAM_VELOCITY_RESET, 9, tag, 3)
    perm = np.random.default_rng(0).permutation(1000)
    g2 = particle_gaussians(5, STREAM_VELOCITY_RESET, 9, tag[perm], 3)
    np.testing.assert_array_equal(g[perm], g2)
    assert g.std() == pytest.approx(1.0, abs=0.05)
