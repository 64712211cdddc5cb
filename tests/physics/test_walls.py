"""Walls and flows near walls, paper fluid, 2D channel.

Channel: box 4 x 6, slab walls of thickness 1 (> h) at the bottom and top
(frozen particles of the equilibrated fluid, bounce-back reflection), fluid
channel of width H = 4 between y = 1 and y = 5.
"""

import numpy as np
import pytest

import vrheo as vr
from vrheo.flow.walls import (
    BodyForce,
    WallPenetrationCheck,
    WallReflection,
    channel_walls,
    couette_startup_profile,
    freeze_walls,
    slip_length,
)
from vrheo.measure.profiles import SlabProfile
from vrheo.measure.rheology import shear_viscosity
from vrheo.measure.statistics import MeanWithError
from vrheo.measure.stress import StressSampler

from .checks import (
    FLUID_ETA_OVER_INPUT,
    check_below,
    check_close,
    check_within,
    t_sigma,
)
from .checks import seed as run_seed

LX, H, W = 4.0, 4.0, 1.0
LY = H + 2 * W
ETA = 3.0


def channel(U=0.0, seed=1, equilibrate=500, v_flow=None):
    """The channel at rest (top wall velocity U); ``v_flow`` (default
    max(U, 4)) is the flow speed the automatic time step allows for."""
    seed = run_seed(seed)
    box = vr.Box((LX, LY))
    pos = vr.lattice_positions(box, 0.2)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, 2, 1.0, m, seed), mass=m)
    fl = vr.SDPDFluid(dim=2, h=0.8, eta=ETA, c=80.0, kT=1.0)
    v_flow = max(U, 4.0) if v_flow is None else v_flow
    sim = vr.Simulation(st, fl, dt=None, seed=seed, v_flow=v_flow)
    walls = channel_walls(box.lengths, W, top_velocity=(U, 0, 0))
    freeze_walls(sim, walls, equilibrate_steps=equilibrate)
    sim.add(WallReflection(walls))
    pen = WallPenetrationCheck(walls, period=1)
    sim.add(pen)
    return sim, walls, pen


def linear(U):
    return lambda p: np.stack([U * (p[:, 1] - W) / H, 0 * p[:, 1], 0 * p[:, 1]], 1)


def run_couette(U, steady, sample, seed=1):
    sim, walls, pen = channel(U, seed)
    sim.run(steady)
    prof = SlabProfile(
        region=((0, W), (LX, LY - W)),
        axis=1,
        n_bins=20,
        period=10,
        stress=False,
        streaming=linear(U),
    )
    core = ((0, W + 0.8), (LX, LY - W - 0.8))
    ss = StressSampler(region=core, period=5, streaming=linear(U))
    sim.add(prof)
    sim.add(ss)
    sim.run(sample)
    return sim, prof, ss, pen


@pytest.mark.validation
def test_couette_flow_between_walls():
    """Walled Couette, gamma_dot = 4: linear profile, eta_s, slip (~1 min).

    eta_s (stress over the fitted slope, core of the channel) against the
    fluid's own viscosity at 3 combined standard errors, within 5 %.
    """
    # gamma_dot = 4 (Mach 0.2): twice the signal of gamma_dot = 2 over the same
    # stress noise (the LE flow curve is flat up to 4)
    U = 16.0
    sim, prof, ss, pen = run_couette(U, 6000, 40000)
    y = prof.centres
    v = prof.velocity[:, 0]
    rho = prof.mass_density
    kT = prof.temperature
    inner = (y > W + 0.8) & (y < LY - W - 0.8)
    slope, icpt = np.polyfit(y[inner], v[inner], 1)
    resid = v[inner] - (icpt + slope * y[inner])
    eta = shear_viscosity(ss.total_series(include_random=False), slope)
    b_bot, _ = slip_length(y[inner], v[inner], W, 0.0)
    b_top, _ = slip_length(y[inner], v[inner], LY - W, U)
    print(
        f"Couette: gamma_dot = {slope:.3f} (nominal {U / H}), eta = {eta.mean:.3f} "
        f"+- {eta.sem:.3f} (input {ETA}), slip lengths {b_bot:.3f}, {b_top:.3f} "
        f"(h = 0.8), max |resid| {np.abs(resid).max():.3f}, "
        f"reflections {sim.operations[0].n_reflections}"
    )
    assert pen.n_penetrations == 0
    check_below("Couette max |v - linear| / U", np.abs(resid).max() / U, 0.05)
    check_close(
        "walled Couette eta/eta_in", eta.scaled(1 / ETA), FLUID_ETA_OVER_INPUT, 0.05
    )
    check_below("Couette slip length / h", max(abs(b_bot), abs(b_top)) / 0.8, 0.5)
    # density beyond one h from the walls within 5 % of the bulk value;
    # temperature (peculiar, about the linear profile) within 3 % everywhere
    far = (y > W + 0.8) & (y < LY - W - 0.8)
    bulk = rho[far].mean()
    assert np.abs(rho[far] / bulk - 1).max() < 0.05
    assert np.abs(kT - 1.0).max() < 0.03


