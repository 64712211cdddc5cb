"""Polymer validation (issue 6, physics.md sections 9 and 10).

1. FENE dimer statistics with FENE + thermostat only. Isolated dimers (no SDPD
   pressure: the conservative SDPD force cannot be switched off, and even a
   "few dimers in a solvent" set-up adds solvent-mediated forces) are
   integrated by a BAOAB Langevin scheme (Leimkuhler & Matthews 2013; exact
   Ornstein-Uhlenbeck velocity step, configurational error O(dt^2)) whose
   forces come from the production kernel ``vrheo.physics.bonds.add_fene_forces``.
   The exact equilibrium distribution is ``p(x) ~ x^(D-1) (1 - x^2)^(k lambda^2
   /2kT)``, ``x = r/lambda``, hence
   ``<r^2> = lambda^2 (D/2) / (D/2 + 1 + k lambda^2/(2 kT))``
   = ``lambda^2/14.5`` (2D) and ``1.5 lambda^2/15 = lambda^2/10`` (3D) for
   ``k = 25 kT/lambda^2`` (physics.md 9 prints "lambda^2/15" for 3D: that is
   the denominator of its own formula without the numerator D/2 = 1.5; the
   exact integral below confirms lambda^2/10).
2. Melts of FENE chains (paper fluid) in Lees-Edwards simple shear: chain
   stretching/orientation and the polymer stress (slow, run by hand).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vrheo as vr
from vrheo.measure.chains import ChainSampler
from vrheo.measure.statistics import mean_with_error
from vrheo.physics.bonds import BONDS_OK, add_fene_forces


def fene_dimer_r2_exact(dim: int, k: float, lam: float, kT: float) -> float:
    """Analytic ``<r^2>`` of a FENE dimer in equilibrium (physics.md 9)."""
    return lam**2 * (dim / 2) / (dim / 2 + 1 + k * lam**2 / (2 * kT))


def baoab_fene_dimers(
    dim: int,
    n_dimers: int,
    k: float,
    lam: float,
    kT: float,
    n_steps: int,
    dt: float,
    seed: int,
    gamma: float = 2.0,
    mass: float = 1.0,
    sample_every: int = 10,
    n_equil: int = 1000,
) -> np.ndarray:
    """BAOAB Langevin dynamics of independent FENE dimers.

    Returns the series of the dimer-averaged ``r^2`` (one value per sample).
    """
    rng = np.random.default_rng(seed)
    edge = 10.0
    box = vr.Box((edge,) * dim)
    L = box.L3
    n = 2 * n_dimers
    pos = np.zeros((n, 3))
    centres = rng.uniform(0.0, edge, (n_dimers, 3))
    d = rng.normal(0.0, 0.2, (n_dimers, 3))
    pos[0::2] = centres
    pos[1::2] = centres + d
    pos[:, dim:] = 0.0
    pos = box.wrap(pos)
    vel = np.zeros((n, 3))
    vel[:, :dim] = rng.standard_normal((n, dim)) * math.sqrt(kT / mass)
    bonds = np.stack([np.arange(0, n, 2), np.arange(1, n, 2)], axis=1).astype(np.int64)
    index_of_tag = np.arange(n, dtype=np.int64)
    c1 = math.exp(-gamma * dt)
    c2 = math.sqrt((1.0 - c1 * c1) * kT / mass)
    force = np.zeros((n, 3))

    def forces():
        force[:] = 0.0
        status, _ = add_fene_forces(
            pos, index_of_tag, bonds, k, lam * lam, L, dim, 0.0, force
        )
        assert status == BONDS_OK

    forces()
    out = []
    for step in range(n_equil + n_steps):
        vel += 0.5 * dt * force / mass
        pos += 0.5 * dt * vel
        vel[:, :dim] = c1 * vel[:, :dim] + c2 * rng.standard_normal((n, dim))
        pos += 0.5 * dt * vel
        pos[:] = box.wrap(pos)
        forces()
        vel += 0.5 * dt * force / mass
        if step >= n_equil and step % sample_every == 0:
            r = box.minimum_image(pos[0::2] - pos[1::2])
            out.append(float(np.mean(np.sum(r * r, axis=1))))
    return np.asarray(out)


@pytest.mark.parametrize("dim", [2, 3])
def test_fene_dimer_formula_is_the_integral(dim):
    from scipy.integrate import quad

    kT, lam = 1.0, 1.2
    k = 25.0 * kT / lam**2
    a = k * lam**2 / (2 * kT)
    num = quad(lambda x: x ** (dim + 1) * (1 - x * x) ** a, 0, 1)[0]
    den = quad(lambda x: x ** (dim - 1) * (1 - x * x) ** a, 0, 1)[0]
    assert fene_dimer_r2_exact(dim, k, lam, kT) == pytest.approx(lam**2 * num / den)


@pytest.mark.validation
@pytest.mark.parametrize(("dim", "ratio"), [(2, 1 / 14.5), (3, 1.5 / 15.0)])
def test_fene_dimer_mean_square_length(dim, ratio):
    kT, lam = 1.0, 1.2  # lambda_max = 1.5 h, h = 0.8
    k = 25.0 * kT / lam**2
    target = fene_dimer_r2_exact(dim, k, lam, kT)
    assert target == pytest.approx(lam**2 * ratio)
    series = baoab_fene_dimers(dim, 2000, k, lam, kT, n_steps=6000, dt=0.02, seed=dim)
    r2 = mean_with_error(series, equilibrate=False)
    assert abs(r2.mean / target - 1.0) < 0.02
    assert r2.sem / target < 0.005  # the 2 % test is meaningful
    assert abs(r2.mean - target) < 4 * r2.sem + 0.005 * target  # O(dt^2) bias


# -- melts under shear (slow) ---------------------------------------------------


def melt_shear_run(
    N: int,
    gamma_dot: float,
    n_steps: int,
    seed: int = 1,
    edge: float = 4.0,
    n_equil: int = 2000,
    period: int = 20,
):
    """2D melt of FENE N-mers (paper fluid) under Lees-Edwards shear.

    Returns ``(ChainSampler, StressSampler, sim)`` after ``n_equil`` + ``n_steps``.
    """
    from vrheo.flow.lees_edwards import LeesEdwardsSimulation
    from vrheo.measure.stress import StressSampler
    from vrheo.polymers import build_melt

    box = vr.Box((edge, edge))
    st, bonds = build_melt(box, 0.2, N, seed=seed)
    fl = vr.SDPDFluid(dim=2, h=0.8, eta=3.0, c=80.0, kT=1.0)
    sim = LeesEdwardsSimulation(st, fl, gamma_dot, seed=seed, dt=5e-4)
    sim.add(bonds)
    sim.run(n_equil)
    cs = ChainSampler(bonds.chain_tags, period=period, lambda_max=bonds.lambda_max)
    ss = StressSampler(
        period=period, streaming=sim.streaming_velocity, bonded=bonds.pair_forces
    )
    sim.add(cs)
    sim.add(ss)
    sim.run(n_steps)
    return cs, ss, sim


@pytest.mark.validation
@pytest.mark.slow
def test_melt_shear_orientation_and_stretch():
    """<theta> below 45 deg and falling with rate; <R^2> rising with rate (N = 4)."""
    res = {}
    for gd in (1.0, 10.0):
        cs, _, _ = melt_shear_run(4, gd, 20000)
        res[gd] = (cs.mean_theta(), cs.mean_R2())
    th1, th10 = res[1.0][0], res[10.0][0]
    r1, r10 = res[1.0][1], res[10.0][1]
    assert th1.mean < math.pi / 4
    assert th10.mean + 2 * th10.sem < th1.mean - 2 * th1.sem
    assert r10.mean - 2 * r10.sem > r1.mean + 2 * r1.sem
