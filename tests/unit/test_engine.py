"""SDPD engine: conservation laws, exact pair antisymmetry, reproducibility, guards."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vrheo as vr
from tests.conftest import make_fluid_sim
from vrheo.measure.thermo import angular_momentum, total_momentum
from vrheo.neighbors.brute_force import brute_force_pairs
from vrheo.physics.sdpd_pair import sdpd_pair_scalars
from vrheo.rng import hash_pair, noise_from_hash


@pytest.mark.parametrize("dim", [2, 3])
def test_total_momentum_conserved(dim):
    sim = make_fluid_sim(dim=dim, edge=2.0 if dim == 3 else 4.0, dt=None, jitter=0.03)
    st = sim.state
    p0 = total_momentum(st.vel, st.mass)
    # reference scale: the thermal momentum of one particle times sqrt(N)
    scale = np.sqrt(st.n * st.mass[0] * sim.fluid.kT)
    assert np.abs(p0).max() < 1e-12 * scale
    sim.run(1000 if dim == 2 else 200)
    p1 = total_momentum(st.vel, st.mass)
    assert np.abs(p1 - p0).max() < 1e-12 * scale


def isolated_cluster(a_zero: bool) -> vr.Simulation:
    """A disc of fluid in a large box, spinning, no noise (kT = 0)."""
    box = vr.Box((12.0, 12.0))
    pos = vr.lattice_positions(box, 0.2)
    c = np.array([6.0, 6.0, 0.0])
    keep = np.linalg.norm(pos - c, axis=1) < 2.0
    pos = pos[keep]
    n = pos.shape[0]
    vel = np.zeros((n, 3))
    vel[:, 0] = -(pos[:, 1] - c[1]) * 0.5
    vel[:, 1] = (pos[:, 0] - c[0]) * 0.5
    vel[:, :2] += np.random.default_rng(3).normal(0, 0.05, (n, 2))
    st = vr.State(box, pos, vel, mass=0.04)
    fl = vr.SDPDFluid(
        dim=2, h=0.8, eta=3.0, c=20.0, kT=0.0, pb=0.0, zeta=None if a_zero else 0.0
    )
    # a free surface: summation density falls to ~0.4 rho0 at the edge
    return vr.Simulation(st, fl, dt=2e-4, seed=1, rho_bounds=(0.1, 3.0))


def test_angular_momentum_conserved_for_a_zero():
    sim = isolated_cluster(a_zero=True)
    st = sim.state
    L0 = angular_momentum(st.pos, st.vel, st.mass)[2]
    sim.run(200)
    L1 = angular_momentum(st.pos, st.vel, st.mass)[2]
    assert abs(L1 - L0) / abs(L0) < 1e-12
    # and not for a = b (zeta = 0): the non-central a-term exerts torques
    sim2 = isolated_cluster(a_zero=False)
    st2 = sim2.state
    L0 = angular_momentum(st2.pos, st2.vel, st2.mass)[2]
    sim2.run(200)
    L1 = angular_momentum(st2.pos, st2.vel, st2.mass)[2]
    assert abs(L1 - L0) / abs(L0) > 1e-6


@pytest.mark.parametrize("zeta", [None, 1.0])
def test_forces_sum_of_exactly_antisymmetric_pairs(zeta):
    """state.force equals the brute-force sum of f_ij, and f_ji = -f_ij."""
    sim = make_fluid_sim(dim=2, edge=3.2, dt=1e-4, jitter=0.05, zeta=zeta)
    sim.run(3)
    st, fl = sim.state, sim.fluid
    pp = sim.pair_params()
    pairs = brute_force_pairs(st.pos, sim.L, 2, fl.h)
    f = np.zeros((st.n, 3))
    for i, j in pairs:
        d = sim.state.box.minimum_image(st.pos[i] - st.pos[j])
        dv = st.vel_pred[i] - st.vel_pred[j]
        r = np.linalg.norm(d)
        z = np.uint64(hash_pair(pp.key, st.tag[i], st.tag[j], 0))
        xi = noise_from_hash(z, pp.noise_kind)
        # from the pair's densities, independently of the state's 1/d, 1/sqrt(d)
        sc, sd, sr = sdpd_pair_scalars(
            r,
            1.0 / r,
            d @ dv,
            st.P[i] + st.P[j],
            1.0 / (st.d[i] * st.d[j]),
            1.0 / np.sqrt(st.d[i] * st.d[j]),
            pp.inv_h,
            pp.f0,
            np.sqrt(pp.f0),
            pp.a + pp.b,
            pp.sig_par,
            xi,
        )
        f[i] += (sc + sd + sr) * d
        f[j] -= (sc + sd + sr) * d
    if zeta is None:
        np.testing.assert_allclose(st.force, f, rtol=1e-9, atol=1e-9)
    # whatever (a, b), the momentum change per step is round-off
    assert np.abs(st.force.sum(axis=0)).max() < 1e-9 * np.abs(st.force).max()


SCRIPT = textwrap.dedent(
    """
    import sys, numpy as np
    sys.path.insert(0, {root!r})
    from tests.conftest import make_fluid_sim
    sim = make_fluid_sim(dim={dim}, edge={edge}, seed={seed}, dt=None, jitter=0.02)
    sim.run({steps})
    np.save({out!r}, np.concatenate([sim.state.by_tag("pos"), sim.state.by_tag("vel")]))
    """
)


def run_in_subprocess(tmp_path, threads, seed, dim=2, steps=None):
    steps = steps or (150 if dim == 2 else 40)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = str(tmp_path / f"traj_{threads}_{seed}_{dim}.npy")
    code = SCRIPT.format(
        root=root,
        dim=dim,
        # 2D: stripes (4 a colour run in parallel); 3D: private row chunks
        edge=13.0 if dim == 2 else 2.5,
        seed=seed,
        steps=steps,
        out=out,
    )
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=root)
    return np.load(out)


@pytest.mark.parametrize("dim", [2, 3])
def test_bitwise_reproducible_across_thread_counts(tmp_path, dim):
    one = run_in_subprocess(tmp_path, 1, seed=11, dim=dim)
    two = run_in_subprocess(tmp_path, 2, seed=11, dim=dim)
    assert np.array_equal(one, two)
    other = run_in_subprocess(tmp_path, 2, seed=12, dim=dim)
    assert not np.array_equal(one, other)


def test_same_seed_same_trajectory_in_process():
    a = make_fluid_sim(seed=4, dt=None)
    b = make_fluid_sim(seed=4, dt=None)
    a.run(50)
    b.run(50)
    assert np.array_equal(a.state.by_tag("vel"), b.state.by_tag("vel"))


def test_exact_restart_from_state_dict():
    a = make_fluid_sim(seed=8, dt=None)
    a.run(120)
    b = make_fluid_sim(seed=8, dt=None)
    b.run(47)
    snapshot = b.state_dict()
    c = make_fluid_sim(seed=8, dt=None)
    c.load_state_dict(snapshot)
    c.run(73)
    assert np.array_equal(c.state.by_tag("pos"), a.state.by_tag("pos"))
    assert np.array_equal(c.state.by_tag("vel"), a.state.by_tag("vel"))


def test_dt_above_stability_limit_is_refused():
    with pytest.raises(vr.ConfigError, match="dt"):
        make_fluid_sim(dt=0.01)


def test_instability_names_the_step_and_cause():
    sim = make_fluid_sim(dt=None)
    sim.dt = 0.05  # far beyond the CFL limit, bypassing the constructor check
    with pytest.raises(vr.SimulationUnstable, match=r"step \d+.*(dt|c =)"):
        sim.run(200)


def test_box_smaller_than_kernel_is_refused():
    with pytest.raises(vr.ConfigError, match=r"box\.lengths"):
        make_fluid_sim(edge=1.4)


@pytest.mark.parametrize(
    ("key", "kw"),
    [
        ("fluid.eta", {"eta": -1.0}),
        ("fluid.c", {"c": 0.0}),
        ("fluid.pb", {"pb": -5}),
        ("fluid.zeta", {"zeta": 100.0}),
        ("fluid.noise", {"noise": "pink"}),
    ],
)
def test_bad_fluid_parameters(key, kw):
    with pytest.raises(vr.ConfigError, match=key.replace(".", r"\.")):
        vr.SDPDFluid(dim=2, h=0.8, **kw)


def test_recommended_coefficients():
    f2 = vr.SDPDFluid(dim=2, h=0.8, eta=3.0)
    assert (f2.a, f2.b) == (0.0, 24.0)
    f3 = vr.SDPDFluid(dim=3, h=0.8, eta=3.0)
    assert (f3.a, f3.b) == (0.0, 30.0)
    # general zeta: eta = a/2 + b/(2(D+2))
    g = vr.SDPDFluid(dim=3, h=0.8, eta=3.0, zeta=1.0)
    assert g.a / 2 + g.b / 10 == pytest.approx(3.0)


@pytest.mark.parametrize(
    "shape,dtype",
    [((257, 3), np.float64), ((257,), np.float64), ((257,), np.int64),
     ((257,), np.int32), ((257,), np.uint8)],
)  # fmt: skip
def test_state_permutation_kernel_equals_numpy_fancy_index(shape, dtype):
    """``take_rows`` (the state's parallel re-sort) copies rows exactly as
    ``src[order]``, into a new C-contiguous array."""
    from vrheo.geometry.reorder import take_rows

    rng = np.random.default_rng(3)
    src = (rng.standard_normal(shape) * 50).astype(dtype)
    order = rng.permutation(shape[0])
    out = take_rows(src, order)
    assert out.dtype == src.dtype and out.flags.c_contiguous
    assert np.array_equal(out, src[order])
    assert not np.shares_memory(out, src)
    with pytest.raises(IndexError):
        take_rows(src, np.array([0, shape[0]]))
