"""The coupling layer: the gradient schedule and its drive, the micro cell
(calls, exact checkpoints, warm starts), the Newtonian table, the channel
solver against its analytic solution, and the Dask pool (bitwise against
sequential calls, a lost worker, a killed pool reopened)."""

from __future__ import annotations

import math
import os
import signal
import time

import numpy as np
import pytest

from vrheo.coupling import (
    CellPool,
    CellResponse,
    ChannelFlow,
    MicroCell,
    NewtonianStress,
    NewtonianTable,
    poiseuille_profile,
    poiseuille_startup,
)
from vrheo.errors import ConfigError
from vrheo.flow.schedule import GradientSchedule, ScheduleDrive

SHEAR = np.array([[0.0, 1.0], [0.0, 0.0]])


def tiny_cell(seed: int = 3, **flow) -> MicroCell:
    """A 1024-particle 2D cell of the paper fluid (reference rate 2)."""
    return MicroCell.from_parts(
        fluid={"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0, "h_over_dx": 4.0},
        geometry={"dim": 2, "l": [1.6], "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
        flow={"preset": "simple_shear", "gamma_dot": 2.0, "N_u": 10, **flow},
        run={"steps": 100, "seed": seed, "threads": 1},
        measurement={"sample_every": 5, "bins": 1},
    )


def same_state(a: MicroCell, b: MicroCell) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(np.array_equal(sa[k], sb[k]) for k in sa)


# -- the schedule ------------------------------------------------------------
def test_schedule_jumps_and_ramps_from_the_gradient_in_force():
    t = [0.0]
    s = GradientSchedule(np.zeros(2), 2)
    s.bind(lambda: t[0])
    s.set(2 * SHEAR)
    assert s.at(0.0)[0, 1] == 2.0
    t[0] = 1.0
    s.set(4 * SHEAR, ramp=2.0)
    assert s.at(1.0)[0, 1] == pytest.approx(2.0)
    assert s.at(2.0)[0, 1] == pytest.approx(3.0)
    assert s.at(5.0)[0, 1] == pytest.approx(4.0)
    t[0] = 2.0  # a new segment starts from the ramp's current value
    s.set(0 * SHEAR, ramp=1.0)
    assert s.at(2.5)[0, 1] == pytest.approx(1.5)
    v = s(np.array([[0.0, 1.0, 0.0]]))
    assert v[0, 0] == pytest.approx(3.0)  # at t = 2: L_xy = 3, y = 1


def test_schedule_refuses_bad_gradients_naming_the_key():
    s = GradientSchedule(np.zeros(2), 2)
    with pytest.raises(ConfigError, match="L"):
        s.set(np.zeros((3, 2)))
    with pytest.raises(ConfigError, match="L"):
        s.set([[0, math.nan], [0, 0]])
    with pytest.raises(ConfigError, match="ramp"):
        s.set(SHEAR, ramp=-1.0)
    with pytest.raises(ConfigError, match="third row"):
        s.set(np.eye(3))


def test_drive_gives_every_particle_of_its_box_the_affine_change():
    from types import SimpleNamespace

    t = [0.0]
    s = GradientSchedule(np.array([1.0, 1.0]), 2)
    s.bind(lambda: t[0])
    drive = ScheduleDrive(s, (np.zeros(3), np.array([2.0, 2.0, 1.0])))
    pos = np.array([[1.0, 1.5, 0.0], [1.0, 0.5, 0.0], [1.0, 3.0, 0.0]])
    st = SimpleNamespace(
        pos=pos, vel=np.zeros((3, 3)), frozen=np.zeros(3, np.int8), time=0.0, dim=2
    )
    sim = SimpleNamespace(state=st, dt=0.1)
    s.set(2 * SHEAR)
    drive(sim)
    # v_x = 2 (y - 1) inside the box, the third particle is outside
    assert np.allclose(st.vel[:, 0], [1.0, -1.0, 0.0])
    drive(sim)  # no change of L: nothing added
    assert np.allclose(st.vel[:, 0], [1.0, -1.0, 0.0])


# -- the cell ------------------------------------------------------------------
def test_cell_response_reports_stress_error_and_gradient():
    cell = tiny_cell()
    r = cell.advance(2 * SHEAR, duration=0.1, discard=0.02)
    assert r.steps == round(0.1 / cell.dt)
    assert r.stress.shape == (2, 2) and np.all(np.isfinite(r.stress_error))
    assert r.n_samples == (r.steps - round(0.02 / cell.dt)) // 5
    assert r.imposed[0, 1] == 2.0 and np.isfinite(r.gradient).all()
    assert r.source == "cell" and r.n_eff > 0
    assert CellResponse.from_dict(r.as_dict()).as_dict() == r.as_dict()


def test_cell_clock_follows_the_callers_time_without_drift():
    cell = tiny_cell()
    for _ in range(7):
        cell.advance(SHEAR, duration=0.0123)
    assert abs(cell.step * cell.dt - 7 * 0.0123) <= 0.5 * cell.dt


def test_cell_restarts_bitwise_from_its_checkpoint(tmp_path):
    a = tiny_cell()
    a.advance(SHEAR, 0.05)
    a.save(tmp_path / "c.npz")
    ra = a.advance(-0.5 * SHEAR, 0.05, ramp=True, discard=0.01)
    b = MicroCell.load(tmp_path / "c.npz")
    rb = b.advance(-0.5 * SHEAR, 0.05, ramp=True, discard=0.01)
    assert same_state(a, b)
    assert ra.as_dict() | {"wall_s": 0} == rb.as_dict() | {"wall_s": 0}


def test_warm_copies_start_from_the_template_with_their_own_noise():
    base = tiny_cell()
    base.advance(0 * SHEAR, 0.02)
    c1, c2 = base.warm_copy(11), base.warm_copy(12)
    assert np.array_equal(c1.exp.sim.state.pos, base.exp.sim.state.pos)
    r1, r2 = c1.advance(SHEAR, 0.05), c2.advance(SHEAR, 0.05)
    assert r1.stress[0, 1] != r2.stress[0, 1]
    assert c1.calls == 1 and c1.exp.sim.seed == 11


def test_cell_refuses_what_it_cannot_run():
    with pytest.raises(ConfigError, match=r"flow\.method"):
        MicroCell.from_parts(
            fluid={"eta": 3.0},
            geometry={"dim": 2, "l": [3.2], "dx": 0.2},
            flow={"preset": "simple_shear", "gamma_dot": 1.0,
                  "method": "lees_edwards"},
        )  # fmt: skip
    cell = tiny_cell()
    with pytest.raises(ConfigError, match="duration"):
        cell.advance(SHEAR, 0.0)
    with pytest.raises(ConfigError, match="discard"):
        cell.advance(SHEAR, 0.05, discard=0.05)
    with pytest.warns(RuntimeWarning, match="reference flow"):
        cell.advance(10 * SHEAR, 0.002)


# -- the table -----------------------------------------------------------------
def fake(L, eta, p=50.0, err=0.05):
    S = 0.5 * (L + L.T)
    sig = -p * np.eye(2) + 2 * eta * S
    e = np.full((2, 2), err)
    z = np.zeros((2, 2))
    return CellResponse(sig, e, 100.0, 100, z, z, 0.0, 1, 0.0)


def test_table_answers_a_newtonian_fluid_after_enough_entries():
    tab = NewtonianTable(tolerance=0.03, min_entries=4)
    rates = [0.5, 1.0, 1.5, 2.0]
    for r in rates[:3]:
        tab.add(r * SHEAR, fake(r * SHEAR, 3.0))
    assert not tab.ready
    tab.add(2.0 * SHEAR, fake(2.0 * SHEAR, 3.0))
    assert tab.ready, tab.status()
    assert tab.covers(1.7 * SHEAR, 2) and not tab.covers(2.5 * SHEAR, 2)
    s = tab.stress(1.2 * SHEAR, 2)
    assert s.source == "table" and s.stress[0, 1] == pytest.approx(3.6)
    assert -s.stress[0, 0] == pytest.approx(50.0)


def test_table_refuses_a_shear_thinning_fluid():
    tab = NewtonianTable(tolerance=0.03, min_entries=4)
    for r in [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]:
        tab.add(r * SHEAR, fake(r * SHEAR, 3.0 / (1 + 0.2 * r)))
    ready, why = tab.status()
    assert not ready and ("rate" in why or "off by" in why)


# -- the channel ---------------------------------------------------------------
def test_channel_with_a_newtonian_model_follows_the_analytic_start_up():
    H, g, eta = 10.0, 1.25, 3.0
    ch = ChannelFlow(H, 16, 1.0, g, dt=0.05)
    assert ch.dt < ch.stable_dt(eta)
    hist = ch.run(NewtonianStress(eta), 40.0)
    mid = 8
    for k in (19, 99, 399):
        exact = poiseuille_startup(ch.nodes, hist["time"][k], H, g, eta)
        assert hist["u"][k][mid] == pytest.approx(exact[mid], rel=0.01)
    steady = poiseuille_profile(ch.nodes, H, g, eta)
    assert np.allclose(hist["u"][-1], steady, rtol=1e-3, atol=1e-6)


def test_startup_series_starts_at_rest_and_ends_at_the_parabola():
    y = np.linspace(0, 2.0, 9)
    assert np.allclose(poiseuille_startup(y, 0.0, 2.0, 1.0, 1.0), 0.0, atol=1e-6)
    assert np.allclose(
        poiseuille_startup(y, 50.0, 2.0, 1.0, 1.0), poiseuille_profile(y, 2.0, 1.0, 1.0)
    )


# -- the pool ------------------------------------------------------------------
@pytest.fixture(scope="module")
def dask_client():
    from dask.distributed import Client

    from vrheo.experiment.sweep import local_cluster

    cluster = local_cluster(2)
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()


def sequential(base: MicroCell, seed: int, gradients, duration: float):
    cell = base.warm_copy(seed)
    out = [cell.advance(L, duration) for L in gradients]
    return cell, out


def test_pool_equals_sequential_calls_and_survives_a_lost_worker(tmp_path, dask_client):
    base = tiny_cell()
    pool = CellPool(tmp_path / "pool", client=dask_client)
    pool.add_warm(["a", "b"], base, seed=20)
    Ls = [SHEAR, -SHEAR]
    first = [pool.advance_all(Ls, 0.05) for _ in range(2)]
    # a long call, and the worker holding one of them killed while it runs
    futs = [pool.advance(n, L, 0.6) for n, L in zip(pool.names, Ls, strict=True)]
    deadline = time.time() + 30
    while time.time() < deadline:
        busy = [w for w, ts in dask_client.processing().items() if ts]
        if busy:
            break
        time.sleep(0.05)
    time.sleep(0.3)
    pids = dask_client.run(os.getpid)
    os.kill(pids[busy[0]], signal.SIGKILL)
    last = dask_client.gather(futs)
    for i, name in enumerate(pool.names):
        ref, out = sequential(base, 20 + i, [Ls[i], Ls[i]], 0.05)
        r3 = ref.advance(Ls[i], 0.6)
        assert same_state(pool.load(name), ref)
        assert [f[i].stress[0, 1] for f in first] == [o.stress[0, 1] for o in out]
        assert last[i].stress[0, 1] == r3.stress[0, 1]


def test_killed_pool_reopens_at_each_cells_last_call(tmp_path, dask_client):
    base = tiny_cell()
    folder = tmp_path / "pool"
    pool = CellPool(folder, client=dask_client)
    pool.add_warm(["a"], base, seed=30)
    pool.advance_all([SHEAR], 0.05)
    pool.advance_all([SHEAR], 0.05)
    del pool  # killed: nothing closed, nothing saved beyond the calls
    # reopened through the scheduler's address (a pool on a running cluster)
    again = CellPool.open(folder, scheduler=dask_client.scheduler.address)
    assert again.calls == {"a": 2}
    again.advance_all([-SHEAR], 0.05)
    ref, _ = sequential(base, 30, [SHEAR, SHEAR, -SHEAR], 0.05)
    assert same_state(again.load("a"), ref)
    with pytest.raises(ConfigError, match="name"):
        again.add("a", base)
    again.close()  # closes its own client, not the cluster
    with pytest.raises(ConfigError, match="folder"):
        CellPool.open(tmp_path / "nothing", client=dask_client)


# -- fitted models and their export ----------------------------------------------
def test_giesekus_closed_forms_match_the_integrated_constitutive_equation():
    from scipy.integrate import solve_ivp

    from vrheo.coupling.models import Giesekus

    m = Giesekus(2.0, 1.5, 0.3, 0.1)
    eye = np.eye(3)

    def steady_tau(L):
        def rhs(_t, y):
            c = y.reshape(3, 3)
            x = c - eye
            return (L @ c + c @ L.T - (x + m.alpha * x @ x) / m.lam).ravel()

        sol = solve_ivp(rhs, (0, 200), eye.ravel(), method="LSODA", rtol=1e-10,
                        atol=1e-12)  # fmt: skip
        return m.eta_p / m.lam * (sol.y[:, -1].reshape(3, 3) - eye)

    for rate in (0.1, 1.0, 5.0):
        tau = steady_tau(np.array([[0, rate, 0], [0, 0, 0], [0, 0, 0]]))
        assert tau[0, 1] / rate + m.eta_s == pytest.approx(m.viscosity(rate), rel=1e-7)
    for e in (0.1, 1.0):
        tau = steady_tau(np.diag([e, -e, 0.0]))
        want = (tau[0, 0] - tau[1, 1]) / e + 4 * m.eta_s
        assert want == pytest.approx(m.planar_viscosity(e), rel=1e-7)
        tau = steady_tau(np.diag([e, -e / 2, -e / 2]))
        want = (tau[0, 0] - 0.5 * (tau[1, 1] + tau[2, 2])) / e + 3 * m.eta_s
        assert want == pytest.approx(m.uniaxial_viscosity(e), rel=1e-7)


def noisy(values, rel, seed):
    rng = np.random.default_rng(seed)
    err = rel * np.abs(values)
    return values + err * rng.standard_normal(values.shape), err


def test_flow_curve_fits_recover_their_parameters_within_errors():
    from vrheo.coupling.models import CarreauYasuda, Cross, fit_flow_curve

    rate = np.logspace(-2, 2, 14)
    for name, true in (
        ("carreau_yasuda", CarreauYasuda(10.0, 0.0, 2.0, 2.0, 0.4)),
        ("cross", Cross(10.0, 0.0, 2.0, 0.8)),
    ):
        eta, err = noisy(true.viscosity(rate), 0.02, 5)
        fit = fit_flow_curve(rate, eta, err, model=name)
        for k, p in fit.parameters().items():
            assert abs(p["value"] - getattr(true, k)) < 4 * p["error"], (name, k)
        assert fit.p_value > 1e-3 and fit.max_relative_residual < 0.1
    with pytest.raises(ConfigError, match="model"):
        fit_flow_curve(rate, eta, err, model="power")


def test_maxwell_spectrum_fit_recovers_eta_0_and_the_moduli():
    from vrheo.coupling.models import MaxwellSpectrum, fit_maxwell

    true = MaxwellSpectrum(np.array([5.0, 2.0, 0.5]), np.array([0.01, 0.1, 1.0]))
    w = np.logspace(-1, 3, 20)
    gp, gpp = true.moduli(w)
    gp_n, sp = noisy(gp, 0.02, 1)
    gpp_n, spp = noisy(gpp, 0.02, 2)
    fit = fit_maxwell(w, gp_n, sp, gpp_n, spp, per_decade=1.0)
    assert fit.model.eta_0 == pytest.approx(true.eta_0, rel=0.05)
    fgp, fgpp = fit.model.moduli(w)
    assert np.allclose(fgp, gp, rtol=0.1) and np.allclose(fgpp, gpp, rtol=0.1)
    assert fit.p_value > 1e-3
    t = np.linspace(0.0, 3.0, 30)
    G, sg = noisy(true.relaxation(t), 0.01, 3)
    fit_t = fit_maxwell(times=t, relaxation=G, relaxation_error=sg,
                        lam=true.lam)  # fmt: skip
    assert np.allclose(fit_t.model.g, true.g, rtol=0.1)


def test_giesekus_fit_to_shear_and_planar_extension_together():
    from vrheo.coupling.models import Giesekus, fit_giesekus

    true = Giesekus(5.0, 1.0, 0.25, 0.5)
    rate = np.logspace(-1, 1, 10)
    eps = np.logspace(-1.5, -0.5, 6)
    eta, se = noisy(true.viscosity(rate), 0.02, 7)
    etp, sp = noisy(true.planar_viscosity(eps), 0.02, 8)
    fit = fit_giesekus((rate, eta, se), planar=(eps, etp, sp))
    for k, p in fit.parameters().items():
        assert abs(p["value"] - getattr(true, k)) < 4 * p["error"], k
    assert fit.p_value > 1e-3


def test_fits_export_to_json_and_openfoam(tmp_path):
    import json as _json

    from vrheo.coupling.export import openfoam_files, write_json, write_openfoam
    from vrheo.coupling.models import Fit as _Fit
    from vrheo.coupling.models import Giesekus, MaxwellSpectrum, fit_giesekus

    true = Giesekus(5.0, 1.0, 0.25, 0.5)
    rate = np.logspace(-1, 1, 8)
    eta, se = noisy(true.viscosity(rate), 0.02, 7)
    fit = fit_giesekus((rate, eta, se), eta_s=0.5)
    rec = _json.loads(write_json(fit, tmp_path / "fit.json").read_text())
    assert rec["model"] == "Giesekus" and set(rec["parameters"]) == {
        "eta_p", "lam", "alpha"}  # fmt: skip
    assert rec["parameters"]["lam"]["unit"] == "time" and rec["quality"]["dof"] == 5
    files = write_openfoam(fit, tmp_path / "case", rho=2.0)
    text = (tmp_path / "case/constant/momentumTransport").read_text()
    assert "model           Giesekus;" in text and "alphaG" in text
    nu_m = float(text.split("nuM")[1].split(";")[0])
    assert nu_m == pytest.approx(fit.model.eta_p / 2.0, rel=1e-8)
    assert "nu              0.25;" in files[1].read_text()
    spec = MaxwellSpectrum(np.array([1.0, 0.0, 2.0]), np.array([0.1, 1.0, 10.0]))
    z = np.zeros(3)
    mx = _Fit(spec, ("g_0", "g_1", "g_2"), spec.g, z, np.zeros((3, 3)), 0.0, 1, 0.0)
    body = openfoam_files(mx, rho=1.0)["constant/momentumTransport"]
    assert body.count("lambda") == 2  # modes with g = 0 are left out
    with pytest.raises(ConfigError, match="rho"):
        openfoam_files(mx, rho=0.0)


def test_a_melt_cell_keeps_its_chains_across_calls_and_checkpoints(tmp_path):
    cell = MicroCell.from_parts(
        fluid={"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0,
               "chains": {"N": 4, "phi_p": 1.0}},
        geometry={"dim": 2, "l": [1.6], "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
        flow={"preset": "simple_shear", "gamma_dot": 2.0, "N_u": 10},
        run={"seed": 5, "threads": 1, "dt": 5e-4},
        measurement={"sample_every": 5, "bins": 1},
    )  # fmt: skip
    bonds = cell.exp.bonds.bonds.copy()
    cell.advance(2 * SHEAR, 0.02)
    cell.save(tmp_path / "melt.npz")
    r1 = cell.advance(-2 * SHEAR, 0.02, ramp=True)
    again = MicroCell.load(tmp_path / "melt.npz")
    r2 = again.advance(-2 * SHEAR, 0.02, ramp=True)
    assert np.array_equal(again.exp.bonds.bonds, bonds)
    assert same_state(cell, again) and r1.stress[0, 1] == r2.stress[0, 1]


def test_parabola_slab_factor_is_one_for_vanishing_slabs_and_exact_for_wide():
    from vrheo.coupling.study import bin_average_parabola

    c = (np.arange(20) + 0.5) / 20 * 10.0
    f = bin_average_parabola(c, 10.0)
    xi = c / 10.0
    assert np.allclose(f, 4 * xi * (1 - xi) - 4 * (1 / 20) ** 2 / 12, rtol=1e-12)
    assert bin_average_parabola(np.array([5.0]), 10.0)[0] == pytest.approx(2 / 3)


def test_direct_reverse_poiseuille_run_starts_moving_along_the_force():
    from vrheo.coupling.study import run_channel_direct

    sections = {
        "fluid": {"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0},
        "geometry": {"dim": 2, "dx": 0.2},
        "run": {"seed": 2, "threads": 1},
    }
    d = run_channel_direct(
        sections, H=2.0, g=50.0, t_end=0.05, width=2.0,
        bins_per_half=4, sample_every=5, record_every=0.01,
    )  # fmt: skip
    assert d["u"].shape == (len(d["time"]), 4) and d["particles"] == 10 * 20
    assert d["u"][-1].mean() > d["u"][0].mean() > 0  # accelerating along +x
    assert np.allclose(d["centres"], [0.25, 0.75, 1.25, 1.75])


def test_local_workers_run_on_one_numba_thread(dask_client):
    """A run on a local worker defaults to one Numba thread; this process's
    environment is untouched (the autouse fixture in conftest.py checks
    that)."""

    def worker_threads():
        from vrheo.experiment.build import set_threads

        return set_threads(None)

    assert set(dask_client.run(worker_threads).values()) == {1}
