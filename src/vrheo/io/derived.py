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
