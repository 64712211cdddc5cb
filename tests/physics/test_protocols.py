"""Validation of the time-dependent protocols and of Green-Kubo (docs/theory.md
section 12) for the Newtonian paper fluid (rho0 = 1, dx = 0.2, h = 0.8,
eta = 3, c = 80, kT = 1).

The reference viscosity is the fluid's own, ``FLUID_ETA_OVER_INPUT`` = 1.041
+- 0.010 times the input (boundary-free shear waves; the Lees-Edwards value
agrees, ``test_rheometry``). Every check is at 3 combined standard errors
(``checks``); where the documented target needs more statistics than CI
affords, the CI test checks it at a stated lower precision and a ``slow``
test checks the target. Numbers and commands: docs/validation.md,
"Time-dependent protocols".

CI set: ``pytest -m "validation and not slow" tests/physics/test_protocols.py -s``;
long ones: ``pytest -m slow tests/physics/test_protocols.py -s``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from vrheo.experiment import Experiment
from vrheo.io.config import validate_experiment
from vrheo.measure.statistics import MeanWithError

from .checks import FLUID_ETA_OVER_INPUT, check_close, check_within, t_sigma
from .checks import seed as run_seed

ETA = 3.0
FLUID = {"rho0": 1.0, "c": 80.0, "eta": ETA, "kT": 1.0}
BC_GEOMETRY = {"dim": 2, "l": 4.8, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2}
LE_GEOMETRY = {"dim": 2, "l": 6.4, "dx": 0.2}


def run(sections: dict, steps: int | None = None) -> Experiment:
    """Build and run one experiment of the paper fluid (results warnings off)."""
    d = {"fluid": FLUID, **sections}
    if steps is not None:
        d["run"] = {**d.get("run", {}), "steps": steps}
    exp = Experiment(validate_experiment(d))
    exp.run_to()
    return exp


def results(exp: Experiment) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return exp.results(include_performance=False)


def mwe(entry: dict) -> MeanWithError:
    return MeanWithError(entry["value"], entry["error"], n=entry.get("n_samples", 0))


def over_replicas(values: np.ndarray) -> MeanWithError:
    """Mean and standard error over independent replicas."""
    v = np.asarray(values, dtype=np.float64)
    n = v.size
    return MeanWithError(float(v.mean()), float(v.std(ddof=1) / math.sqrt(n)),
                         n=n, n_eff=float(n))  # fmt: skip


# -- start-up -----------------------------------------------------------------
def startup_replicas(seeds, steps: int, sample_every: int):
    """sigma_xy(t) of boundary-driven start-ups from rest, (replicas, samples)."""
    rows, t = [], None
    for s in seeds:
        exp = run(
            {
                "geometry": BC_GEOMETRY,
                "flow": {"preset": "simple_shear", "gamma_dot": 1.0, "N_u": 10},
                "protocol": {"kind": "startup"},
                "run": {"seed": s},
                "measurement": {
                    "equilibration": steps // 2,
                    "sample_every": sample_every,
                    "bins": 1,
                },
            },
            steps=steps,
        )
        ser = exp.recorder.series()
        rows.append(ser["sigma_xy"])
        t = ser["time"]
    return t, np.array(rows)


def window_ratio(t, S, lo, hi, plateau):
    """``<sigma>_window / <sigma>_plateau`` with a leave-one-replica-out
    jackknife error (the two means share the replicas)."""
    w = S[:, (t > lo) & (t <= hi)].mean(axis=1)
    p = S[:, (t > plateau[0]) & (t <= plateau[1])].mean(axis=1)
    n = w.size
    full = w.mean() / p.mean()
    jk = np.array([np.delete(w, k).mean() / np.delete(p, k).mean() for k in range(n)])
    sem = math.sqrt((n - 1) / n * np.sum((jk - jk.mean()) ** 2))
    return MeanWithError(float(full), float(sem), n=n, n_eff=float(n))


@pytest.mark.validation
def test_newtonian_startup_is_a_step_ci():
    """Boundary-driven start-up, 12 replicas of 1000 steps (t = 0.78), core
    4.8: the core starts at rest (t <= 0.01: below half the plateau) and eta+
    has reached its plateau by t = 0.05 (the window 0.05-0.3 against the
    plateau 0.3-0.78). CI precision 30 %, a timing check of the imposition:
    the start-up's acoustic transient makes the early stress noisy (per
    replica ~0.15 of the plateau over 0.3 time units), so the documented 5 %
    takes the 80 replicas of the slow test. The plateau against the fluid's
    eta is the steady CI test ``test_boundary_method_simple_shear``."""
    t, S = startup_replicas([run_seed(300 + k) for k in range(12)], 1000, 5)
    n = S.shape[0]
    k = t_sigma(n - 1) / 3.0  # replicas: Student-t 3-sigma quantile
    plateau = (0.3, float(t[-1]))
    rise = window_ratio(t, S, 0.0, 0.01, plateau)
    print(f"\nbefore the first imposition settles (t <= 0.01): {rise}")
    assert rise.mean < 0.5, "the core did not start from rest"
    r = window_ratio(t, S, 0.05, 0.3, plateau)
    check_close("eta+(0.05-0.3)/plateau", r, 1.0, max_tol=0.30, n_sigma=3.0 * k)


@pytest.mark.validation
@pytest.mark.slow
def test_newtonian_startup_is_a_step():
    """80 replicas of 1600 steps (t = 1.24), sampled every 2 steps: eta+ over
    0.03-0.62 against the plateau 0.62-1.24 within 5 %; the plateau against
    the fluid's eta within 5 % (at this length the documented 3 % is not
    resolvable at 3 sigma against the reference's own 1 % error; 16 longer
    replicas against 8 Lees-Edwards seeds resolve it:
    docs/records/newtonian_references/, docs/validation.md "Start-up of
    shear"). Finer windows are printed, not asserted."""
    seeds = [run_seed(k) for k in range(40)] + [run_seed(1000 + k) for k in range(40)]
    t, S = startup_replicas(seeds, 1600, 2)
    n = S.shape[0]
    k = t_sigma(n - 1) / 3.0
    plateau = (0.62, float(t[-1]))
    p = over_replicas(S[:, t > plateau[0]].mean(axis=1)).scaled(1 / ETA)
    check_close("start-up plateau eta/eta_in", p, FLUID_ETA_OVER_INPUT,
                max_tol=0.05 * 1.041, n_sigma=3.0 * k)  # fmt: skip
    for lo, hi in [(0.0, 0.01), (0.01, 0.02), (0.02, 0.03), (0.03, 0.1),
                   (0.1, 0.3), (0.3, 0.62)]:  # fmt: skip
        print(f"eta+({lo}-{hi})/plateau = {window_ratio(t, S, lo, hi, plateau)}")
    r = window_ratio(t, S, 0.03, 0.62, plateau)
    check_close("eta+(0.03-0.62)/plateau", r, 1.0, max_tol=0.05, n_sigma=3.0 * k)