@pytest.mark.validation
def test_poiseuille_flow_in_walled_channel():
    g = 12.0  # v_max = rho g H^2 / (8 eta) = 8 (Mach 0.1)
    sim, walls, pen = channel(0.0, seed=2)
    sim.add(BodyForce((g, 0.0)))
    sim.run(8000)
    prof = SlabProfile(
        region=((0, W), (LX, LY - W)), axis=1, n_bins=20, period=10, stress=False
    )
    sim.add(prof)
    sim.run(96000)
    y = prof.centres
    vs = prof.velocity_series[:, :, 0]  # (samples, bins)
    rho = prof.mass_density
    inner = (y > W + 0.4) & (y < LY - W - 0.4)  # half a kernel off the walls
    rho_b = rho[inner].mean()

    def eta_of(v):
        c2, c1, c0 = np.polyfit(y[inner], v[inner], 2)
        return -rho_b * g / (2 * c2), (c2, c1, c0)

    eta, coef = eta_of(vs.mean(axis=0))
    # error bar: the fitted curvature per block of the time series
    blocks = np.array_split(vs, 24)
    etas = np.array([eta_of(b.mean(axis=0))[0] for b in blocks])
    # 24 blocks of 4000 steps (the profile relaxes in H^2/(pi^2 nu) ~ 0.5,
    # ~700 steps): independent, plain standard error of their mean
    err = etas.std(ddof=1) / np.sqrt(len(etas))
    fit = np.polyval(coef, y[inner])
    resid = vs.mean(axis=0)[inner] - fit
    print(
        f"Poiseuille: eta = {eta:.3f} +- {err:.3f} (input {ETA}), v_max fit "
        f"{fit.max():.3f} (no-slip theory 8.0), max |resid| {np.abs(resid).max():.3f}"
    )
    assert pen.n_penetrations == 0
    check_below(
        "Poiseuille max |v - parabola| / v_max", np.abs(resid).max() / 8.0, 0.05
    )
    est = MeanWithError(eta / ETA, err / ETA, n=len(etas))
    check_close(
        "walled Poiseuille eta/eta_in", est, FLUID_ETA_OVER_INPUT, 0.05,
        n_sigma=t_sigma(len(etas) - 1),
    )  # fmt: skip


