"""Validation of the arbitrary-flow boundary condition (docs/theory.md section 8).

Paper parameters: rho0 = 1, dx = 0.2, h = 0.8, eta = 3, c = 80, kT = 1,
l = 8h, l_bc = 2h, l_0 = 3.75h (2D box 15.6 x 15.6, 6084 particles), automatic
dt (7.6e-4), stagnation point at the centre, core bins of 0.5h (16 x 16).

The core velocity error is dominated by thermal noise: per sample and bin the
velocity scatter is sqrt(kT/m)/sqrt(4) = 2.5 per component against |v_bar|_rms
~ 2-3, and the slowest velocity mode of the core decays in ~1.2 time units
(~1600 steps). The CI versions (~2 min each) therefore check the *systematic*
part: the L2 error with the noise (block scatter of the bin means) removed,
and the fitted core gradient within its target with its error added, both
from 8 blocks of 2000 steps; the long versions (``slow``) check the total L2
error <= 5e-2 itself and the gradient to 2 %.

Reset interval: the seed resets every 10 steps of dt = 1e-4, i.e. every 1e-3
time units. At the automatic dt that is N_u = 1; N_u = 10 at dt = 7.6e-4
(7.6e-3 time units) lets the buffer's pressure decelerate Omega_bc between
resets and under-imposes extensional rates by ~4 % (measured, see
docs/validation.md). Shear (no pressure gradient) is run at N_u = 10.

Run by hand with ``pytest -s -m validation tests/physics/test_flow_bc.py``
(``-m "validation and slow"`` for the long ones); numbers are printed.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

import vrheo as vr
from vrheo.flow.calibrate import bc_velocity_check
from vrheo.flow.domain import FlowDomain
from vrheo.flow.fields import (
    mixed_flow,
    planar_extension,
    simple_shear,
    uniaxial_extension,
)
from vrheo.flow.imposition import VelocityImposition
from vrheo.flow.metrics import FlowFieldSampler
from vrheo.measure.statistics import MeanWithError

from .checks import check_below, check_close, check_within, t_sigma
from .checks import seed as run_seed

H = 0.8
PAPER_FLUID = {"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0}

FLOWS = {
    "shear": lambda dim, xc: simple_shear(1.0, dim=dim, x_c=xc),
    "extension": lambda dim, xc: planar_extension(1.0, dim=dim, x_c=xc),
    "mixed": lambda dim, xc: mixed_flow(0.5, 1.0, -0.5, dim=dim, x_c=xc),
    "uniaxial": lambda dim, xc: uniaxial_extension(1.0, x_c=xc),
}


def run_case(
    flow: str,
    n_steps: int,
    n_u: int,
    dim: int = 2,
    l: float = 8 * H,
    l_bc: float = 2 * H,
    l_0: float = 3.75 * H,
    dt: float | None = None,
    transient: int = 500,
    seed: int = 7,
    block_samples: int = 500,
    placement: str = "core",
    bin_size: float | None = None,
) -> dict:
    """One boundary-driven run; returns the core and Omega_bc metrics."""
    seed = run_seed(seed)
    dom = FlowDomain(l, l_bc, l_0, 0.2, dim)
    field = FLOWS[flow](dim, dom.stagnation_point(placement))
    fluid = vr.SDPDFluid(dim, H, **PAPER_FLUID)
    state = dom.build(fluid, seed=seed, field=field, flow_init="inner")
    corners = np.array([dom.bc_lo, dom.bc_hi])
    v_flow = float(np.abs(field(corners)).max())
    sim = vr.Simulation(state, fluid, dt=dt, seed=seed, v_flow=v_flow)
    sim.add(VelocityImposition(field, dom, period=n_u))
    core = FlowFieldSampler(
        dom, field, bin_size=bin_size, period=1, start_step=transient,
        block_samples=block_samples,
    )  # fmt: skip
    bc = FlowFieldSampler(
        dom, field, bin_size=bin_size, period=1, region="bc", start_step=transient,
        block_samples=block_samples,
    )  # fmt: skip
    sim.add(core)
    sim.add(bc)
    t0 = time.perf_counter()
    sim.run(n_steps)
    wall = time.perf_counter() - t0
    L = field.gradient
    fit = core.fit_gradient()
    out = {
        "flow": flow,
        "placement": placement,
        "dim": dim,
        "n_particles": state.n,
        "dt": sim.dt,
        "N_u": n_u,
        "n_steps": n_steps,
        "transient": transient,
        "wall_s": wall,
        "core": core.summary(),
        "bc_check": bc_velocity_check(bc),
        "bc_kT": bc.temperature(),
        "gradient_rel_error": float(np.linalg.norm(fit["L"] - L) / np.linalg.norm(L)),
        "L_target": L,
        "counts": dom.counts(sim.state.pos),
    }
    print(f"\n[flow-bc] {json.dumps(out, default=lambda a: np.asarray(a).tolist())}")
    return out


def _check_common(res: dict, kT_tol: float | None) -> None:
    core = res["core"]
    check_below("core density max deviation", core["density_max_rel"], 0.05)
    if kT_tol is not None:
        check_below("core |kT - kT_in|/kT_in", abs(core["kT"] - 1.0), kT_tol)
    # the imposed velocity is recovered in Omega_bc (seed criterion)
    assert res["bc_check"]["ratio"] > 0.95


def _check_gradient(
    res: dict, max_tol: float, off_diagonal_resolution: float | None = None
) -> None:
    """Every component of the fitted core gradient within ``max_tol |L|`` of the
    imposed one, with its jackknife error times the Student-t 3-sigma quantile
    (blocks - 1 degrees of freedom) added.

    ``off_diagonal_resolution``: where given, the off-diagonal terms are checked
    for consistency with zero instead (within that quantile of their errors,
    the quantile times the error at most ``off_diagonal_resolution |L|``), for
    runs too short to resolve them to ``max_tol``.

    ``max_tol``: the documented tolerance relative to |L| (2 % at full
    precision). A "within" check, not a consistency check: the imposition
    has a small resolved systematic (the core extension rate ~0.3 % low at
    N_u = 1, the shear rate ~1 % low at N_u = 10, from the buffer's pressure
    and the relaxation between resets).
    """
    L = res["L_target"]
    fit = np.asarray(res["core"]["L_measured"])
    se = np.asarray(res["core"]["L_stderr"])
    scale = float(np.linalg.norm(L))
    n_sigma = t_sigma(int(res["core"]["l2_n_blocks"]) - 1)
    for i, j in np.ndindex(L.shape):
        est = MeanWithError(float(fit[i, j]), float(se[i, j]))
        if i != j and off_diagonal_resolution is not None:
            tol = off_diagonal_resolution * scale
            check_close(f"core L[{i}{j}]", est, 0.0, tol, n_sigma)
        else:
            tol = max_tol * scale
            check_within(f"core L[{i}{j}]", est, float(L[i, j]), tol, n_sigma)


def _check_systematic_l2(res: dict, bound: float = 5e-2) -> None:
    """The systematic part of the core L2 error (noise removed) below ``bound``.

    ``l2_systematic = sqrt(l2^2 - noise^2)``, the noise from the block scatter
    of the bin means (``FlowFieldSampler.error_stats``): the error that remains
    with infinitely many samples, the quantity the 5e-2 target bounds.
    """
    core = res["core"]
    print(
        f"\ncore L2 {core['l2_error']:.4f} = noise {core['l2_noise']:.4f} (+) "
        f"systematic {core['l2_systematic']:.4f}"
    )
    check_below("core L2 systematic", core["l2_systematic"], bound)


# -- CI versions (< ~60 s each) -------------------------------------------------


@pytest.mark.validation
@pytest.mark.parametrize(("flow", "n_u"), [("shear", 10), ("extension", 1)])
def test_2d_flow_core_field_ci(flow, n_u):
    """Core gradient within 6 % of |L| with its 3-sigma error (8-block
    jackknife, Student t); systematic L2 error <= 5e-2 (noise removed).

    16000 samples in 8 blocks of 2000 steps (1.5 time units: the slowest
    velocity mode of the core, ~sin(pi x / l_core), decays in ~1.2; shorter
    blocks are correlated and make both error estimates optimistic).
    """
    res = run_case(flow, n_steps=16500, n_u=n_u, block_samples=2000)
    _check_gradient(res, max_tol=0.06)
    _check_systematic_l2(res)
    _check_common(res, kT_tol=0.03)


@pytest.mark.validation
def test_2d_mixed_flow_core_field_ci():
    """gamma_x, gamma_y and eps_dot all non-zero (rotation included)."""
    res = run_case("mixed", n_steps=16500, n_u=1, block_samples=2000)
    _check_gradient(res, max_tol=0.06)
    _check_systematic_l2(res)
    _check_common(res, kT_tol=0.03)


@pytest.mark.validation
def test_2d_stagnation_free_extension_ci():
    """Planar extension about the outer corner of Omega_bc (seed Fig. 2)."""
    res = run_case(
        "extension", n_steps=8500, n_u=1, placement="outside", block_samples=1000
    )
    _check_gradient(res, max_tol=0.06)
    _check_systematic_l2(res)
    _check_common(res, kT_tol=0.03)


@pytest.mark.validation
def test_3d_uniaxial_extension_runs_stably_ci():
    """Tiny 3D box (l = 2h, l_bc = h, l_0 = h/2; 8000 particles), 120 steps.

    Stability, density and temperature only (bins of h: 8 core bins of 64
    particles): with m = 0.008 the thermal speed is 11 per component, so the
    core field of 100 samples is noise (its error is reported, not bounded;
    see the slow version).
    """
    res = run_case(
        "uniaxial", 120, n_u=1, dim=3, l=2 * H, l_bc=H, l_0=0.5 * H, transient=20,
        bin_size=H,
    )  # fmt: skip
    check_below("3D core density max deviation", res["core"]["density_max_rel"], 0.05)
    check_below("3D core |kT - 1|", abs(res["core"]["kT"] - 1.0), 0.05)


# -- long versions (by hand) ----------------------------------------------------


@pytest.mark.validation
@pytest.mark.slow
@pytest.mark.parametrize(
    ("flow", "n_u"), [("shear", 10), ("shear", 1), ("extension", 1), ("mixed", 1)]
)
def test_2d_flow_l2_error_slow(flow, n_u):
    """The target bound: core L2 error <= 5e-2 (bins 0.5h), density <= 5 %."""
    # shear has the smallest |v_bar| (one component): 40000 steps gave
    # 0.045 +- 0.004, too close to the bound; 60000 steps gave L2 ~0.035 but
    # the fitted L_xy to only +-0.0045, so that |dev| + 3.29 sem of 0.0055 and
    # 0.0082 deviations came to 0.020 and 0.023 against the 2 % bound (the
    # slow-tier record, docs/validation.md); 140000 steps resolve it to ~0.003
    n_steps = 140000 if flow == "shear" else 40000
    res = run_case(flow, n_steps, n_u=n_u, transient=1000, block_samples=2000)
    check_below("core L2 error", res["core"]["l2_error"], 5e-2)
    _check_systematic_l2(res)
    _check_gradient(res, max_tol=0.02)
    _check_common(res, kT_tol=0.03)


@pytest.mark.validation
@pytest.mark.slow
def test_3d_uniaxial_extension_slow():
    """3D l = 4h, l_bc = 2h, l_0 = h (64000 particles, ~55 min on one core),
    8 jackknife blocks of 500 steps (Student t, 7 degrees of freedom): stable;
    the three extension rates L_kk within 5 % of |L| with their 3-sigma
    errors added; the six off-diagonal terms consistent with zero at 3 sigma,
    resolved to 15 % of |L|.

    The core's slowest velocity mode decays in ~(l / pi)^2 / nu = 0.35 time
    units (~550 steps), so blocks of 500 steps are the shortest that are
    roughly independent. The off-diagonal terms are the noisy ones (a core of
    h: sem ~0.02 each against ~0.004 for the diagonal); bounding them to 5 %
    of |L| at 3 sigma would take ~3x the run. Recorded (docs/validation.md,
    "The slow tier"): L_xx = 0.976 +- 0.003, L_yy = -0.491 +- 0.005, L_zz =
    -0.484 +- 0.005 for (1, -0.5, -0.5), the core's extension rate 2.4 % low.
    """
    res = run_case(
        "uniaxial", 4300, n_u=1, dim=3, l=4 * H, l_0=H, transient=300,
        block_samples=500,
    )  # fmt: skip
    print(f"\n3D gradient relative error (norm) {res['gradient_rel_error']:.4f}")
    check_below("3D core density max deviation", res["core"]["density_max_rel"], 0.05)
    _check_gradient(res, max_tol=0.05, off_diagonal_resolution=0.15)
