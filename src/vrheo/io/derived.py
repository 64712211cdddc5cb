"""The numbers an experiment config implies, computed without running.

One function each, called by the input checks (:mod:`vrheo.io.config`),
``vrheo check`` and the experiment build alike, so that what ``vrheo check``
prints is what the run uses: in particular the automatic time step is chosen
once (:func:`time_step`) and ``derive(cfg).dt`` is the run's ``dt``. The
formulas themselves live in the physics layers (``vrheo.flow.fields``,
``vrheo.flow.domain``, ``vrheo.integrate.timestep``, ``vrheo.polymers``);
this module only feeds them a config.

Dimensionless numbers (docs/theory.md sections 6, 11): with ``U`` the largest
imposed speed over the imposed region and ``l`` the core edge,
``Re = rho0 U l / eta``, ``Ma = U / c``, ``Pe = h^(D-1) U eta / kT``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..geometry.box import Box
from ..geometry.lattice import lattice_positions
from ..integrate.timestep import TimeStepLimits, choose_time_step, time_step_limits

if TYPE_CHECKING:
    from ..flow.domain import FlowDomain
    from .schema import ExperimentConfig


@dataclass(frozen=True)
class Derived:
    """Numbers implied by a config, computed without running."""

    dim: int
    h: float
    dx: float
    mass: float
    box_lengths: list[float]
    core_lengths: list[float]
    n_particles: int
    region_counts: dict[str, float] | None
    dt: float
    dt_recommended: float
    dt_stability: float
    n_steps: int
    simulated_time: float
    gradient: list[list[float]]
    U: float
    Re: float
    Ma: float
    Pe: float
    chains: dict[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (for JSON and printing)."""
        return asdict(self)


def time_step_limits_of(cfg: ExperimentConfig) -> TimeStepLimits:
    """The time-step limits of the config's fluid at its largest flow speed
    (particle mass ``rho0 dx^D``; docs/theory.md section 6)."""
    fl = cfg.fluid
    return time_step_limits(
        cfg.h, fl.c, fl.eta, fl.rho0, fl.kT, cfg.mass, cfg.max_flow_speed()
    )


def time_step(cfg: ExperimentConfig) -> float:
    """The run's time step: ``run.dt``, or the recommended step of
    :func:`time_step_limits_of` (``run.dt = "auto"``)."""
    return choose_time_step(cfg.run.dt, time_step_limits_of(cfg))


def lattice_count(cfg: ExperimentConfig) -> int:
    """Number of particles of the initial lattice of the whole box."""
    box = Box(tuple(cfg.box_lengths))
    return int(lattice_positions(box, cfg.geometry.dx, cfg.geometry.lattice).shape[0])


def chain_counts(cfg: ExperimentConfig, n_particles: int) -> dict[str, Any] | None:
    """Chains, beads, solvent particles and bonds of ``[fluid.chains]``.

    Counts from ``vrheo.polymers.chain_count`` and the FENE parameters with
    their defaults from ``vrheo.polymers.fene_parameters`` (``k = 25
    kT/lambda_max^2``, ``lambda_max = 1.5 h``). None without chains.
    """
    ch = cfg.fluid.chains
    if ch is None:
        return None
    from ..polymers import chain_count, fene_parameters

    n_chains = chain_count(n_particles, ch.N, ch.phi_p)
    k, lam = fene_parameters(cfg.h, cfg.fluid.kT, ch.k, ch.lambda_max)
    beads = n_chains * ch.N
    return {
        "N": ch.N,
        "phi_p": ch.phi_p,
        "n_chains": int(n_chains),
        "n_chain_beads": int(beads),
        "n_solvent": int(n_particles - beads),
        "n_bonds": int(n_chains * (ch.N - 1)),
        "k": float(k),
        "lambda_max": float(lam),
    }


def flow_domain(cfg: ExperimentConfig) -> FlowDomain | None:
    """The ``FlowDomain`` (core, shell, buffer) of a boundary-driven flow, else
    None (no shell: ``geometry.l_bc = 0``)."""
    g = cfg.geometry
    if g.l_bc <= 0:
        return None
    from ..flow.domain import FlowDomain

    l = cfg.core_lengths
    return FlowDomain(l if len(set(l)) > 1 else float(l[0]), g.l_bc, g.l_0, g.dx, g.dim)


