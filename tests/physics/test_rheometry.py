"""Rheometry validation: equilibrium stress, Lees-Edwards and reverse-Poiseuille
viscosities, the boundary-condition method (shear, planar extension).

Paper fluid: rho0 = 1, dx = 0.2, h = 0.8, eta = 3, c = 80, kT = 1, pb = 0,
automatic dt (docs/theory.md section 6). The stress is the IK stress of
``vrheo.measure.stress`` (without the random virial, an unbiased variance
reduction: docs/theory.md section 7); error bars are standard errors of
``mean_with_error`` (the conservative estimator). Every CI check is at 3
combined standard errors (``tests/physics/checks.py``). Numbers and commands:
docs/validation.md.

CI set: ``pytest -m "validation and not slow" tests/physics/test_rheometry.py``;
long ones: ``pytest -m slow tests/physics/test_rheometry.py -s``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vrheo as vr
from vrheo.flow.poiseuille import ReversePoiseuilleForce, reverse_poiseuille_profile
from vrheo.measure.profiles import SlabProfile
from vrheo.measure.rheology import (
    planar_extensional_viscosity,
    reverse_poiseuille_viscosity,
    shear_viscosity,
    trouton_ratio,
)
from vrheo.measure.statistics import (
    MeanWithError,
    agree_within,
    block_mean,
    mean_with_error,
)
from vrheo.measure.stress import PART_KINETIC, StressSampler
from vrheo.measure.thermo import kinetic_temperature
from vrheo.simulation.lees_edwards import LeesEdwardsSimulation

from .checks import (
    FLUID_ETA_OVER_INPUT,
    FLUID_ETA_OVER_INPUT_KH126,
    check_close,
    t_sigma,
)
from .checks import seed as run_seed

ETA = 3.0
RESULTS: dict[str, object] = {}


def paper_state(edges, seed, kT=1.0, jitter=0.0):
    """A lattice of the paper fluid at number density 1/dx^2 (mass rho0 dx^2)."""
    box = vr.Box(edges)
    pos = vr.lattice_positions(box, 0.2)
    if jitter:
        from vrheo.geometry.lattice import jitter as shake

        pos = shake(pos, box, jitter, seed + 100)
    n = pos.shape[0]
    m = box.volume / n
    vel = vr.maxwell_boltzmann(n, box.dim, kT, m, seed)
    return vr.State(box, pos, vel, mass=m)


def fluid(dim=2, **kw):
    return vr.SDPDFluid(dim, 0.8, rho0=1.0, c=80.0, eta=ETA, kT=1.0, **kw)


# -- equilibrium ------------------------------------------------------------------
def equilibrium_stress(edge, steps, dt=None, period=2, seed=3, warm=None):
    """Whole-box stress series at rest and the kinetic temperature samples."""
    seed = run_seed(seed)
    st = paper_state((edge, edge), seed, jitter=0.05)
    sim = vr.Simulation(st, fluid(), dt=dt, seed=seed)
    sim.run(max(1000, steps // 10) if warm is None else warm)
    samp = StressSampler(period=period)
    kts: list[float] = []

    class RecordT:
        def __init__(self):
            self.period = period

        def __call__(self, s):
            kts.append(kinetic_temperature(s.state.vel, s.state.mass, 2))

    sim.add(samp)
    sim.add(RecordT())
    sim.run(steps)
    n = sim.state.n / sim.state.box.volume
    return sim, samp, np.array(kts), n


def at_rest_series(samp, n) -> dict[str, np.ndarray]:
    """The series the at-rest checks test: sigma_xx - sigma_yy, sigma_xy and
    the pressure of the total stress (no random virial), the kinetic
    sigma_xy / n and the kinetic temperatures -sigma^K_aa / n."""
    S = samp.total_series(include_random=False)
    kin = samp.series[:, PART_KINETIC]
    return {
        "sxx-syy": S[:, 0, 0] - S[:, 1, 1],
        "sxy": 0.5 * (S[:, 0, 1] + S[:, 1, 0]),
        "pressure": -0.5 * (S[:, 0, 0] + S[:, 1, 1]),
        "kxy": kin[:, 0, 1] / n,
        "kT_xx": -kin[:, 0, 0] / n,
        "kT_yy": -kin[:, 1, 1] / n,
    }


def check_equilibrium(samp, kts, n, kT_tol=None):
    series = at_rest_series(samp, n)
    est = {k: mean_with_error(a) for k, a in series.items()}
    diff, sxy, kxy = est["sxx-syy"], est["sxy"], est["kxy"]
    out = {k: est[k] for k in ("sxx-syy", "sxy", "pressure", "kT_xx", "kT_yy")}
    out["kT_kin"] = float(np.mean(kts))
    # isotropic mean stress, no shear stress at rest
    assert diff.covers(0.0, 3.0), diff
    assert sxy.covers(0.0, 3.0), sxy
    assert kxy.covers(0.0, 3.0), kxy
    # the kinetic part against the input kT (its identity with the measured
    # kinetic temperature, sample by sample, is a unit test of the code:
    # tests/unit/test_measure_stress.py)
    if kT_tol is not None:
        for k in (est["kT_xx"], est["kT_yy"]):
            assert abs(k.mean - 1.0) < kT_tol, k
    return out


def equilibrium_replica_means(samp, kts, n) -> dict[str, float]:
    """One replica's plain means of the at-rest checks' quantities."""
    means = {k: float(np.mean(a)) for k, a in at_rest_series(samp, n).items()}
    means["kT_kin"] = float(np.mean(kts))
    return means


#: replicas of the CI at-rest test (independent seeds and initial jitter)
EQUILIBRIUM_REPLICAS = 8


@pytest.mark.validation
def test_zero_flow_equilibrium_stress_is_isotropic():
    """sigma_xx - sigma_yy, sigma_xy and the kinetic sigma_xy vanish at rest
    within the 3-sigma-equivalent Student t of 8 independent replicas, and
    the kinetic part is -n kT I with the input kT within 2 %.

    Replicas, not one long run: over 40 seeds of the former single 6000-step
    run, the seed-to-seed scatter of sigma_xx - sigma_yy was 1.30 times its
    mean single-run error bar (a slow component, ~0.3 % of the variance
    correlated beyond 1500 samples, that one series cannot see), so that the
    3-sigma check failed about three times as often as it should
    (docs/validation.md, "Flakiness")."""
    reps = []
    for r in range(EQUILIBRIUM_REPLICAS):
        sim, samp, kts, n = equilibrium_stress(
            edge=4.0, steps=1500, seed=3 + 50 * r, warm=1000
        )
        reps.append(equilibrium_replica_means(samp, kts, n))
    out = {k: block_mean(np.array([m[k] for m in reps])) for k in reps[0]}
    tol = t_sigma(EQUILIBRIUM_REPLICAS - 1)
    for k in ("sxx-syy", "sxy", "kxy"):
        assert out[k].covers(0.0, tol), (k, out[k])
    # kinetic part = -n kT I with the input kT (the engine's predictor
    # lambda = 1/2 keeps kT_kin within ~0.5 % at the automatic dt)
    for k in ("kT_xx", "kT_yy"):
        assert abs(out[k].mean - 1.0) < 0.02, (k, out[k])
    RESULTS["equilibrium_auto_dt"] = out
    print("\nequilibrium (dt auto =", sim.dt, "):", {k: str(v) for k, v in out.items()})


@pytest.mark.validation
def test_zero_flow_equilibrium_kinetic_part_is_minus_n_kT_small_dt():
    """At the paper's dt = 1e-4 the kinetic temperature is within 2 % of kT
    and the stress is isotropic (30 000 steps of a 4 x 4 box, ~15 s: cheap
    enough for CI, where it runs since 2026-12-24)."""
    sim, samp, kts, n = equilibrium_stress(edge=4.0, steps=30000, dt=1e-4, period=10)
    out = check_equilibrium(samp, kts, n, kT_tol=0.02)
    RESULTS["equilibrium_dt_1e-4"] = out
    print("\nequilibrium (dt = 1e-4):", {k: str(v) for k, v in out.items()})


# -- Lees-Edwards -----------------------------------------------------------------
def lees_edwards_viscosity(gamma_dot, edge, steps, period=2, seed=1, dim=2):
    """eta_s from Lees-Edwards shear (whole box, streaming field subtracted)."""
    seed = run_seed(seed)
    sim = LeesEdwardsSimulation(
        paper_state((edge,) * dim, seed), fluid(dim), gamma_dot, seed=seed
    )
    sim.run(1000)
    samp = StressSampler(period=period, streaming=sim.streaming_velocity)
    sim.add(samp)
    sim.run(steps)
    S = samp.total_series(include_random=False)
    eta = shear_viscosity(S, gamma_dot, equilibrate=True)
    parts = samp.mean[0, :, 0, 1] / gamma_dot
    return eta, parts, samp


def poiseuille_viscosity(g, edge, steps, period=5, seed=2, edge_x=None, warm=1000):
    """eta from a reverse-Poiseuille profile fit (20 slabs along y).

    ``edge`` is the period L_y; the profile's fundamental wavenumber
    k = 2 pi / L_y probes the SDPD viscosity at k h = 2 pi h / L_y (1.26 for
    L_y = 4, 0.39 for L_y = 12.8); Lees-Edwards measures k = 0.
    """
    edge_x = edge if edge_x is None else edge_x
    seed = run_seed(seed)
    st = paper_state((edge_x, edge), seed)
    st.vel[:, 0] += reverse_poiseuille_profile(st.pos[:, 1], edge, g, 1.0, ETA)
    st.vel[:, 0] -= st.vel[:, 0].mean()
    v_max = g * edge**2 / (32 * ETA)
    sim = vr.Simulation(st, fluid(), seed=seed, v_flow=v_max)
    sim.add(ReversePoiseuilleForce(g))
    sim.run(warm)
    prof = SlabProfile(axis=1, n_bins=20, period=period, stress=False)
    sim.add(prof)
    sim.run(steps)
    rho = st.mass.sum() / st.box.volume
    eta, _ = reverse_poiseuille_viscosity(
        prof.edges, prof.velocity_series[:, :, 0], edge, g, rho, equilibrate=True
    )
    return eta, prof


@pytest.fixture(scope="module")
def le_ci():
    return lees_edwards_viscosity(gamma_dot=2.0, edge=4.0, steps=16000)


@pytest.fixture(scope="module")
def rp_ci():
    return poiseuille_viscosity(g=20.0, edge=4.0, steps=16000)


@pytest.mark.validation
def test_lees_edwards_shear_viscosity(le_ci):
    """LE 4 x 4, gamma_dot = 2, 16000 steps: the fluid's own viscosity.

    Reference: the boundary-free k -> 0 shear-wave value (``checks``), 3
    combined standard errors; documented CI tolerance 8 % of eta.
    """
    eta, parts, samp = le_ci
    r = eta.scaled(1 / ETA)
    RESULTS["le_gamma2"] = r
    print(f"\nLees-Edwards gamma_dot=2: eta_s/eta = {r}; parts/eta = {parts / ETA}")
    check_close("LE eta_s/eta", r, FLUID_ETA_OVER_INPUT, max_tol=0.08)
    # the kinetic streaming field is subtracted: no spurious first normal stress
    S = samp.total_series(include_random=False)
    n1 = mean_with_error(S[:, 0, 0] - S[:, 1, 1])
    check_close("LE N1 (Newtonian: 0)", n1, 0.0, max_tol=0.5 * ETA * 2.0)


@pytest.mark.validation
def test_reverse_poiseuille_viscosity(rp_ci):
    """RP 4 x 4, g = 20, 16000 steps; CI tolerance 10 % of eta.

    The profile's fundamental mode has k h = 1.26: the reference is the
    fluid's viscosity at that wavenumber (shear waves, 1.027 +- 0.017 eta),
    not the k -> 0 value (the long RP box of the slow tier, k h = 0.39, is
    compared with Lees-Edwards there).
    """
    eta, prof = rp_ci
    r = eta.scaled(1 / ETA)
    RESULTS["rp_g20"] = r
    print(f"\nreverse Poiseuille g=20: eta/eta_in = {r}")
    check_close("RP eta/eta_in", r, FLUID_ETA_OVER_INPUT_KH126, max_tol=0.10)
    # the profile is antisymmetric about the half planes (no drift left)
    v = prof.velocity[:, 0]
    assert abs(v.mean()) < 0.2


RP_SEEDS = (2, 3, 4, 5, 6)


@pytest.fixture(scope="module")
def references_long():
    """LE 8 x 8 at gamma_dot = 1 (30000 steps) and RP L_y = 12.8 (2e5 steps).

    The long-wavelength RP profile relaxes in (L_y/2 pi)^2/nu ~ 1.4 time
    units: 4e4 steps gave only ~6 independent samples (a 2 % error bar). RP
    is run for RP_SEEDS and combined with the seed-to-seed standard error:
    the single-run (pymbar) error bars of the profile fit are ~2.5x too small
    (seeds 3 and 4 differ by 3 of them; docs/validation.md).
    """
    le, parts, _ = lees_edwards_viscosity(1.0, 8.0, 30000, period=2)
    runs = [
        poiseuille_viscosity(3.0, 12.8, 200_000, seed=s, edge_x=2.0, warm=3000)[0]
        for s in RP_SEEDS
    ]
    vals = np.array([r.mean for r in runs])
    print(f"\nRP L_y=12.8 per seed {RP_SEEDS}: eta/eta_in = {(vals / ETA).round(4)}")
    rp = MeanWithError(vals.mean(), vals.std(ddof=1) / np.sqrt(len(vals)), n=len(vals))
    return le, parts, rp


@pytest.mark.validation
@pytest.mark.slow
def test_reference_methods_long(references_long):
    """LE (8 x 8 box, gamma_dot = 1) and RP (L_y = 12.8, k h = 0.39) agree.

    Small boxes are avoided on purpose: a 4 x 4 LE box reads ~3 % high and a
    4 x 4 RP box probes k h = 1.26 (see docs/validation.md).
    """
    le, parts, rp = references_long
    RESULTS["le_gamma1_long"] = le.scaled(1 / ETA)
    RESULTS["rp_g3_long"] = rp.scaled(1 / ETA)
    print(
        f"\nLE 8x8 gamma_dot=1: eta_s/eta = {le.scaled(1 / ETA)}, parts {parts / ETA}"
    )
    print(f"RP L_y=12.8 g=3: eta/eta_in = {rp.scaled(1 / ETA)}")
    assert agree_within(le, rp, 2.0), (le, rp)
    assert le.rel_sem < 0.03 and rp.rel_sem < 0.03


@pytest.fixture(scope="module")
def bc_shear_long():
    """BC simple shear at gamma_dot = 1, 1e5 steps: eta_s with the measured rate."""
    S, fit = boundary_method_run("shear", 1.0, 100_000, seed=11)
    g_meas = MeanWithError(fit["L"][0, 1], fit["stderr"][0, 1])
    bc = shear_viscosity(S, g_meas)
    print(
        f"\nBC shear 1e5 steps: gamma_dot measured {g_meas}, eta_s/eta = "
        f"{bc.scaled(1 / ETA)}"
    )
    return bc


def _ratio(bc, ref, name):
    ratio = bc.mean / ref.mean
    err = ratio * np.hypot(bc.rel_sem, ref.rel_sem)
    print(f"  BC / {name} = {ratio:.4f} +- {err:.4f} (ref {ref.scaled(1 / ETA)})")
    return ratio, err


@pytest.mark.validation
@pytest.mark.slow
def test_boundary_method_agrees_with_lees_edwards_within_3_percent(
    bc_shear_long, references_long
):
    """The BC method measures the fluid's own viscosity, to 3 %.

    BC simple shear at gamma_dot = 1 (measured core rate), 1e5 steps, against
    Lees-Edwards of the same fluid (8 x 8, the homogeneous k = 0 reference):
    within 3 % with a combined standard error below 1.5 %, so that the
    statement is resolved by the data (~25 min on one core with the RP run).
    The boundary-free shear-wave comparison is in
    test_viscosity_equilibrium.py (docs/validation.md).
    """
    le, _, _ = references_long
    ratio, err = _ratio(bc_shear_long, le, "LE 8x8")
    assert abs(ratio - 1.0) < 0.03
    assert err < 0.015


@pytest.mark.validation
@pytest.mark.slow
def test_boundary_method_agrees_with_reverse_poiseuille_within_3_percent(
    bc_shear_long, references_long
):
    """The same against reverse Poiseuille (L_y = 12.8, kh = 0.39, 2e5 steps).

    Measured: RP over 5 seeds 1.034 +- 0.006 (seed-to-seed error), BC / RP =
    1.021 +- 0.011 (one seed alone: 1.030 +- 0.012).
    """
    _, _, rp = references_long
    ratio, err = _ratio(bc_shear_long, rp, "RP 12.8")
    assert err < 0.015
    assert abs(ratio - 1.0) < 0.03


def flow_curve_chi2(schedule):
    """chi^2 of LE eta_s(gamma_dot) against their weighted mean (4 x 4 box)."""
    etas = []
    for gd, steps in schedule:
        eta, _, _ = lees_edwards_viscosity(gd, 4.0, steps)
        etas.append(eta)
        print(f"\ngamma_dot = {gd}: eta_s/eta = {eta.scaled(1 / ETA)}")
    mean = np.average([e.mean for e in etas], weights=[1 / e.sem**2 for e in etas])
    chi2 = sum(((e.mean - mean) / e.sem) ** 2 for e in etas)
    print(f"flow curve: weighted mean eta_s/eta {mean / ETA:.4f}, chi2 = {chi2:.2f}")
    return etas, chi2


# chi^2 with 3 degrees of freedom: 14.16 is the 3-sigma (p = 0.0027) level
CHI2_3DOF_3SIGMA = 14.16


@pytest.mark.validation
def test_flow_curve_is_flat_ci():
    """eta_s(gamma_dot) of the Newtonian fluid flat over 0.5-4 (LE, ~1 min).

    Flat = chi^2 below its 3-sigma level; every rate resolved to 12 % of eta
    (3 sigma) so that flatness means something.
    """
    etas, chi2 = flow_curve_chi2(
        ((0.5, 50000), (1.0, 15000), (2.0, 10000), (4.0, 6000))
    )
    RESULTS["flow_curve_ci"] = etas
    for e in etas:
        assert 3 * e.rel_sem < 0.12, e
    assert chi2 < CHI2_3DOF_3SIGMA, (chi2, [str(e) for e in etas])


@pytest.mark.validation
@pytest.mark.slow
def test_flow_curve_is_flat():
    """eta_s(gamma_dot) of the Newtonian fluid at 4 rates, Lees-Edwards."""
    etas, chi2 = flow_curve_chi2(
        ((0.5, 40000), (1.0, 30000), (2.0, 20000), (4.0, 12000))
    )
    RESULTS["flow_curve"] = etas
    assert chi2 < CHI2_3DOF_3SIGMA, (chi2, [str(e) for e in etas])


# -- boundary-condition method (vrheo.flow) -----------------------------------------
def boundary_method_run(
    flow,
    rate,
    steps,
    l=4.8,
    l_bc=1.6,
    l_0=1.6,
    seed=1,
    dim=2,
    start=2000,
    n_u=10,
    period=10,
):
    """Core stress series and measured core gradient of a boundary-condition flow.

    ``flow``: "shear", "extension" (planar) or "uniaxial" (3D); ``n_u``: steps
    between velocity resets in the shell; ``period``: steps between stress
    samples.
    """
    from vrheo.flow.domain import FlowDomain
    from vrheo.flow.fields import planar_extension, simple_shear, uniaxial_extension
    from vrheo.flow.imposition import VelocityImposition
    from vrheo.flow.metrics import FlowFieldSampler

    seed = run_seed(seed)
    dom = FlowDomain(l, l_bc, l_0, 0.2, dim)
    if flow == "uniaxial":
        field = uniaxial_extension(rate, x_c=dom.center)
    else:
        make = simple_shear if flow == "shear" else planar_extension
        field = make(rate, dim, x_c=dom.center[:dim])
    fl = fluid(dim)
    st = dom.build(fl, seed, field=field, flow_init="inner")
    U = float(np.abs(field.evaluate(st.pos)).max())
    sim = vr.Simulation(st, fl, seed=seed, v_flow=U)
    samp = StressSampler(
        (dom.core_lo[:dim], dom.core_hi[:dim]),
        period=period,
        streaming=field.evaluate,
        start=start,
    )
    ffs = FlowFieldSampler(dom, field, period=10, start_step=start)
    sim.add(samp)  # sample before the imposition resets Omega_bc
    sim.add(ffs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim.add(VelocityImposition(field, dom, period=n_u))
    sim.run(steps)
    fit = ffs.fit_gradient()
    return samp.total_series(include_random=False), fit


@pytest.fixture(scope="module")
def bc_shear():
    return boundary_method_run("shear", 1.0, BC_SHEAR_CI_STEPS)


BC_SHEAR_CI_STEPS = 20000


@pytest.mark.validation
def test_boundary_method_simple_shear(bc_shear):
    """BC simple shear, gamma_dot = 1 (measured core rate), 20000 steps (~2 min).

    Against the fluid's own viscosity (shear waves, k -> 0) at 3 combined
    standard errors; the documented CI tolerance is 10 % (the 3 % claim needs
    1e5 steps: slow ``test_boundary_method_agrees_with_lees_edwards...``).
    The core rate itself is checked in tests/physics/test_flow_bc.py.
    """
    S, fit = bc_shear
    eta_imp = shear_viscosity(S, 1.0).scaled(1 / ETA)
    g_meas = MeanWithError(fit["L"][0, 1], fit["stderr"][0, 1])
    eta_meas = shear_viscosity(S, g_meas).scaled(1 / ETA)
    RESULTS["bc_shear_imposed"] = eta_imp
    RESULTS["bc_shear_measured"] = eta_meas
    print(f"\nBC shear: eta_s/eta imposed rate {eta_imp}, measured rate {eta_meas}")
    print(f"measured core gradient L = {fit['L'].tolist()} +- {fit['stderr']}")
    check_close("BC shear eta_s/eta", eta_meas, FLUID_ETA_OVER_INPUT, max_tol=0.10)


@pytest.mark.validation
def test_boundary_method_planar_extension_trouton(bc_shear):
    """BC planar extension, eps_dot = 1, 10000 steps (~2 min): Trouton ratio 4.

    eta_E with the measured core rate over the BC shear eta_s (also measured
    rate); 3 combined standard errors, documented CI tolerance 12 % of 4 (the
    slow tier's 5 % needs ~4x the samples). At N_u = 10 the core rate is
    ~4 % below the imposed one (the buffer's pressure decelerates Omega_bc
    between resets, docs/validation.md): the measured rate is the one used.
    """
    S_sh, fit_sh = bc_shear
    g_meas = MeanWithError(fit_sh["L"][0, 1], fit_sh["stderr"][0, 1])
    eta_s = shear_viscosity(S_sh, g_meas)
    S, fit = boundary_method_run("extension", 1.0, 10000, l_0=3.0, seed=3)
    e_meas = MeanWithError(fit["L"][0, 0], fit["stderr"][0, 0])
    eta_E = planar_extensional_viscosity(S, e_meas)
    eta_P = planar_extensional_viscosity(S, 1.0, method="principal")
    tr = trouton_ratio(eta_E, eta_s)
    RESULTS["bc_trouton"] = tr
    print(f"\nBC planar extension: eta_E = {eta_E}, principal (imposed) {eta_P}")
    print(f"measured L = {fit['L'].tolist()}; Trouton vs measured eta_s = {tr}")
    check_close("BC planar Trouton ratio", tr, 4.0, max_tol=0.12 * 4.0)


@pytest.mark.validation
@pytest.mark.slow
def test_boundary_method_uniaxial_extension_trouton_3d():
    """3D uniaxial extension through the boundary conditions: Trouton ratio 3.

    eta_U = [s_xx - (s_yy + s_zz)/2] / eps_measured (core fit), against the 3D
    fluid's own shear viscosity from Lees-Edwards (3.2^3, 4096 particles).
    Core 4h, shell 2h, buffer h (8^3 box, 64 000 particles), eps_dot = 2
    (Ma 0.1), velocity reset every step (N_u = 1), stress every 5 steps from
    step 800: ~85 min on one core of the shared machine, plus ~15 min of LE.
    Measured: 2.900 +- 0.051 (2.918 +- 0.042 against LE 4.8^3): within 7 % of
    3 at 1 sigma, 3 itself 2 sigma away (docs/validation.md).
    """
    from vrheo.measure.rheology import uniaxial_extensional_viscosity

    eta_s, parts, _ = lees_edwards_viscosity(2.0, 3.2, 8000, period=5, dim=3)
    S, fit = boundary_method_run(
        "uniaxial",
        2.0,
        4000,
        l=3.2,
        l_bc=1.6,
        l_0=0.8,
        seed=7,
        dim=3,
        start=800,
        n_u=1,
        period=5,
    )
    e_meas = MeanWithError(fit["L"][0, 0], fit["stderr"][0, 0])
    eta_U = uniaxial_extensional_viscosity(S, e_meas)
    tr = trouton_ratio(eta_U, eta_s)
    tr_in = uniaxial_extensional_viscosity(S, 2.0).scaled(1 / ETA)
    RESULTS["bc_trouton_3d"] = tr
    print(f"\n3D LE gamma_dot = 2: eta_s/eta = {eta_s.scaled(1 / ETA)}")
    print(f"3D uniaxial: measured L diag = {np.diag(fit['L']).tolist()}")
    print(f"  +- {np.diag(fit['stderr']).tolist()}; eta_U = {eta_U}")
    print(f"  Trouton vs measured eta_s = {tr}; eta_U(imposed)/eta = {tr_in}")
    # the target 7 % on the central value, and at one standard error
    assert abs(tr.mean - 3.0) < 0.21
    assert abs(tr.mean - 3.0) + tr.sem < 0.21
    assert tr.sem < 0.07
