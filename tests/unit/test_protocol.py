"""Time-dependent protocols: amplitudes, clocked fields, the homogeneous drive,
Lees-Edwards with a time-dependent rate, the config checks, the analysis
(oscillatory fits, binned curves, the multiple-tau correlator) and a short run
of every protocol through the experiment layer."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from vrheo.experiment import Experiment
from vrheo.flow import protocol as pr
from vrheo.flow.fields import LinearFlow
from vrheo.io.config import validate_experiment
from vrheo.io.problems import ConfigProblems
from vrheo.measure import viscoelastic as ve
from vrheo.measure.green_kubo import (
    MultipleTauCorrelator,
    complex_modulus,
    levels_for,
    shear_channels,
    viscosity_integral,
)

AMPLITUDES = {
    "steady": pr.Amplitude(),
    "startup": pr.StartUp(),
    "cessation": pr.Cessation(0.3),
    "step": pr.StepPulse(2.5, 0.2),
    "oscillatory": pr.Oscillation(7.0, 0.5),
    "startup_after_rest": pr.StartUp(0.3),
    "step_after_rest": pr.StepPulse(2.5, 0.2, 0.4),
}


@pytest.mark.parametrize("kind", sorted(AMPLITUDES))
def test_amplitude_integral_is_the_integral_of_the_amplitude(kind):
    a = AMPLITUDES[kind]
    t = np.linspace(0.0, 1.0, 200001)
    vals = np.array([a(x) for x in t])
    num = np.concatenate([[0.0], np.cumsum(0.5 * (vals[1:] + vals[:-1]) * np.diff(t))])
    for k in (5000, 60000, 200000):
        assert a.integral(t[k]) == pytest.approx(num[k], abs=2e-4)
    assert abs(vals).max() <= a.maximum + 1e-12


def test_amplitudes_at_their_switching_times():
    assert pr.StartUp()(0.0) == 0.0 and pr.StartUp()(1e-9) == 1.0
    c = pr.Cessation(0.5)
    assert c(0.5) == 1.0 and c(0.5 + 1e-6) == 0.0 and c.initial == 1.0
    s = pr.StepPulse(3.0, 0.1)
    assert s(0.0) == 0.0 and s(0.1) == 3.0 and s(0.1 + 1e-6) == 0.0
    assert s.integral(5.0) == pytest.approx(0.3)
    o = pr.Oscillation(2.0, 0.5)
    assert o(0.0) == 0.5 and o.integral(math.pi / 4) == pytest.approx(0.25)


def test_clocked_field_follows_the_clock():
    base = LinearFlow(np.array([[0.0, 2.0], [0.0, 0.0]]), dim=2)
    f = pr.ClockedField(base, pr.Oscillation(math.pi, 1.0))
    x = np.array([[0.0, 1.0, 0.0]])
    assert f(x)[0, 0] == pytest.approx(2.0)  # unbound: t = 0
    now = [1.0]
    f.bind(lambda: now[0])
    assert f(x)[0, 0] == pytest.approx(-2.0)
    now[0] = 0.5
    assert f(x)[0, 0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(f.gradient, 0.0, atol=1e-12)


class _Sim:
    def __init__(self, n=5):
        from vrheo.geometry.box import Box
        from vrheo.state import State

        rng = np.random.default_rng(1)
        pos = rng.uniform(0, 4, size=(n, 2))
        self.state = State(Box((4.0, 4.0)), pos, np.zeros((n, 2)), mass=1.0)
        self.L = np.array([4.0, 4.0, 1.0])
        self.dt = 0.01


def test_homogeneous_drive_adds_the_change_of_the_target():
    sim = _Sim()
    base = LinearFlow(np.array([[0.0, 1.0], [0.0, 0.0]]), dim=2)
    amp = pr.Oscillation(3.0, 1.0)
    drive = pr.HomogeneousDrive(base, amp)
    st = sim.state
    for t in (0.1, 0.25, 0.4):
        st.time = t
        drive(sim)
    # the velocities carry (a(t + dt) - a(0)) v_0(x): the next step's target
    # less the initial one
    expected = (amp(0.4 + sim.dt) - amp(0.0)) * base(st.pos)
    np.testing.assert_allclose(st.vel, expected, atol=1e-12)
    # a non-linear field on the rows of a box only: the same rule
    st.vel[:] = 0.0
    wavy = pr.HomogeneousDrive(
        lambda x: np.stack([np.sin(x[:, 1]), 0 * x[:, 0], 0 * x[:, 0]], axis=1),
        amp,
        (np.zeros(3), np.array([4.0, 2.0, 1.0])),
    )
    wavy.last = amp(0.25)
    st.time = 0.4
    wavy(sim)
    low = st.pos[:, 1] < 2.0
    np.testing.assert_allclose(
        st.vel[low, 0],
        (amp(0.4 + sim.dt) - amp(0.25)) * np.sin(st.pos[low, 1]),
        atol=1e-12,
    )
    assert np.all(st.vel[~low] == 0.0)


def _le_sim(amplitude, gamma_dot=1.0):
    from vrheo.geometry.box import Box
    from vrheo.geometry.lattice import lattice_positions
    from vrheo.physics.fluid import SDPDFluid
    from vrheo.simulation.lees_edwards import LeesEdwardsSimulation
    from vrheo.state import State

    fluid = SDPDFluid(dim=2, h=0.8, rho0=1.0, c=20.0, eta=3.0, kT=1.0)
    box = Box((3.2, 3.2))
    pos = lattice_positions(box, 0.2)
    st = State(box, pos, np.zeros((pos.shape[0], 2)), mass=0.04)
    return LeesEdwardsSimulation(
        st, fluid, gamma_dot, amplitude=amplitude, dt=1e-3, seed=3
    )


def test_lees_edwards_offset_integrates_a_step_pulse_exactly():
    sim = _le_sim(pr.StepPulse(5.0, 0.02))  # strain 0.1 in 20 steps
    sim.run(60)
    assert sim.le_offset == pytest.approx(0.1 * 3.2, rel=1e-12)
    assert sim.le_dv == 0.0


def test_lees_edwards_offset_follows_an_oscillation():
    sim = _le_sim(pr.Oscillation(10.0, 1.0), gamma_dot=2.0)
    sim.run(100)  # t = 0.1, strain 0.2 sin(1)
    t = sim.state.time
    off = 2.0 * 3.2 * math.sin(10.0 * t) / 10.0
    assert sim.le_offset == pytest.approx(off, rel=1e-5)
    assert sim.le_dv == pytest.approx(2.0 * 3.2 * math.cos(10.0 * t))


# -- config --------------------------------------------------------------------
BASE = {
    "geometry": {"dim": 2, "l": 3.2, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
    "flow": {"preset": "simple_shear", "gamma_dot": 1.0},
    "run": {"steps": 100},
}
BAD = {
    "key_of_another_kind": ({"kind": "startup", "omega": 1.0}, {}, "protocol.omega"),
    "step_without_pulse": ({"kind": "step", "strain": 0.1}, {}, "protocol.pulse"),
    "step_without_strain": ({"kind": "step", "pulse": 0.1}, {}, "protocol.strain"),
    "oscillatory_without_omega": ({"kind": "oscillatory"}, {}, "protocol.omega"),
    "cycles_and_steps": (
        {"kind": "oscillatory", "omega": 1.0, "cycles": 3.0}, {}, "protocol.cycles"
    ),
    "creep_in_extension": (
        {"kind": "creep", "stress": 1.0},
        {"flow": {"preset": "planar_extension", "epsilon_dot": 1.0}},
        "flow.preset",
    ),
    "creep_without_stress": ({"kind": "creep"}, {}, "protocol.stress"),
    "creep_opposite_sign": (
        {"kind": "creep", "stress": -1.0}, {}, "flow.gamma_dot"
    ),
    "nothing_to_modulate": (
        {"kind": "startup"}, {"flow": {"preset": "none"}}, "protocol.kind"
    ),
    "negative_omega": ({"kind": "oscillatory", "omega": -1.0}, {}, "protocol.omega"),
    "unknown_kind": ({"kind": "sinusoidal"}, {}, "protocol.kind"),
    "step_strain_of_a_mixed_flow": (
        {"kind": "step", "strain": 0.1, "pulse": 0.1},
        {"flow": {"preset": "mixed", "L": [[0.0, 1.0], [0.5, 0.0]]}},
        "protocol.kind",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_protocols_are_refused_naming_the_key(case):
    proto, extra, key = BAD[case]
    d = {**BASE, **extra, "protocol": proto}
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(d)
    assert key in str(exc.value)


def test_cycles_set_the_run_length_and_the_amplitude_the_speed():
    d = {**BASE, "run": {"dt": 1e-3}}
    d["protocol"] = {"kind": "oscillatory", "omega": 2 * math.pi, "cycles": 3.0,
                     "strain_amplitude": 0.5}  # fmt: skip
    cfg = validate_experiment(d)
    from vrheo.io.derived import derive, protocol_numbers

    der = derive(cfg)
    assert der.n_steps == 3000
    steady = validate_experiment({**BASE, "run": {"dt": 1e-3, "steps": 10}})
    # rate amplitude gamma_0 omega = pi against the flow table's 1
    assert pytest.approx(math.pi * derive(steady).U) == der.U
    num = protocol_numbers(cfg, der.dt, der.n_steps)
    assert num["strain_amplitude"] == pytest.approx(0.5)
    assert num["cycles"] == pytest.approx(3.0)


# -- analysis -----------------------------------------------------------------
def test_oscillatory_fit_recovers_moduli_and_harmonics():
    rng = np.random.default_rng(4)
    omega, g0 = 3.0, 0.2
    t = np.arange(0, 8 * 2 * math.pi / omega, 0.002)
    Gp, Gpp = 1.5, 4.0
    y = g0 * (Gp * np.sin(omega * t) + Gpp * np.cos(omega * t))
    y += 0.03 * g0 * Gpp * np.sin(3 * omega * t) + rng.normal(0, 0.2, t.size)
    fit = ve.oscillatory_fit(t, y, omega, g0, skip_cycles=1)
    assert fit.n_cycles == 7
    for m, ref in ((fit.G_storage, Gp), (fit.G_loss, Gpp)):
        assert abs(m.mean - ref) < 4 * m.sem and m.sem < 0.05
    i3 = fit.harmonic_ratio[3]
    assert abs(i3.mean - 0.03) < 4 * i3.sem + 1e-3


def test_binned_curve_errors_cover_the_truth():
    rng = np.random.default_rng(7)
    x = np.linspace(0, 1, 20000)
    truth = 1.0 - np.exp(-5 * x)
    # correlated noise (AR(1), tau ~ 10 samples)
    e = rng.normal(size=x.size)
    noise = np.zeros_like(x)
    for i in range(1, x.size):
        noise[i] = 0.9 * noise[i - 1] + e[i]
    c = ve.binned_curve(x, truth + 0.1 * noise, 20)
    ref = np.interp(c.x, x, truth)
    z = (c.mean - ref) / c.error
    # the bin mean of a curved truth differs from its centre value by < 1e-3
    assert np.mean(np.abs(z) < 2.0) >= 0.8
    assert np.all(c.count > 0) and c.x.size == 20


def test_overshoot_of_a_flat_curve_is_below_threshold():
    rng = np.random.default_rng(2)
    x = np.linspace(0, 3, 4000)
    c = ve.binned_curve(x, 3.0 + rng.normal(0, 1.0, x.size), 30)
    from vrheo.measure.statistics import mean_with_error

    ov = ve.overshoot(c, mean_with_error(3.0 + rng.normal(0, 1.0, 4000)))
    assert ov["excess_sigma"] < ov["threshold_sigma"]
    assert 2.5 < ov["threshold_sigma"] < 4.0


def test_correlator_level_zero_equals_the_direct_autocorrelation():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(5000, 2))
    c = MultipleTauCorrelator(2, levels_for(300))
    for row in x:
        c.add(row)
    lags, C = c.result()
    for j in range(16):
        direct = np.mean(x[j:] * x[: x.shape[0] - j], axis=0)
        np.testing.assert_allclose(C[j], direct, rtol=1e-12)
    assert lags[-1] >= 300 and np.all(np.diff(lags) > 0)


def test_two_series_correlator_keeps_every_later_earlier_product():
    """With two series the correlator keeps ``w_u(t + lag) w_v(t)`` for every
    pair (u later, v earlier): level 0 equals the direct products, and the
    auto-correlation of series 0 is bitwise that of a one-series
    correlator fed series 0 alone (the same sums in the same order)."""
    rng = np.random.default_rng(4)
    x = rng.normal(size=(3000, 2, 3))
    c2 = MultipleTauCorrelator(3, levels_for(200), series=2)
    c1 = MultipleTauCorrelator(3, levels_for(200))
    for row in x:
        c2.add(row)
        c1.add(row[0])
    lags, C = c2.result()
    lags1, C1 = c1.result()
    assert C.shape == (lags.size, 2, 2, 3) and C1.shape == (lags.size, 3)
    np.testing.assert_array_equal(lags, lags1)
    assert np.array_equal(C[:, 0, 0], C1)
    n = x.shape[0]
    for j in range(16):
        for u in range(2):
            for v in range(2):
                direct = np.mean(x[j:, u] * x[: n - j, v], axis=0)
                np.testing.assert_allclose(C[j, u, v], direct, rtol=1e-12)
    assert not np.allclose(C[3, 0, 1], C[3, 1, 0])  # later/earlier kept apart


def test_correlator_refuses_a_checkpoint_of_another_shape():
    c = MultipleTauCorrelator(3, 4, series=2)
    old = MultipleTauCorrelator(3, 4).state_dict("gk/0")
    with pytest.raises(ValueError, match="gk/0/shift has shape"):
        c.load_state_dict(old, "gk/0")
    c.load_state_dict(c.state_dict("gk/0"), "gk/0")


@pytest.fixture(scope="module")
def tiny_green_kubo():
    """The Green-Kubo sampler of a 3.2 x 3.2 box after 60 production steps
    in two blocks (lags to 0.005)."""
    from vrheo.measure.green_kubo import GreenKuboSampler

    d = {
        "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
        "fluid": FLUID,
        "run": {"steps": 70, "dt": 5e-4},
        "measurement": {
            "equilibration": 10,
            "sample_every": 5,
            "green_kubo": True,
            "green_kubo_blocks": 2,
            "green_kubo_max_lag": 0.005,
        },
    }
    exp = Experiment(validate_experiment(d))
    exp.run_to()
    gk = exp.green_kubo
    assert isinstance(gk, GreenKuboSampler)
    return gk


def test_green_kubo_estimators_split_the_plain_autocorrelation(tiny_green_kubo):
    """``plain`` = ``causal`` + ``dropped`` at every lag (the causal estimate
    leaves out ``<R(t) P(0)>`` at t > 0 only), all three share G(0) but
    ``dropped``, which is zero there; an unknown estimator is refused."""
    gk = tiny_green_kubo
    t, causal = gk.modulus_blocks(1.0, 5e-4)
    _, plain = gk.modulus_blocks(1.0, 5e-4, estimator="plain")
    _, dropped = gk.modulus_blocks(1.0, 5e-4, estimator="dropped")
    assert causal.shape == plain.shape == dropped.shape == (2, t.size)
    scale = np.abs(plain).max()
    np.testing.assert_allclose(causal + dropped, plain, rtol=0, atol=1e-12 * scale)
    assert t[0] == 0.0 and np.all(dropped[:, 0] == 0.0)
    assert np.array_equal(causal[:, 0], plain[:, 0])
    assert np.abs(dropped[:, 1:]).max() > 1e-6 * scale  # not trivially zero
    with pytest.raises(ValueError, match="estimator = 'fast'"):
        gk.modulus_blocks(1.0, 5e-4, estimator="fast")


def test_shear_channels_sum_of_squares_and_trapezoid_weight():
    s = np.array([[1.0, 0.3, 0.2], [0.5, -2.0, 0.1], [0.2, 0.1, 4.0]])
    P = 0.5 * (s + s.T) - np.trace(s) / 3 * np.eye(3)
    assert np.sum(shear_channels(s, 3) ** 2) == pytest.approx(np.sum(P**2))
    # the lag-0 spike carries weight dt/2 in the running integral
    eta = viscosity_integral(np.array([0.0, 0.1, 0.2]), np.array([10.0, 0.0, 0.0]))
    assert eta[-1] == pytest.approx(0.5)


# -- the protocols through the experiment layer --------------------------------
FLUID = {"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0}
RUNS = {
    "startup": ({"kind": "startup"}, {}),
    "cessation": ({"kind": "cessation", "t_stop": 0.05}, {}),
    "step": ({"kind": "step", "strain": 0.05, "pulse": 0.02}, {}),
    "oscillatory": ({"kind": "oscillatory", "omega": 60.0, "cycles": 2.5}, {}),
    "creep": ({"kind": "creep", "stress": 3.0}, {}),
    "startup_planar_extension": (
        {"kind": "startup"},
        {"flow": {"preset": "planar_extension", "epsilon_dot": 1.0}},
    ),
    "oscillatory_nodal_velocities_homogeneous": (
        {"kind": "oscillatory", "omega": 60.0, "cycles": 2.5, "drive": "homogeneous"},
        {"flow": {"nodal_velocities": [[-1.0, 0.0], [1.0, 0.0], [-1.0, 0.0],
                                       [1.0, 0.0]]}},
    ),
    "oscillatory_le_homogeneous": (
        {"kind": "oscillatory", "omega": 60.0, "drive": "homogeneous"},
        {"flow": {"preset": "simple_shear", "gamma_dot": 1.0,
                  "method": "lees_edwards"},
         "geometry": {"dim": 2, "l": 3.2, "dx": 0.2}},
    ),
}  # fmt: skip
MAIN = {"startup": "eta_s", "cessation": None, "step": "eta_0_step",
        "oscillatory": "G_double_prime", "creep": "creep_rate",
        "oscillatory_le_homogeneous": "G_double_prime",
        "startup_planar_extension": "eta_E_plus_plateau",
        "oscillatory_nodal_velocities_homogeneous": "G_double_prime"}  # fmt: skip


@pytest.mark.parametrize("case", sorted(RUNS))
def test_protocol_runs_give_results_and_curves(case):
    proto, extra = RUNS[case]
    d = {**BASE, "fluid": FLUID, **extra, "protocol": proto}
    d["measurement"] = {"equilibration": 40, "sample_every": 5}
    if "cycles" not in proto:
        d["run"] = {"steps": 300}
    else:
        d["run"] = {}
    exp = Experiment(validate_experiment(d))
    exp.run_to()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = exp.results(False)
    s = exp.recorder.series()
    assert {"rate", "strain"} <= set(s)
    block = res["protocol"]
    assert block["numbers"]["kind"] == proto["kind"] and block["curves"]
    if MAIN[case] is not None:
        assert math.isfinite(res[MAIN[case]]["value"])
    if case == "startup":  # from rest: no mean flow in the first sample
        assert abs(s["sigma_xy"][0]) < abs(res["eta_s"]["value"])


def test_startup_begins_at_rest_and_steady_begins_at_the_target():
    d = {**BASE, "fluid": FLUID, "run": {"steps": 10}}
    steady = Experiment(validate_experiment(d))
    start = Experiment(validate_experiment({**d, "protocol": {"kind": "startup"}}))
    top = steady.sim.state.pos[:, 1] > 0.75 * steady.sim.L[1]
    vs = steady.sim.state.vel[top, 0].mean()
    v0 = start.sim.state.vel[top, 0].mean()
    assert vs > 1.0 and abs(v0) < 0.3


def test_steps_override_drops_the_cycles():
    from vrheo.io.config import override_steps

    d = {**BASE, "run": {}, "measurement": {"equilibration": 500}}
    d["protocol"] = {"kind": "oscillatory", "omega": 5.0, "cycles": 3.0}
    data = override_steps(validate_experiment(d).model_dump(), 40)
    cfg = validate_experiment(data)
    assert cfg.run.steps == 40 and cfg.protocol.cycles is None
    assert cfg.measurement.equilibration == 20


def test_protocol_runs_are_bitwise_identical_on_one_and_two_threads():
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 Numba threads")
    proto, extra = RUNS["oscillatory_le_homogeneous"]
    states = []
    for threads in (1, 2):
        d = {**BASE, "fluid": FLUID, **extra, "protocol": proto}
        d["run"] = {"steps": 120, "threads": threads}
        d["measurement"] = {
            "equilibration": 20,
            "sample_every": 5,
            "green_kubo": True,
            "green_kubo_blocks": 2,
        }
        exp = Experiment(validate_experiment(d))
        exp.run_to()
        states.append(exp.state_dict())
    assert states[0].keys() == states[1].keys()
    for k in states[0]:
        np.testing.assert_array_equal(states[0][k], states[1][k], err_msg=k)


def test_green_kubo_stress_of_a_melt_equals_the_stress_pass():
    """The Green-Kubo sampler's fused whole-box stress (the engine's virial
    plus the bonds' own kernel) is the stress of a separate IK pass over the
    box as one bin, bonds included, to round-off."""
    from vrheo.measure.green_kubo import GreenKuboSampler
    from vrheo.measure.stress import BinGrid, ik_stress_sums

    chains = {"N": 4, "phi_p": 1.0, "lambda_max": 2.4}
    d = {
        "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
        "fluid": {**FLUID, "chains": chains},
        "run": {"steps": 30, "dt": 5e-4},
        "measurement": {"equilibration": 10, "sample_every": 5, "green_kubo": True},
    }
    exp = Experiment(validate_experiment(d))
    exp.run_to(25)
    gk = exp.green_kubo
    assert isinstance(gk, GreenKuboSampler)
    sim = exp.sim
    assert sim.pair_virial_step == sim.state.step  # the fused path was taken
    grid = BinGrid(sim.L, sim.state.dim, None, 1)
    ref = -ik_stress_sums(sim, grid, None, exp.bonds.pair_forces, fused=False)[0]
    ref = ref.sum(axis=0) / grid.volume
    np.testing.assert_allclose(gk._sigma, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    assert np.abs(ref).max() > 1.0


def test_green_kubo_modulus_by_channel_sums_to_the_modulus(tiny_green_kubo):
    """``modulus_blocks(by_channel=True)`` splits each block's G(t) into the
    shear channels (2D: (sigma_xx - sigma_yy) / 2 twice, sqrt(2) sigma_xy);
    their sum is the block's G bitwise to round-off, the two diagonal
    channels are equal (they are one series with opposite signs), and
    the split at lag 0 is not trivial."""
    gk = tiny_green_kubo
    t, G = gk.modulus_blocks(1.0, 5e-4)
    t2, G_ch = gk.modulus_blocks(1.0, 5e-4, by_channel=True)
    assert G.shape == (2, t.size) and G_ch.shape == (2, t.size, 3)
    np.testing.assert_array_equal(t, t2)
    np.testing.assert_allclose(G_ch.sum(axis=2), G, rtol=1e-13)
    np.testing.assert_allclose(G_ch[..., 0], G_ch[..., 1], rtol=1e-12)
    assert not np.allclose(G_ch[:, 0, 0], G_ch[:, 0, 2], rtol=1e-3)


def test_a_melt_under_a_time_dependent_protocol_has_results():
    """Chains with a protocol that has no steady rate: the moduli and the
    chain statistics, and no steady bond-part viscosity (there is no rate to
    divide by)."""
    d = {
        "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
        "fluid": {**FLUID, "chains": {"N": 4, "phi_p": 1.0}},
        "flow": {"preset": "simple_shear", "method": "lees_edwards", "gamma_dot": 2.0},
        "protocol": {
            "kind": "oscillatory",
            "omega": 200.0,
            "cycles": 3.0,
            "drive": "homogeneous",
        },
        "run": {"dt": 5e-4},
        "measurement": {"equilibration": 10, "sample_every": 2},
    }
    exp = Experiment(validate_experiment(d))
    exp.run_to()
    res = exp.results(include_performance=False)
    assert math.isfinite(res["G_double_prime"]["value"])
    assert "eta_bonded" not in res and math.isfinite(res["chain_R2"]["value"])


def test_complex_modulus_of_a_maxwell_mode_on_the_multiple_tau_grid():
    """G(t) = g exp(-t/tau) sampled on the correlator's lag grid (spacing up
    to 0.5 at t ~ 8, longer than the period at omega = 30): G', G'' are the
    Maxwell mode's g (w tau)^2/(1 + (w tau)^2), g w tau/(1 + (w tau)^2)
    within 2 % or 0.3 % of g up to omega = 30 (a trapezoidal rule on
    G sin(omega t) is off by 14-1000 % there); as omega -> 0, G''/omega is
    int G dt."""
    lags = sorted({*range(16), *(j * 2**k for k in range(1, 20) for j in range(8, 16))})
    t = np.array(lags) * 5e-4
    t = t[t <= 8.0]
    g, tau = 6.25, 1.17
    G = g * np.exp(-t / tau)
    w = np.array([0.3, 1.0, 3.0, 10.0, 30.0])
    Gp, Gpp = complex_modulus(t, G[None, :], w, 8.0)
    x = w * tau
    atol = 0.003 * g  # (G'' at omega = 30 is 3 % of G')
    np.testing.assert_allclose(Gp[0], g * x**2 / (1 + x**2), rtol=0.02, atol=atol)
    np.testing.assert_allclose(Gpp[0], g * x / (1 + x**2), rtol=0.02, atol=atol)
    _, G0 = complex_modulus(t, G[None, :], np.array([1e-6]), 8.0)
    assert G0[0, 0] / 1e-6 == pytest.approx(viscosity_integral(t, G)[-1], rel=1e-9)