def derive(cfg: ExperimentConfig) -> Derived:
    """Particle counts, time step and its limits, Re, Ma, Pe of a config."""
    g, fl = cfg.geometry, cfg.fluid
    box = Box(tuple(cfg.box_lengths))
    pos = lattice_positions(box, g.dx, g.lattice)
    n = pos.shape[0]
    mass = fl.rho0 * box.volume / n
    U = cfg.max_flow_speed()
    lim = time_step_limits_of(cfg)
    dt = choose_time_step(cfg.run.dt, lim)
    n_steps = cfg.n_steps(dt)
    domain = flow_domain(cfg)
    counts = domain.counts(pos) if domain is not None else None
    l_core = float(np.min(cfg.core_lengths))
    return Derived(
        dim=g.dim,
        h=cfg.h,
        dx=g.dx,
        mass=mass,
        box_lengths=cfg.box_lengths.tolist(),
        core_lengths=cfg.core_lengths.tolist(),
        n_particles=n,
        region_counts=counts,
        dt=dt,
        dt_recommended=lim.recommended,
        dt_stability=lim.stability,
        n_steps=n_steps,
        simulated_time=n_steps * dt,
        gradient=cfg.gradient_tensor().tolist(),
        U=U,
        Re=fl.rho0 * U * l_core / fl.eta,
        Ma=U / fl.c,
        Pe=(cfg.h ** (g.dim - 1) * U * fl.eta / fl.kT) if fl.kT > 0 else math.inf,
        chains=chain_counts(cfg, n),
    )


def protocol_amplitude(cfg: ExperimentConfig, n_steps: int, dt: float):
    """The protocol's amplitude ``a(t)`` (``vrheo.flow.protocol``), or None for
    the steady default (docs/theory.md section 12). ``n_steps`` and ``dt`` give
    the default ``t_stop`` of a cessation (half the run)."""
    from ..flow import protocol as pr
    from .schema import CREEP_BOUND

    p = cfg.protocol
    if p.kind == "steady":
        return None
    if p.kind == "startup":
        return pr.StartUp(p.t_start or 0.0)
    if p.kind == "cessation":
        return pr.Cessation(p.t_stop if p.t_stop is not None else 0.5 * n_steps * dt)
    if p.kind == "step":
        assert p.strain is not None and p.pulse is not None  # the checks
        return pr.StepPulse(cfg.amplitude_scale(), p.pulse, p.t_start or 0.0)
    if p.kind == "oscillatory":
        assert p.omega is not None  # the checks
        return pr.Oscillation(p.omega, cfg.amplitude_scale())
    return pr.Controlled(1.0, CREEP_BOUND)


def creep_response_time(cfg: ExperimentConfig) -> float:
    """The creep controller's ``tau_c``: ``protocol.response_time`` or the
    slowest momentum-diffusion time ``l^2/(pi^2 nu)`` of the driven length
    ``l`` (the core edge; the box edge y for Lees-Edwards), ``nu = eta/rho0``
    (0.78 for the paper fluid and a 4.8 core: well above the ~0.03 a
    Newtonian core stress needs to follow the rate; set it above the
    relaxation time of a viscoelastic fluid)."""
    p = cfg.protocol
    if p.response_time is not None:
        return float(p.response_time)
    if cfg.flow.method == "lees_edwards":
        ell = float(cfg.box_lengths[1])
    else:
        ell = float(np.min(cfg.core_lengths))
    nu = cfg.fluid.eta / cfg.fluid.rho0
    return ell * ell / (math.pi**2 * nu)


def protocol_numbers(cfg: ExperimentConfig, dt: float, n_steps: int) -> dict[str, Any]:
    """What the protocol implies (for ``vrheo check`` and results.json):
    the main rate at full amplitude, the peak amplitude, the strain amplitude
    and period (oscillatory), the pulse in steps (step), the shear-wave
    penetration depth ``delta = sqrt(2 nu / omega)`` against the core edge,
    the creep controller's times."""
    p = cfg.protocol
    r0 = cfg.main_rate()
    out: dict[str, Any] = {"kind": p.kind, "drive": p.drive, "main_rate": r0}
    out["amplitude_max"] = abs(cfg.amplitude_scale())
    nu = cfg.fluid.eta / cfg.fluid.rho0
    if p.kind == "oscillatory" and p.omega is not None:
        s = cfg.amplitude_scale()
        out["omega"] = p.omega
        out["period"] = 2.0 * math.pi / p.omega
        out["steps_per_cycle"] = out["period"] / dt
        out["cycles"] = n_steps * dt / out["period"]
        out["strain_amplitude"] = abs(s * r0) / p.omega if r0 else None
        out["penetration_depth"] = math.sqrt(2.0 * nu / p.omega)
        out["penetration_over_core"] = out["penetration_depth"] / float(
            np.min(cfg.core_lengths)
        )
    if p.kind == "step" and p.pulse is not None:
        out["pulse_steps"] = p.pulse / dt
        out["pulse_rate"] = abs(cfg.amplitude_scale() * (r0 or 0.0))
    if p.kind == "creep":
        tc = creep_response_time(cfg)
        out["response_time"] = tc
        out["filter_time"] = 0.25 * tc
        out["settling_time"] = 3.0 * tc
    return out
