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
    from dask.distributed import Client, LocalCluster

    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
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
    again = CellPool.open(folder, client=dask_client)
    assert again.calls == {"a": 2}
    again.advance_all([-SHEAR], 0.05)
    ref, _ = sequential(base, 30, [SHEAR, SHEAR, -SHEAR], 0.05)
    assert same_state(again.load("a"), ref)
    with pytest.raises(ConfigError, match="name"):
        again.add("a", base)
    with pytest.raises(ConfigError, match="folder"):
        CellPool.open(tmp_path / "nothing", client=dask_client)
