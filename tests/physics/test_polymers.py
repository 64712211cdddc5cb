"""Polymer validation (docs/theory.md sections 9 and 10).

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
   ``k = 25 kT/lambda^2`` (not lambda^2/15 in 3D, which is the denominator of
   the formula without the numerator D/2 = 1.5; the exact integral below
   confirms lambda^2/10).
2. Melts of FENE chains (paper fluid) in Lees-Edwards simple shear: chain
   stretching/orientation and the polymer stress (slow, run by hand).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vrheo as vr
from vrheo.measure.chains import ChainSampler
from vrheo.measure.statistics import MeanWithError, mean_with_error
from vrheo.physics.bonds import BONDS_OK, add_fene_forces

from .checks import FLUID_ETA_OVER_INPUT, check_close, check_greater, t_sigma
from .checks import seed as run_seed


def fene_dimer_r2_exact(dim: int, k: float, lam: float, kT: float) -> float:
    """Analytic ``<r^2>`` of a FENE dimer in equilibrium (docs/theory.md section 9)."""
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
    series = baoab_fene_dimers(
        dim, 2000, k, lam, kT, n_steps=6000, dt=0.02, seed=run_seed(dim)
    )
    r2 = mean_with_error(series, equilibrate=False)
    # BAOAB's configurational bias is O(dt^2), below the 0.1 % error here
    check_close(f"FENE dimer <r^2>/exact ({dim}D)", r2.scaled(1 / target), 1.0, 0.02)


# -- melts and solutions under shear (slow) --------------------------------------


def shear_measurement(
    N: int,
    gamma_dot: float,
    n_steps: int,
    seed: int = 1,
    edge: float = 4.0,
    n_equil: int = 4000,
    phi: float = 1.0,
    period: int = 20,
    dt: float = 5e-4,
    lambda_max: float | None = None,
) -> dict:
    """2D FENE N-mers (paper fluid) under Lees-Edwards simple shear.

    ``N = 1``: pure solvent; ``phi = 1``: melt (``build_melt``), else solution
    (``build_solution``); ``lambda_max`` default 1.5 h, ``k = 25 kT/lambda^2``.
    After ``n_equil`` steps, samples every ``period`` steps the IK stress of
    the whole box (bond part from ``FENEBonds.pair_forces``; random virial
    left out, zero mean) and the chain statistics. Returns a dict of
    ``[mean, sem, g]`` triples.
    """
    import time

    from vrheo.measure.rheology import normal_stress_differences, shear_viscosity
    from vrheo.measure.stress import PART_BONDED, PART_NAMES, StressSampler
    from vrheo.polymers import build_melt, build_solution
    from vrheo.simulation.lees_edwards import LeesEdwardsSimulation

    seed = run_seed(seed)
    box = vr.Box((edge, edge))
    fl = vr.SDPDFluid(dim=2, h=0.8, eta=3.0, c=80.0, kT=1.0)
    bonds = None
    if N >= 2 and phi == 1.0:
        st, bonds = build_melt(box, 0.2, N, seed=seed, lambda_max=lambda_max)
    elif N >= 2:
        st, bonds = build_solution(box, 0.2, N, phi, seed=seed, lambda_max=lambda_max)
    else:
        pos = vr.lattice_positions(box, 0.2)
        n = len(pos)
        m = box.volume / n
        st = vr.State(box, pos, vr.maxwell_boltzmann(n, 2, 1.0, m, seed), mass=m)
    sim = LeesEdwardsSimulation(st, fl, gamma_dot, seed=seed, dt=dt)
    if bonds is not None:
        sim.add(bonds)
    t0 = time.time()
    sim.run(n_equil)
    ss = StressSampler(
        period=period,
        streaming=sim.streaming_velocity,
        bonded=None if bonds is None else bonds.pair_forces,
    )
    sim.add(ss)
    cs = None
    if bonds is not None:
        cs = ChainSampler(bonds.chain_tags, period=period, lambda_max=bonds.lambda_max)
        sim.add(cs)
    sim.run(n_steps)
    tot = ss.total_series(include_random=False)
    out: dict = {
        "N": N,
        "gd": gamma_dot,
        "phi": phi,
        "steps": n_steps,
        "equil": n_equil,
        "seed": seed,
        "edge": edge,
        "n_chains": 0 if bonds is None else len(bonds.chain_tags),
        "lambda_max": None if bonds is None else bonds.lambda_max,
    }

    def mw(x):
        return [x.mean, x.sem, x.g]

    if gamma_dot != 0:
        out["eta"] = mw(shear_viscosity(tot, gamma_dot))
        for p, name in enumerate(PART_NAMES):
            a = ss.series[:, p, 0, 1] / gamma_dot
            out["eta_" + name] = mw(mean_with_error(a, equilibrate=False))
    out["N1"] = mw(normal_stress_differences(tot)[0])
    b = ss.series[:, PART_BONDED]
    out["N1_bonded"] = mw(mean_with_error(b[:, 0, 0] - b[:, 1, 1], equilibrate=False))
    if cs is not None:
        out["R2"] = mw(cs.mean_R2())
        out["Rg2"] = mw(cs.mean_Rg2())
        th = cs.mean_theta()
        out["theta_deg"] = [math.degrees(th.mean), math.degrees(th.sem), th.g]
        out["RR"] = cs.conformation_tensor()[:2, :2].ravel().tolist()
    out["wall_s"] = time.time() - t0
    return out


def _lower(a, b, n_sigma=3.0):
    """a < b by more than n_sigma combined standard errors."""
    return b[0] - a[0] > n_sigma * math.hypot(a[1], b[1])


def _mwe(triple) -> MeanWithError:
    return MeanWithError(triple[0], triple[1])


@pytest.mark.validation
def test_melt_shear_rheology_and_chain_statistics():
    """2D melts, paper fluid, 4 x 4 Lees-Edwards boxes (~2 min at 1 thread).

    Every ordering at 3 combined standard errors (docs/validation.md):
    eta(N=2) above the solvent's own viscosity and eta(N=4) above eta(N=2) at
    gamma_dot = 3; N1 > 0 and rising from 3 to 10 (N = 4); <theta> falls and
    <R^2> rises from 3 to 10 (N = 4); shear thinning with the paper's second
    FENE set (N = 4, lambda_max = 3 h, tau_R ~ 2.3): eta falls from 1 to 10.
    """
    solvent = FLUID_ETA_OVER_INPUT.scaled(3.0)
    m2 = shear_measurement(2, 3.0, 20000)
    m4 = shear_measurement(4, 3.0, 20000)
    m4f = shear_measurement(4, 10.0, 20000)
    long = {"lambda_max": 2.4}
    m4l = shear_measurement(4, 1.0, 20000, **long)
    m4lf = shear_measurement(4, 10.0, 20000, **long)
    check_greater("eta(N=2, 3) > solvent", _mwe(m2["eta"]), solvent)
    check_greater("eta(N=4, 3) > eta(N=2, 3)", _mwe(m4["eta"]), _mwe(m2["eta"]))
    check_greater("N1(N=4, 3) > 0", _mwe(m4["N1"]), 0.0)
    check_greater("N1(N=4): 10 > 3", _mwe(m4f["N1"]), _mwe(m4["N1"]))
    check_greater("theta(N=4): 3 > 10", _mwe(m4["theta_deg"]), _mwe(m4f["theta_deg"]))
    check_greater("R2(N=4): 10 > 3", _mwe(m4f["R2"]), _mwe(m4["R2"]))
    check_greater("eta(N=4, 3h): 1 > 10", _mwe(m4l["eta"]), _mwe(m4lf["eta"]))


#: the N = 4 melt's viscosity at gamma_dot = 3 by Lees-Edwards (4 x 4 box,
#: 20 000 steps; docs/validation.md, "Melts under simple shear")
MELT4_ETA_LE_RATE3 = MeanWithError(6.08, 0.09)


@pytest.mark.validation
def test_melt_shear_through_the_boundary_condition_ci():
    """The N = 4 melt sheared at gamma_dot = 3 through the boundary condition
    with the centre-of-mass chain reset (the Fig. 11 item's cell, 3136
    particles, whole core; ~2 min at 1 thread): eta within 3 combined
    standard errors of the Lees-Edwards value. CI precision: the tolerance is
    about 6 % of eta (at most 7.4 %), half of it the reference's error; the
    documented target is 5 % or 2 sigma (docs/paper.md, Fig. 11). The bead
    reset reads 10 % high (+0.64) here, so the check fails if the chains are
    reset bead by bead."""
    from vrheo.experiment import Experiment
    from vrheo.io.config import validate_experiment
    from vrheo.reproduce.core import base_config, with_keys

    # the Fig. 11 item's point (24 000 steps, 4000 of them equilibration)
    keys = {"flow.gamma_dot": 3.0, "run.seed": run_seed(1)}
    exp = Experiment(
        validate_experiment(with_keys(base_config("melt_shear_bc.toml"), keys))
    )
    exp.run_to()
    q = exp.results()["eta_s"]
    eta = MeanWithError(q["value"], q["error"])
    check_close("melt BC eta (centre-of-mass reset) vs LE", eta,
                MELT4_ETA_LE_RATE3, max_tol=0.45)  # fmt: skip


@pytest.mark.validation
@pytest.mark.slow
def test_dimer_melt_with_lambda_max_3h_shear_thins():
    """N = 2 melt with the paper's second FENE set, lambda_max = 3 h (Fig. 11;
    k = 25 kT/lambda_max^2), 8 x 8 box, 10000 + 40000 steps per rate (~8 min
    at 1 thread; docs/validation.md).

    Its end-to-end relaxation time (~0.67, 3.6x that of lambda_max = 1.5 h)
    puts gamma_dot = 3 and 10 at Wi ~ 2 and ~7: eta falls between them (shear
    thinning), stays above the solvent's (3.1), and N1 and <R^2> rise while
    <theta> falls.
    """
    kw = {"edge": 8.0, "n_equil": 10000, "period": 5, "lambda_max": 2.4}
    m3 = shear_measurement(2, 3.0, 40000, **kw)
    m10 = shear_measurement(2, 10.0, 40000, **kw)
    print(f"\neta: {m3['eta'][:2]} at 3, {m10['eta'][:2]} at 10")
    assert _lower(m10["eta"], m3["eta"], 4.0)  # shear thinning
    assert _lower([3.1, 0.0], m10["eta"])
    assert _lower(m3["N1"], m10["N1"])
    assert _lower(m3["R2"], m10["R2"])
    assert _lower(m10["theta_deg"], m3["theta_deg"])


def melt_relaxation_time(
    N: int,
    seed: int = 1,
    n_samples: int = 2000,
    edge: float = 4.0,
    lambda_max: float | None = None,
    every: int = 10,
    n_equil: int = 4000,
) -> float:
    """End-to-end relaxation time of a 2D melt at rest (``edge`` box, dt 5e-4).

    ``n_equil`` equilibration steps, then R of every chain every ``every``
    steps (``end_to_end_autocorrelation`` to 800 lags / ``relaxation_time``,
    which integrates to the first drop below 0.05: the N = 4 melt (tau_R ~
    0.7) can stay above it for 400 lags, 2 time units, on some trajectories;
    where it drops earlier the longer window changes nothing).
    """
    from vrheo.measure.chains import (
        chain_snapshot,
        end_to_end_autocorrelation,
        relaxation_time,
    )
    from vrheo.polymers import build_melt

    seed = run_seed(seed)
    fl = vr.SDPDFluid(dim=2, h=0.8, eta=3.0, c=80.0, kT=1.0)
    st, bonds = build_melt(
        vr.Box((edge, edge)), 0.2, N, seed=seed, lambda_max=lambda_max
    )
    sim = vr.Simulation(st, fl, seed=seed, dt=5e-4)
    sim.add(bonds)
    sim.run(n_equil)
    R = []
    for _ in range(n_samples):
        sim.run(every)
        R.append(chain_snapshot(sim, bonds.chain_tags)[0])
    C = end_to_end_autocorrelation(np.array(R), 800)
    return relaxation_time(C, every * sim.dt)


@pytest.mark.validation
def test_melt_relaxation_times_set_the_onset_of_shear_thinning():
    """tau_R of N = 2, 4 melts, 8 seeds each (~3 min at 1 thread; docs/validation.md).

    The Weissenberg number Wi = gamma_dot tau_R says where shear thinning can
    start (Wi ~ 1): tau_R grows with N (Rouse-like, ~N^2), and over
    gamma_dot = 0.1-1 both melts have Wi < 1 (Newtonian plateau). The ratio
    against discrete Rouse at 3 Student-t errors of the seeds (7 dof).
    """
    from vrheo.measure.statistics import ratio_of

    seeds = tuple(range(1, 9))
    t2 = np.array([melt_relaxation_time(2, seed=s) for s in seeds])
    t4 = np.array([melt_relaxation_time(4, seed=s) for s in seeds])

    def over_seeds(a):
        return MeanWithError(a.mean(), a.std(ddof=1) / np.sqrt(len(a)), n=len(a))

    tau2, tau4 = over_seeds(t2), over_seeds(t4)
    print(f"\ntau_R per seed: N = 2 {t2.round(3)}, N = 4 {t4.round(3)}")
    print(f"  N = 2: Wi at 1, 3, 10 = {[round(g * tau2.mean, 2) for g in (1, 3, 10)]}")
    print(f"  N = 4: Wi at 1, 3, 10 = {[round(g * tau4.mean, 2) for g in (1, 3, 10)]}")
    # the longest Rouse time of a discrete N-bead chain goes as
    # 1 / sin^2(pi / 2N): tau(4)/tau(2) = sin^2(pi/4) / sin^2(pi/8) = 3.41
    rouse = math.sin(math.pi / 4) ** 2 / math.sin(math.pi / 8) ** 2
    n_sigma = t_sigma(len(seeds) - 1)
    check_close("tau_R(4)/tau_R(2) vs Rouse", ratio_of(tau4, tau2), rouse, 0.6,
                n_sigma=n_sigma)  # fmt: skip
    # Wi = gamma_dot tau_R < 1 at gamma_dot = 1 for N = 4 (Newtonian plateau)
    check_greater("1 - tau_R(4) * 1", MeanWithError(1.0 - tau4.mean, tau4.sem), 0.0,
                  n_sigma=n_sigma)  # fmt: skip


def extension_measurement(
    N: int,
    eps_dot: float,
    n_steps: int,
    seed: int = 1,
    n_equil: int = 2000,
    period: int = 20,
    dt: float = 5e-4,
    n_u: int = 10,
    core_h: float = 4.0,
    measure_h: float | None = None,
) -> dict:
    """2D melt of FENE N-mers in planar extension by the flow-BC scheme.

    ``FlowDomain(l = core_h h, l_bc = 2h, l_0 = 3.75h)`` (default 4 h: 12.4 x
    12.4, 3844 particles), stagnation point at the core centre, stress and
    chains measured in the central square of side ``measure_h`` h (default
    the whole core), velocity imposition in
    Omega_bc every ``n_u`` steps, chains placed on the whole lattice (``N = 1``:
    solvent). Samples the IK stress of the core (bond part included) and the
    statistics of the chains whose centre is in the core, orientation to the
    stretching direction x. ``eta_E = (sigma_xx - sigma_yy)/eps_dot``;
    ``eta_E_core_rate`` divides by the core's measured rate instead,
    ``(L_xx - L_yy)/2`` of the fitted core gradient ``L_core``.
    """
    import time

    from vrheo.flow.domain import FlowDomain
    from vrheo.flow.fields import planar_extension
    from vrheo.flow.imposition import VelocityImposition
    from vrheo.flow.metrics import FlowFieldSampler
    from vrheo.geometry.chains import chain_bonds, place_chains
    from vrheo.measure.rheology import planar_extensional_viscosity
    from vrheo.measure.stress import PART_BONDED, StressSampler
    from vrheo.polymers import FENEBonds, default_fene_parameters

    H = 0.8
    dom = FlowDomain(core_h * H, 2 * H, 3.75 * H, 0.2, 2)
    field = planar_extension(eps_dot, dim=2, x_c=dom.stagnation_point("core"))
    fl = vr.SDPDFluid(2, H, rho0=1.0, c=80.0, eta=3.0, kT=1.0)
    st = dom.build(fl, seed=seed, field=field, flow_init="inner")
    bonds = None
    if N >= 2:
        ch = place_chains(st.pos, dom.box, N, st.n // N, seed)
        st.typeid[ch.ravel()] = 1
        b, cob = chain_bonds(st.tag[ch])
        k, lam = default_fene_parameters(H, 1.0)
        bonds = FENEBonds(b, k, lam, cob, chain_tags=st.tag[ch])
    corners = np.array([dom.bc_lo, dom.bc_hi])
    v_flow = float(np.abs(field(corners)).max())
    sim = vr.Simulation(st, fl, dt=dt, seed=seed, v_flow=v_flow)
    sim.add(VelocityImposition(field, dom, period=n_u))
    if bonds is not None:
        sim.add(bonds)
    t0 = time.time()
    core = (dom.core_lo, dom.core_hi)
    if measure_h is not None:
        lo, hi = dom.core_lo.copy(), dom.core_hi.copy()
        mid = 0.5 * (lo[:2] + hi[:2])
        lo[:2], hi[:2] = mid - 0.5 * measure_h * H, mid + 0.5 * measure_h * H
        core = (lo, hi)
    ss = StressSampler(
        region=core,
        period=period,
        streaming=field,
        start=n_equil,
        bonded=None if bonds is None else bonds.pair_forces,
    )
    sim.add(ss)
    cs = None
    if bonds is not None:
        cs = ChainSampler(
            bonds.chain_tags,
            period=period,
            region=core,
            direction=(1, 0, 0),
            lambda_max=bonds.lambda_max,
            start=n_equil,
        )
        sim.add(cs)
    ffs = FlowFieldSampler(dom, field, period=period, start_step=n_equil)
    sim.add(ffs)
    sim.run(n_equil + n_steps)
    out: dict = {"N": N, "eps": eps_dot, "n": st.n, "steps": n_steps, "seed": seed}
    out.update(n_u=n_u, core_h=core_h, measure_h=measure_h)
    S = ss.total_series(include_random=False)
    e = planar_extensional_viscosity(S, eps_dot)
    out["eta_E"] = [e.mean, e.sem, e.g]
    fit = ffs.fit_gradient()
    out["L_core"] = fit["L"].tolist()
    out["L_core_err"] = fit["stderr"].tolist()
    rate = MeanWithError(
        0.5 * (fit["L"][0, 0] - fit["L"][1, 1]),
        0.5 * math.hypot(fit["stderr"][0, 0], fit["stderr"][1, 1]),
    )
    ec = planar_extensional_viscosity(S, rate)
    out["eta_E_core_rate"] = [ec.mean, ec.sem, ec.g]
    if bonds is not None:  # the bond (FENE) part alone
        eb = planar_extensional_viscosity(ss.series[:, PART_BONDED], eps_dot)
        out["eta_E_bonded"] = [eb.mean, eb.sem, eb.g]
    if cs is not None:
        r = cs.mean_R2()
        out["R2"] = [r.mean, r.sem, r.g]
        th = cs.mean_theta()
        out["theta_deg"] = [math.degrees(th.mean), math.degrees(th.sem), th.g]
    out["wall_s"] = time.time() - t0
    return out


@pytest.mark.validation
@pytest.mark.slow
def test_melt_planar_extension_flow_curve():
    """Melts in planar extension through the flow boundary conditions
    (``extension_measurement``: 8h core measured in its central 4h, away from
    the chains that the shell deforms affinely; 6084 particles, 2000 + 10000
    steps per point, ~7 min at 1 thread; docs/validation.md).

    eta_E of the melts lies above the Newtonian solvent's 4 eta_s (4 x 3.1)
    and rises with N; the bond part carries the difference; the N = 4 chains
    in the core stretch and align with the stretching direction as the rate
    rises.
    """
    kw = {"core_h": 8.0, "measure_h": 4.0}  # 2h from the shell (see docstring)
    m2 = extension_measurement(2, 2.0, 10000, **kw)
    m4 = extension_measurement(4, 2.0, 10000, **kw)
    m4s = extension_measurement(4, 0.5, 10000, **kw)
    print(f"\neta_E: N = 2 {m2['eta_E'][:2]}, N = 4 {m4['eta_E'][:2]} (eps 2)")
    assert _lower([4 * 3.1, 0.0], m2["eta_E"], 4.0)
    assert _lower(m2["eta_E"], m4["eta_E"], 4.0)
    assert _lower(m2["eta_E_bonded"], m4["eta_E_bonded"], 4.0)
    assert _lower(m4s["R2"], m4["R2"])
    assert _lower(m4["theta_deg"], m4s["theta_deg"])


if __name__ == "__main__":  # measurement driver for docs/validation.md
    # shear:      N GAMMA_DOT N_STEPS [SEED EDGE N_EQUIL PHI] [key=value ...]
    # extension:  extension N EPS_DOT N_STEPS [SEED] [key=value ...]
    # relaxation: relaxation N [SEED] [key=value ...]
    # key=value: any keyword of the measurement function (lambda_max=2.4,
    # period=5, edge=8.0, ...), parsed as a Python literal
    import ast
    import json
    import sys

    pos_args = [x for x in sys.argv[1:] if "=" not in x]
    kw = {
        k: ast.literal_eval(v)
        for k, v in (x.split("=", 1) for x in sys.argv[1:] if "=" in x)
    }
    if pos_args[0] == "extension":
        a = pos_args[1:]
        if len(a) > 3:
            kw["seed"] = int(a[3])
        res = extension_measurement(int(a[0]), float(a[1]), int(a[2]), **kw)
    elif pos_args[0] == "relaxation":
        a = pos_args[1:]
        if len(a) > 1:
            kw["seed"] = int(a[1])
        res = {"N": int(a[0]), **kw, "tau_R": melt_relaxation_time(int(a[0]), **kw)}
    else:
        a = pos_args
        for k, t, v in zip(
            ("seed", "edge", "n_equil", "phi"),
            (int, float, int, float),
            a[3:],
            strict=False,
        ):
            kw[k] = t(v)
        res = shear_measurement(int(a[0]), float(a[1]), int(a[2]), **kw)
    print(json.dumps(res))