def couette_startup_profiles(n_rep, seed0=100, U=8.0, n_bins=10, window=0.05):
    """Ensemble of start-up profiles of walled Couette flow (docs/theory.md section 10).

    The fluid is at rest; at t = 0 the top wall starts to move with U. Each
    replica samples the slab-averaged x velocity every 2 steps within
    ``t (1 +- window)`` of each target time; the series is averaged over the
    same sample times and over each bin, so the window and the bin width add
    no bias. Returns (times, per-replica measured profiles, per-replica series
    profiles), each profile (n_bins,), in units of U.
    """
    nu = ETA / 1.0
    times = [0.1 * H**2 / nu, 0.5 * H**2 / nu, 2.0 * H**2 / nu]
    edges = np.linspace(W, LY - W, n_bins + 1)
    y_sub = np.linspace(0, 1, 21)[None, :] * (edges[1:] - edges[:-1])[:, None]
    y_sub = (y_sub + edges[:-1, None]).ravel() - W
    meas = {t: [] for t in times}
    theo = {t: [] for t in times}
    for rep in range(n_rep):
        sim, walls, pen = channel(0.0, seed=seed0 + rep, v_flow=max(U, 4.0))
        st = sim.state
        top = np.isin(st.tag, walls[1].tags)
        st.vel[top, 0] = U
        walls[1].velocity = (U, 0.0, 0.0)
        sim.invalidate_forces()
        t0 = sim.time
        for t in times:
            acc = np.zeros(n_bins)
            cnt = np.zeros(n_bins)
            th = np.zeros(n_bins)
            n_samples = 0
            sim.run(max(0, int((t0 + t * (1 - window) - sim.time) / sim.dt)))
            while sim.time < t0 + t * (1 + window):
                sim.run(2)
                mob = st.frozen == 0
                k = np.digitize(st.pos[mob, 1], edges) - 1
                ok = (k >= 0) & (k < n_bins)
                acc += np.bincount(k[ok], st.vel[mob, 0][ok], n_bins)
                cnt += np.bincount(k[ok], minlength=n_bins)
                series = couette_startup_profile(y_sub, sim.time - t0, U, H, nu)
                th += series.reshape(n_bins, -1).mean(axis=1)
                n_samples += 1
            meas[t].append(acc / cnt / U)
            theo[t].append(th / n_samples / U)
        assert pen.n_penetrations == 0
    return times, meas, theo


@pytest.mark.validation
@pytest.mark.slow
def test_couette_startup_follows_series_solution():
    """Start-up profile vs the series at t = 0.1, 0.5, 2 H^2/nu within 5 % of U.

    48 replicas (~10 min on one core): the ensemble standard error per bin is
    below 1 % of U, so a 5 % deviation is resolved.
    """
    times, meas, theo = couette_startup_profiles(48)
    for t in times:
        v = np.array(meas[t])
        th = np.mean(theo[t], axis=0)
        dev = v.mean(axis=0) - th
        sem = v.std(axis=0, ddof=1) / np.sqrt(len(v))
        k = int(np.argmax(np.abs(dev)))
        print(
            f"t = {t / (H**2 / ETA):.1f} H^2/nu: max |v - series| / U = "
            f"{abs(dev[k]):.4f} +- {sem[k]:.4f} (bin {k}); max sem {sem.max():.4f}"
        )
        print("  v/U    ", np.round(v.mean(axis=0), 3))
        print("  series ", np.round(th, 3))
        assert np.abs(dev).max() < 0.05


@pytest.mark.validation
def test_couette_startup_follows_series_solution_ci():
    """Start-up of walled Couette flow against the series, 10 replicas (~2 min).

    At t = 0.1, 0.5, 2 H^2/nu: the channel-mean velocity (the momentum the
    moving wall has put in, the time integral of its shear stress: a viscous
    observable, ~sqrt(nu t) early on) against the series' mean: within 5 % of
    U with its replica standard error times the two-sided 3-sigma-equivalent
    quantile of Student's t for 9 degrees of freedom (4.09) added. The
    simulation lags the no-slip series by ~2 % of U at t = 0.1 H^2/nu (the
    slip length ~0.17 h); the slow version checks every bin of the profile.
    """
    n_rep = 10
    # U = 16 (Mach 0.2): twice the signal over the same thermal noise
    times, meas, theo = couette_startup_profiles(n_rep, U=16.0)
    t_crit = t_sigma(n_rep - 1)
    for t in times:
        per_rep = np.array(meas[t]).mean(axis=1)  # equal-width bins
        est = MeanWithError(per_rep.mean(), per_rep.std(ddof=1) / np.sqrt(n_rep))
        series = float(np.mean(theo[t]))
        name = f"Couette start-up <v>/U, t = {t / (H**2 / ETA):.1f} H^2/nu"
        check_within(name, est, series, target=0.05, n_sigma=t_crit)
