"""Validation of the multiscale coupling (docs/theory.md section 13): the
start-up of a body-force-driven channel whose stress comes from vrheo micro
cells of the Newtonian paper fluid (rho0 = 1, dx = 0.2, eta = 3, c = 80,
kT = 1; the Quickstart cell: core 6h, shell 2h, buffer 2h, 3136 particles),
against the analytic start-up series and the steady Poiseuille profile for
the fluid's own viscosity, ``FLUID_ETA_OVER_INPUT`` = 1.041 +- 0.010 times the
input (boundary-free shear waves, ``test_viscosity_equilibrium``).

The channel (``examples/hmm_channel.py``): H = 10, g = 2.5 (wall shear rate
about 4), 8 faces, macro dt = 0.2, every cell a warm copy of one relaxed cell.

* CI: the cells answer through a ``NewtonianTable`` calibrated with 8 calls
  (at shear rates 2 and 4); then the same cells, live, at the macro solution's
  steady gradients must agree with the table (chi-square).
* slow: every face a live cell at every macro step (1440 calls); the steady
  centre-line velocity against Poiseuille (target 3 %), the start-up against
  the series (target 5 % of the centre-line velocity).

CI set: ``pytest -m "validation and not slow" tests/physics/test_coupling.py -s``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.stats import chi2

from vrheo.coupling import MicroCell, shear_gradient
from vrheo.coupling.study import ChannelSpec, analyse_channel, run_channel_hmm
from vrheo.measure.statistics import MeanWithError

from .checks import FLUID_ETA_OVER_INPUT, check_below, check_close
from .checks import seed as run_seed

ETA = 3.0
ETA_FLUID = FLUID_ETA_OVER_INPUT.mean * ETA
REL_FLUID = FLUID_ETA_OVER_INPUT.sem / FLUID_ETA_OVER_INPUT.mean


def cell(seed: int) -> MicroCell:
    """The cell of examples/hmm_channel.py (reference shear rate 4)."""
    return MicroCell.from_parts(
        fluid={"rho0": 1.0, "c": 80.0, "eta": ETA, "kT": 1.0, "h_over_dx": 4.0},
        geometry={"dim": 2, "l": [4.8], "l_bc": 1.6, "l_0": 1.6, "dx": 0.2},
        flow={"preset": "simple_shear", "gamma_dot": 4.0, "N_u": 10},
        run={"seed": seed, "threads": 1},
        measurement={"sample_every": 5, "bins": 1},
    )


def centre_against_fluid(ana: dict, rel_extra: float = 0.0) -> MeanWithError:
    """u_c / u_c(Poiseuille, eta_fluid) with its error (the run's, an extra
    relative error, and none from the reference: that goes in ``expected``)."""
    r = ana["centre_ratio"]
    return MeanWithError(r, math.hypot(ana["centre_ratio_error"], r * rel_extra))


@pytest.mark.validation
def test_hmm_channel_through_a_calibrated_newtonian_table_ci():
    spec = ChannelSpec(
        seed=run_seed(101), relax=0.1, table_tolerance=0.03, table_entries=8,
        calibrate_rates=(2.0, 4.0), calibrate_duration=1.0, calibrate_calls=4,
    )  # fmt: skip
    template = cell(run_seed(100))
    run = run_channel_hmm(template, spec)
    eta, sem = run["table"]["eta"]
    assert run["micro_calls"] == 0  # every face answered by the table
    check_close(
        "HMM table eta/eta_in", MeanWithError(eta / ETA, sem / ETA),
        FLUID_ETA_OVER_INPUT, max_tol=0.05,
    )  # fmt: skip
    ana = analyse_channel(run, ETA_FLUID)
    check_close(
        "HMM (table) steady u_c / Poiseuille(eta_fluid)",
        centre_against_fluid(ana, sem / eta), MeanWithError(1.0, REL_FLUID),
        max_tol=0.05,
    )  # fmt: skip
    check_below("HMM (table) start-up max |u_c - series| / u_c",
                ana["startup_max_deviation"], 0.05)  # fmt: skip
    # the live cells at the macro solution's steady gradients agree with the table
    rates = np.diff(run["history"]["u"][-1]) / (spec.H / spec.n_faces)
    z = []
    for j, rate in enumerate(rates):
        c = template.warm_copy(run_seed(200) + j)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = c.advance(shear_gradient(rate, 2), 0.5, discard=0.02)
        want = eta * rate
        z.append((r.stress[0, 1] - want) / math.hypot(r.stress_error[0, 1], sem * rate))
    stat = float(np.sum(np.square(z)))
    print(f"\n[check] live cells vs table: z = {np.round(z, 2)}, chi2 = {stat:.2f}")
    check_below("live cells vs table chi2 (8 dof, p = 0.0027)", stat,
                float(chi2.isf(0.0027, len(z))))  # fmt: skip


@pytest.mark.validation
@pytest.mark.slow
def test_hmm_channel_with_live_cells_matches_poiseuille_and_the_series():
    spec = ChannelSpec(seed=run_seed(111))
    run = run_channel_hmm(cell(run_seed(110)), spec)
    ana = analyse_channel(run, ETA_FLUID)
    print(
        f"\n{run['micro_calls']} calls, {run['cell_seconds']:.0f} cell-s; "
        f"centre n_eff {ana['centre_n_eff']:.1f}"
    )
    check_close(
        "HMM (live) steady u_c / Poiseuille(eta_fluid)",
        centre_against_fluid(ana), MeanWithError(1.0, REL_FLUID), max_tol=0.05,
    )  # fmt: skip
    check_below("HMM (live) |u_c / Poiseuille - 1|", abs(ana["centre_ratio"] - 1), 0.03)
    check_below("HMM (live) start-up max |u_c - series| / u_c",
                ana["startup_max_deviation"], 0.05)  # fmt: skip


def _example(name: str):
    """An example script as a module (the slow tests run its set-up)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.validation
@pytest.mark.slow
def test_hmm_melt_channel_agrees_with_the_direct_particle_simulation(tmp_path):
    """examples/hmm_melt_channel.py: 8 time-consistent tetramer-melt cells
    against 4 direct reverse-Poiseuille replicas (about 50 min on one core)."""
    ex = _example("hmm_melt_channel")
    ex.part_hmm(tmp_path, quick=False)
    ex.part_direct(tmp_path, quick=False, replicas=4)
    r = ex.compare(tmp_path)
    print(
        f"\nHMM {r['hmm_cell_seconds']:.0f} cell-s ({r['hmm_micro_calls']} calls), "
        f"direct {sum(r['direct_cpu_seconds']):.0f} s (4 replicas)"
    )
    check_close(
        "melt HMM / direct steady centre-line velocity",
        MeanWithError(r["ratio"], r["ratio_error"]), 1.0, max_tol=0.06,
    )  # fmt: skip
    check_below("melt HMM start-up rms |u_c - direct| / u_c",
                r["startup_rms_deviation"], 0.05)  # fmt: skip