# -- oscillatory shear ----------------------------------------------------------
def saos_le(omega: float, cycles: float, seed: int, gamma_dot: float = 2.5):
    return results(
        run(
            {
                "geometry": LE_GEOMETRY,
                "flow": {
                    "preset": "simple_shear",
                    "method": "lees_edwards",
                    "gamma_dot": gamma_dot,
                },
                "protocol": {
                    "kind": "oscillatory",
                    "omega": omega,
                    "cycles": cycles,
                    "drive": "homogeneous",
                },
                "run": {"seed": seed},
                "measurement": {"equilibration": 200, "sample_every": 5},
            }
        )
    )


def check_saos(
    res: dict, max_tol: float, harmonic_target: float, elastic_target: float = 0.05
) -> None:
    g = mwe(res["G_double_prime_over_eta_omega"])
    print(f"\nG''/(eta_in omega) = {g}; G'/G'' = {res['G_prime_over_G_double_prime']}")
    check_close("G''/(eta_in omega)", g, FLUID_ETA_OVER_INPUT, max_tol=max_tol)
    check_within("G'/G'' (Newtonian 0)", mwe(res["G_prime_over_G_double_prime"]),
                 0.0, target=elastic_target)  # fmt: skip
    check_within("I3/I1 (Newtonian 0)", mwe(res["I3_over_I1"]), 0.0,
                 target=harmonic_target)  # fmt: skip


