"""Calibration of a boundary-condition set-up: the velocity update period
``N_u`` from the decay of an imposed profile, and the imposition quality in
the shell (``vrheo.flow.calibrate``; docs/theory.md section 8)."""

from __future__ import annotations

import math
import warnings
from typing import Any

from ..io.schema import ExperimentConfig
from ..simulation.simulation import Simulation
from .build import box_state
from .core import Experiment


def calibrate(
    cfg: ExperimentConfig,
    decay_steps: int = 200,
    bc_steps: int = 1000,
    v_max: float | None = None,
) -> dict[str, Any]:
    """The velocity-decay and l_bc checks of ``vrheo.flow.calibrate``.

    1. Velocity decay: the experiment's fluid in a plain periodic box of the
       same size; a reverse-Poiseuille profile of amplitude ``v_max`` (default
       ``min(2 sqrt(kT/m), 0.1 c)``) is imposed on every particle and left
       to relax for ``decay_steps``; ``N_u`` is the largest period for which
       the remaining amplitude stays >= 0.95.
    2. Imposition quality (boundary flows only): the experiment with its
       imposition runs ``bc_steps`` steps and the velocity in Omega_bc is
       compared with the target, the seed's ``<|v|> > 0.95 |v_bar|``.

    Returns a dict with ``decay`` (steps, ratio, N_u, relaxation time) and
    ``bc`` (the check's numbers, or None).
    """
    from ..flow import calibrate as cal
    from ..flow.metrics import FlowFieldSampler

    exp = Experiment(cfg)
    st = box_state(cfg, exp.fluid)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = Simulation(
            st, exp.fluid, dt=exp.sim.dt, seed=cfg.run.seed, force_dt=cfg.run.force_dt
        )
    # above the thermal speed, below Ma = 0.1 (decay rates are amplitude-free)
    v_th = math.sqrt(max(exp.fluid.kT, 0.0) / float(st.mass[0]))
    v0 = v_max if v_max is not None else min(2.0 * v_th, 0.1 * exp.fluid.c)
    if not v0 > 0:
        v0 = 0.1 * exp.fluid.c
    field = cal.reverse_poiseuille(v0, float(sim.L[1]), cfg.geometry.dim)
    dec = cal.velocity_decay(sim, field, decay_steps, sample_every=1)
    out: dict[str, Any] = {
        "decay": {
            "v_max": v0,
            "steps": dec.steps.tolist(),
            "ratio": dec.ratio.tolist(),
            "N_u": dec.update_period(0.95),
            "relaxation_time": dec.relaxation_time(),
        },
        "bc": None,
    }
    if exp.domain is not None and exp.field is not None:
        sampler = FlowFieldSampler(
            exp.domain,
            exp.field,
            region="bc",
            period=cfg.measurement.sample_every,
            start_step=bc_steps // 4,
        )
        exp.sim.add(sampler)
        exp.sim.run(bc_steps)
        out["bc"] = {"l_bc": cfg.geometry.l_bc, **cal.bc_velocity_check(sampler)}
    return out