@pytest.mark.validation
def test_newtonian_saos_homogeneous_drive_ci():
    """Lees-Edwards SAOS at omega = 20 (penetration depth 0.09 box lengths:
    far outside the boundary-driven window) with the homogeneous drive,
    gamma_0 = 0.125, 24 cycles: G''/(eta omega) = the fluid's eta within 5 %;
    at CI precision |G'| < 0.10 G'' and I3/I1 below 5 % (targets 0.05 and
    1 %: the slow test; the measured G'/G'' is 0.028 +- 0.003, so 0.05 with 3
    errors added needs ~50 cycles)."""
    res = saos_le(20.0, 24.0, run_seed(400))
    check_saos(res, max_tol=0.05, harmonic_target=0.05, elastic_target=0.10)


@pytest.mark.validation
def test_newtonian_saos_boundary_drive_ci():
    """Boundary-condition SAOS at omega = 10 (penetration depth 0.77 = 0.16
    core edges: the core is not homogeneous), gamma_0 = 0.2, 12 cycles after
    the first: the core average of a Newtonian stress is eta gamma_dot(t)
    whatever the flow inside (docs/theory.md section 12), so G''/(eta omega)
    = the fluid's eta; CI precision 10 %."""
    res = results(
        run(
            {
                "geometry": BC_GEOMETRY,
                "flow": {"preset": "simple_shear", "gamma_dot": 2.0, "N_u": 10},
                "protocol": {"kind": "oscillatory", "omega": 10.0, "cycles": 13.0},
                "run": {"seed": run_seed(410)},
                "measurement": {"equilibration": 200, "sample_every": 5},
            }
        )
    )
    g = mwe(res["G_double_prime_over_eta_omega"])
    print(f"\nBC SAOS omega = 10: G''/(eta_in omega) = {g}")
    k = t_sigma(int(res["G_double_prime"]["n_samples"]) - 1) / 3.0
    check_close("BC G''/(eta_in omega)", g, FLUID_ETA_OVER_INPUT, max_tol=0.10,
                n_sigma=3.0 * k)  # fmt: skip


@pytest.mark.validation
@pytest.mark.slow
def test_newtonian_saos_harmonics_below_one_percent():
    """Lees-Edwards SAOS at omega = 20 with the homogeneous drive, one run of
    1024 cycles (320 time units, ~20 min on one core): I3/I1 < 1 % with 3
    jackknife errors added (the ratio of the cycle-mean coefficients; its
    noise floor falls as 1/sqrt(T) whatever omega), G''/(eta omega) within 5 %
    of the fluid's eta, abs(G') < 0.05 G''. 256 cycles gave an error of
    0.0027 on I3/I1, so that 1 % held only where the estimate came out below
    0.002: 0.0009 on one trajectory, 0.0067 (a fail) on another."""
    res = saos_le(20.0, 1024.0, run_seed(420))
    check_saos(res, max_tol=0.05, harmonic_target=0.01)
    print(f"I5/I1 = {res['I5_over_I1']}")


# -- Green-Kubo -----------------------------------------------------------------
def green_kubo(dt: float, steps: int, seed: int, blocks: int = 8) -> dict:
    return results(
        run(
            {
                "geometry": LE_GEOMETRY,
                "run": {"dt": dt, "seed": seed},
                "measurement": {
                    "equilibration": 1000,
                    "sample_every": 100,
                    "green_kubo": True,
                    "green_kubo_blocks": blocks,
                    "green_kubo_max_lag": 0.05,
                },
            },
            steps=steps,
        )
    )


def running_integral_at(
    res: dict, t: float, blocks: int = 64, curve: str = "eta_running"
) -> MeanWithError:
    """A Green-Kubo running integral / eta_in at the first lag >= t: the
    causal estimate, or ``curve`` ``"eta_running_dropped"`` the part it
    leaves out."""
    c = res["protocol"]["curves"]["green_kubo_G"]
    k = int(np.searchsorted(np.asarray(c["time"]), t))
    return MeanWithError(c[curve][k] / ETA, c[f"{curve}_error"][k] / ETA,
                         n=blocks, n_eff=float(blocks))  # fmt: skip


@pytest.mark.validation
def test_green_kubo_viscosity_ci():
    """Green-Kubo at equilibrium, 1024 particles, dt = 5e-4, 80 000 steps in
    32 blocks, integral to t = 0.05 (where it has reached its plateau), by
    the causal estimator (docs/theory.md section 12): eta_0 = the fluid's
    eta; CI precision 10 % (the slow test checks the 5 %). The part the
    estimator leaves out, <R(t) P(0)> integrated to t = 0.001 (lags of 1-2
    steps, where its error is small: a random stress recorded one step out
    of place would put the whole spike there) and to 0.05, is zero within
    3 Student-t errors (precision 3 % and 25 % of eta)."""
    res = green_kubo(5e-4, 81000, run_seed(500), blocks=32)
    r = mwe(res["eta_0_green_kubo_over_eta"])
    drop = mwe(res["green_kubo_dropped_over_eta"])
    short = running_integral_at(res, 0.001, 32, "eta_running_dropped")
    plain = mwe(res["eta_0_green_kubo_plain_over_eta"])
    print(f"\nGreen-Kubo eta_0/eta_in = {r}; the part left out {drop} (to t = "
          f"0.001: {short}); the plain estimate {plain}")  # fmt: skip
    k = t_sigma(31)
    check_close("GK eta_0/eta_in", r, FLUID_ETA_OVER_INPUT, max_tol=0.10, n_sigma=k)
    check_close("GK part left out, to t = 0.001", short, 0.0, 0.03, k)
    check_close("GK part left out, to t = 0.05", drop, 0.0, 0.25, k)


@pytest.mark.validation
@pytest.mark.slow
def test_green_kubo_viscosity_independent_of_dt():
    """dt = 5e-4 and 2.5e-4, 120 time units each, 64 blocks, the causal
    estimator: the instantaneous part (the running integral at t = 0.001,
    2 and 4 steps: the one-step spike of the dissipative and random
    stresses) agrees between the two time steps within 3 %; eta_0 (integral
    to 0.05) is the fluid's eta within 5 % at both; the part the estimator
    leaves out is zero within 3 Student-t errors at both, to t = 0.001
    (precision 2 % of eta) and to 0.05 (12 %: that part carries the plain
    estimate's noise)."""
    key = "eta_0_green_kubo_over_eta"
    ra = green_kubo(5e-4, 241000, run_seed(510), blocks=64)
    rb = green_kubo(2.5e-4, 481000, run_seed(520), blocks=64)
    a, b = mwe(ra[key]), mwe(rb[key])
    ia, ib = running_integral_at(ra, 0.001), running_integral_at(rb, 0.001)
    da = mwe(ra["green_kubo_dropped_over_eta"])
    db = mwe(rb["green_kubo_dropped_over_eta"])
    sa = running_integral_at(ra, 0.001, curve="eta_running_dropped")
    sb = running_integral_at(rb, 0.001, curve="eta_running_dropped")
    print(f"\nGK eta_0/eta_in: dt 5e-4 {a}; dt 2.5e-4 {b}")
    print(f"instantaneous part (t = 0.001): dt 5e-4 {ia}; dt 2.5e-4 {ib}")
    print(f"part left out: dt 5e-4 {da}; dt 2.5e-4 {db}; to t = 0.001: {sa}, {sb}")
    pk = "eta_0_green_kubo_plain_over_eta"
    print(f"plain estimate: dt 5e-4 {mwe(ra[pk])}; dt 2.5e-4 {mwe(rb[pk])}")
    k = t_sigma(63)
    check_close("GK instantaneous part, dt 5e-4 - 2.5e-4", ia, ib, 0.03, k)
    check_close("GK eta_0/eta_in dt=5e-4", a, FLUID_ETA_OVER_INPUT, 0.05, k)
    check_close("GK eta_0/eta_in dt=2.5e-4", b, FLUID_ETA_OVER_INPUT, 0.05, k)
    check_close("GK part left out to 0.001, dt=5e-4", sa, 0.0, 0.02, k)
    check_close("GK part left out to 0.001, dt=2.5e-4", sb, 0.0, 0.02, k)
    check_close("GK part left out, dt=5e-4", da, 0.0, 0.12, k)
    check_close("GK part left out, dt=2.5e-4", db, 0.0, 0.12, k)


# -- creep ----------------------------------------------------------------------
def creep(steps: int, equilibration: int, seed: int) -> dict:
    return results(
        run(
            {
                "geometry": BC_GEOMETRY,
                "flow": {"preset": "simple_shear", "gamma_dot": 1.5, "N_u": 10},
                "protocol": {"kind": "creep", "stress": 3.123, "response_time": 0.2},
                "run": {"seed": seed},
                "measurement": {"equilibration": equilibration, "sample_every": 5},
            },
            steps=steps,
        )
    )


#: the rate the flat flow curve gives for sigma_0 = 3.123: sigma_0/(1.041 eta)
CREEP_RATE = MeanWithError(3.123 / (ETA * 1.041), 3.123 / (ETA * 1.041) * 0.010 / 1.041)


@pytest.mark.validation
def test_newtonian_creep_rate_ci():
    """Creep at sigma_0 = 3.123 from a first guess 50 % too fast: after 5
    controller times the rate is sigma_0/eta_fluid = 1.0; 8000 steps, CI
    precision 15 % (target 3 %: slow). The rate's own error bar scatters
    from run to run and hardly shrinks with the run length (0.024, 0.034 and
    0.046 at 8000 steps on three trajectories of one seed, 0.036 at 12 000;
    0.023-0.038 over the slow test's four 12 000-step replicas), so the CI
    precision allows 0.05."""
    res = creep(8000, 1300, run_seed(600))
    r = mwe(res["creep_rate"])
    print(f"\ncreep rate = {r} (flat flow curve: {CREEP_RATE})")
    check_close("creep rate", r, CREEP_RATE, max_tol=0.15)


@pytest.mark.validation
@pytest.mark.slow
def test_newtonian_creep_rate():
    """4 replicas of 12 000 steps: the settled rate against sigma_0/eta_fluid,
    each replica's own error pooled (~50 controller times per replica). At
    this length 3 sigma does not resolve 3 % (the reference's own 1 % and
    the runs' 1.5 %), so the test checks 6 %; the 3 % is resolved by 16
    longer replicas against the flow curve of the same box
    (docs/records/newtonian_references/, docs/validation.md "Creep")."""
    rs = [mwe(creep(12000, 1300, run_seed(610 + k))["creep_rate"]) for k in range(4)]
    r = MeanWithError(
        float(np.mean([x.mean for x in rs])),
        float(np.sqrt(np.sum([x.sem**2 for x in rs])) / len(rs)),
    )
    spread = over_replicas([x.mean for x in rs])
    pairs = [(x.mean, x.sem) for x in rs]
    print(f"\ncreep rates {pairs}: {r}; replica sem {spread.sem:.3g}")
    check_close("creep rate", r, CREEP_RATE, max_tol=0.06)


# -- melt start-up --------------------------------------------------------------
MELT = {**FLUID, "chains": {"N": 4, "phi_p": 1.0, "lambda_max": 2.4}}


def melt_startup_replicas(seeds, gamma_dot: float, steps: int, t_start: float = 2.0):
    """Lees-Edwards start-ups of the N = 4, lambda_max = 3 h melt (4 x 4 box,
    dt = 5e-4) with the homogeneous drive, after a rest of ``t_start`` for
    the lattice-walk chains to relax: sigma_xy(t), (replicas, samples)."""
    rows, t = [], None
    for s in seeds:
        exp = Experiment(
            validate_experiment(
                {
                    "fluid": MELT,
                    "geometry": {"dim": 2, "l": 4.0, "dx": 0.2},
                    "flow": {
                        "preset": "simple_shear",
                        "gamma_dot": gamma_dot,
                        "method": "lees_edwards",
                    },
                    "protocol": {
                        "kind": "startup",
                        "drive": "homogeneous",
                        "t_start": t_start,
                    },
                    "run": {"steps": steps, "dt": 5e-4, "seed": s},
                    "measurement": {
                        "equilibration": steps - 2000,
                        "sample_every": 5,
                        "bins": 1,
                    },
                }
            )
        )
        exp.run_to()
        ser = exp.recorder.series()
        rows.append(ser["sigma_xy"])
        t = ser["time"]
    return t, np.array(rows)


@pytest.mark.validation
@pytest.mark.slow
def test_melt_startup_overshoot():
    """N = 4 melt, gamma_dot = 5 (Wi > 2), 64 replicas to strain 15: eta+
    over strain 3-6 (the peak) exceeds eta+ over strain 10-15 (the steady
    state) by more than 3 replica standard errors of the paired difference
    (32 replicas resolve 2.5-4.6 sigma: docs/validation.md; ~13 min on one
    core)."""
    gd = 5.0
    t, S = melt_startup_replicas([run_seed(200 + k) for k in range(64)], gd, 10000)
    strain = (t - 2.0) * gd
    peak = S[:, (strain > 3) & (strain <= 6)].mean(axis=1) / gd
    late = S[:, strain > 10].mean(axis=1) / gd
    d = over_replicas(peak - late)
    print(f"\nmelt start-up: peak {over_replicas(peak)}, steady {over_replicas(late)}")
    from .checks import check_greater

    check_greater("melt overshoot eta+(3-6) - eta+(10-15)", d, 0.0,
                  n_sigma=t_sigma(63))  # fmt: skip


@pytest.mark.validation
@pytest.mark.slow
def test_melt_extensional_startup_rises_above_four_eta_0():
    """Boundary-condition planar-extension start-up of the N = 4 melt
    (lambda_max = 1.5 h, the extensional flow-curve melt), eps_dot = 2, 8 h
    core measured in its central 4 h, a rest of 2 time units, replicas to
    Hencky strain 4: eta_E+ at Hencky strain 2-4 exceeds 4 eta_0 = 25.20 +-
    0.18 (eta_0 = 6.300 +- 0.046, Lees-Edwards at gamma_dot = 0.5, Wi = 0.33,
    4 x 4 box, 1.6e6 steps; the former reference, 6.01 +- 0.20 at
    gamma_dot = 0.1, agrees within 1.4 sigma and was too imprecise to resolve
    the hardening at 3 sigma) by more than 3 standard errors (Student-t):
    strain hardening. 9 replicas
    (~15 min on one core; 4 resolved 2.3 sigma only, docs/validation.md):
    replica errors, since a replica's own error bar is ~3x too small over 1.5
    relaxation times of chain stress."""
    rows, t = [], None
    for s in [run_seed(1 + k) for k in range(9)]:
        exp = Experiment(
            validate_experiment(
                {
                    "fluid": {**FLUID, "chains": {"N": 4, "phi_p": 1.0}},
                    "geometry": {
                        "dim": 2,
                        "l": 6.4,
                        "l_bc": 1.6,
                        "l_0": 3.0,
                        "dx": 0.2,
                    },
                    # the bead reset its recorded numbers were measured with
                    # (docs/validation.md, "The slow tier": start-ups at this
                    # rate reach the density bound with either reset)
                    "flow": {
                        "preset": "planar_extension",
                        "epsilon_dot": 2.0,
                        "N_u": 10,
                        "chain_imposition": "beads",
                    },
                    "protocol": {"kind": "startup", "t_start": 2.0},
                    "run": {"steps": 8000, "dt": 5e-4, "seed": s},
                    "measurement": {
                        "equilibration": 6000,
                        "sample_every": 5,
                        "bins": 1,
                        "core_margin": 1.6,
                    },
                }
            )
        )
        exp.run_to()
        ser = exp.recorder.series()
        rows.append(ser["sigma_xx"] - ser["sigma_yy"])
        t = ser["time"]
    N = np.array(rows)
    hencky = (t - 2.0) * 2.0
    late = over_replicas(N[:, hencky > 2.0].mean(axis=1) / 2.0)
    early = over_replicas(N[:, (hencky > 0.05) & (hencky <= 0.5)].mean(axis=1) / 2.0)
    print(f"\nmelt eta_E+: Hencky 0.05-0.5 {early}; Hencky 2-4 {late}")
    from .checks import check_greater

    four_eta_0 = MeanWithError(4 * 6.300, 4 * 0.046)
    check_greater("melt eta_E+(Hencky 2-4) - 4 eta_0", late, four_eta_0,
                  n_sigma=t_sigma(8))  # fmt: skip
