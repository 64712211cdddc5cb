"""Building an experiment: config -> fluid, particles, chains, walls, flow.

Each function does one part of the build and is called by
:class:`vrheo.experiment.Experiment` in a fixed order (the order fixes the
random numbers, so it is part of the bitwise reproducibility of a run).
Configuration objects stop here: the engine only sees numbers and arrays.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError
from ..flow.domain import FlowDomain
from ..geometry.box import Box
from ..geometry.lattice import lattice_positions, maxwell_boltzmann
from ..io.derived import flow_domain
from ..io.schema import ExperimentConfig
from ..physics.fluid import SDPDFluid
from ..simulation.simulation import Simulation
from ..state import State

if TYPE_CHECKING:
    from ..flow.fields import VelocityField
    from ..flow.imposition import VelocityImposition
    from ..flow.protocol import Amplitude
    from ..flow.walls import Wall
    from ..io.initial_state import Frame
    from ..polymers import FENEBonds

AXES = {"x": 0, "y": 1, "z": 2}
#: keys of vrheo.polymers errors -> keys of [fluid.chains]
_CHAIN_KEYS = {"N_chain": "N", "n_chains": "phi_p", "phi_p": "phi_p"}


#: environment variable: the default thread count of a run (local Dask
#: workers get 1, so that n workers use n cores)
THREADS_ENV = "VRHEO_THREADS"


def set_threads(threads: int | None) -> int:
    """Numba threads for this run: ``threads`` (capped by NUMBA_NUM_THREADS,
    with a warning), else ``$VRHEO_THREADS``, else all of them."""
    import os

    import numba

    cap = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    if threads is None:
        threads = int(os.environ.get(THREADS_ENV, cap))
    n = int(threads)
    if n > cap:
        warnings.warn(
            f"run.threads = {n} exceeds NUMBA_NUM_THREADS = {cap}; using {cap}",
            stacklevel=3,
        )
        n = cap
    numba.set_num_threads(n)
    return n


def build_fluid(cfg: ExperimentConfig) -> SDPDFluid:
    """The SDPD fluid of ``[fluid]`` (docs/theory.md sections 2-5)."""
    fl = cfg.fluid
    return SDPDFluid(
        dim=cfg.geometry.dim,
        h=cfg.h,
        rho0=fl.rho0,
        c=fl.c,
        eta=fl.eta,
        kT=fl.kT,
        pb=fl.pb,
        zeta=fl.zeta,
        noise=fl.noise,
    )


def initial_frame(cfg: ExperimentConfig) -> Frame | None:
    """The GSD frame of ``run.initial_state`` (None: start on a lattice)."""
    if cfg.run.initial_state is None:
        return None
    from ..io.initial_state import read_frame

    return read_frame(cfg.run.initial_state, cfg.run.initial_frame)


def box_state(cfg: ExperimentConfig, fluid: SDPDFluid) -> State:
    """A lattice (or the frame of ``run.initial_state``) filling the whole
    periodic box, with thermal velocities at ``kT`` (or the frame's)."""
    g = cfg.geometry
    box = Box(tuple(cfg.box_lengths))
    fr = initial_frame(cfg)
    pos = lattice_positions(box, g.dx, g.lattice) if fr is None else fr.pos
    n = pos.shape[0]
    mass = fluid.rho0 * box.volume / n
    if fr is not None and fr.vel is not None:
        vel = fr.vel.copy()
    else:
        vel = maxwell_boltzmann(n, g.dim, fluid.kT, mass, cfg.run.seed)
    return State(box, pos, vel, mass=mass)


def place_chains(
    cfg: ExperimentConfig, state: State, fluid: SDPDFluid, n_chains: int
) -> FENEBonds | None:
    """Place the FENE chains of ``[fluid.chains]`` on a fresh lattice state
    (chain beads get typeid 1, the same SDPD physics); None without chains."""
    ch = cfg.fluid.chains
    if ch is None:
        return None
    from ..polymers import place_on_state

    try:
        return place_on_state(
            state,
            cfg.geometry.dx,
            ch.N,
            n_chains,
            cfg.run.seed,
            h=cfg.h,
            kT=fluid.kT,
            k=ch.k,
            lambda_max=ch.lambda_max,
        )
    except ConfigError as exc:
        key = _CHAIN_KEYS.get(exc.key, exc.key)
        raise ConfigError(f"fluid.chains.{key}", exc.value, exc.allowed) from None


def target_field(cfg: ExperimentConfig, domain: FlowDomain) -> VelocityField:
    """The imposed field: a gridded ``field_file`` over the outer box of the
    shell, corner ``nodal_velocities``, or the linear field
    ``v_bar = v_c + L (x - x_c)`` of the preset (docs/theory.md section 8)."""
    from ..flow.fields import GridField, LinearFlow, NodalField, node_bounds

    flow = cfg.flow
    D = cfg.geometry.dim
    if flow.field_file is not None:
        from ..io.config import load_field_file

        values = load_field_file(flow.field_file, D)
        return GridField(values, domain.bc_lo[:D], domain.bc_hi[:D])
    if flow.nodal_velocities is not None:
        corners = np.asarray(flow.nodal_velocities, dtype=np.float64)
        lo, hi = node_bounds(domain, flow.nodes)
        return NodalField(corners.reshape((2,) * D + (D,)), lo[:D], hi[:D])
    xc = np.zeros(3)
    xc[:D] = cfg.flow_center()
    vc = np.zeros(3)
    if flow.v_c is not None:
        vc[:D] = flow.v_c
    return LinearFlow(cfg.gradient_tensor(), xc[:D], vc[:D], dim=D)


def boundary_flow(
    cfg: ExperimentConfig,
    fluid: SDPDFluid,
    amplitude: Amplitude | None = None,
    target: Callable[[VelocityField], VelocityField] | None = None,
) -> tuple[FlowDomain, VelocityField, State, VelocityImposition]:
    """``(domain, field, state, imposition)`` of the arbitrary-flow boundary
    condition: the core / shell / buffer box filled with the field's initial
    velocities, and the imposition every ``N_u`` steps in the shell. With a
    protocol's ``amplitude`` the field is ``a(t) v_bar`` (a ``ClockedField``,
    initially ``a(0) v_bar``; bind its clock to the simulation). ``target``
    replaces the flow table's field by ``target(field)`` (a coupled micro
    cell's ``GradientSchedule``)."""
    from ..flow.imposition import VelocityImposition

    g, flow = cfg.geometry, cfg.flow
    domain = flow_domain(cfg)
    if domain is None:
        raise ConfigError("geometry.l_bc", g.l_bc, "> 0 for a boundary flow")
    field = target_field(cfg, domain)
    if amplitude is not None:
        from ..flow.protocol import ClockedField

        field = ClockedField(field, amplitude)
    if target is not None:
        field = target(field)
    fr = initial_frame(cfg)
    state = domain.build(
        fluid, cfg.run.seed, lattice=g.lattice, field=field, flow_init="inner",
        positions=None if fr is None else fr.pos,
        velocities=None if fr is None else fr.vel,
    )  # fmt: skip
    imposition = VelocityImposition(
        field,
        domain,
        period=flow.N_u,
        keep_peculiar=flow.keep_peculiar,
        buffer_kT=flow.buffer_kT,
        check_div=False,
        chain_mode=flow.chain_imposition,
    )
    return domain, field, state, imposition


def mark_tracer(sim: Simulation, center: np.ndarray, radius: float) -> None:
    """Type 1 for the particles within ``radius`` of ``center`` (a droplet of
    the same fluid: only the label differs)."""
    st = sim.state
    D = st.dim
    d = st.pos[:, :D] - center[:D]
    L = sim.L[:D]
    d -= L * np.round(d / L)
    inside = (d**2).sum(axis=1) < radius * radius
    if not inside.any():
        raise ConfigError(
            "measurement.tracer_radius",
            radius,
            "a radius that holds at least one particle",
        )
    st.typeid[inside] = 1


def _wall_list(cfg: ExperimentConfig) -> list[Wall]:
    """The ``Wall`` objects of ``geometry.walls``."""
    from ..flow.walls import BoxRegion, HalfSpace, Slab, Wall

    g = cfg.geometry
    walls = []
    for k, w in enumerate(g.walls):
        axis = AXES[w.axis]
        if axis >= g.dim:
            raise ConfigError(
                f"geometry.walls[{k}].axis", w.axis, f"an axis of {g.dim}D"
            )
        region: Slab | HalfSpace | BoxRegion
        if w.kind == "half_space":
            assert w.position is not None  # the schema completes the wall
            region = HalfSpace(axis, w.position, w.side)
            walls.append(Wall(region, tuple(w.velocity), f"geometry.walls[{k}]"))
            continue
        assert w.lo is not None and w.hi is not None  # the schema completes it
        if w.kind == "slab":
            region = Slab(axis, w.lo[0], w.hi[0])
        else:
            if len(w.lo) != g.dim:
                raise ConfigError(
                    f"geometry.walls[{k}].lo",
                    w.lo,
                    f"{g.dim} values (one per axis)",
                )
            region = BoxRegion(tuple(w.lo), tuple(w.hi))
        walls.append(Wall(region, tuple(w.velocity), f"geometry.walls[{k}]"))
    return walls


def freeze_walls(cfg: ExperimentConfig, sim: Simulation) -> list[Wall]:
    """Freeze the walls of ``geometry.walls`` after a free-fluid run and add
    their bounce-back; the experiment's clock starts afterwards."""
    if not cfg.geometry.walls:
        return []
    from ..flow.walls import WallReflection
    from ..flow.walls import freeze_walls as freeze

    walls = _wall_list(cfg)
    # the wall run is preparation. It draws its noise from a derived seed, so
    # that restarting the step counter does not replay the same random numbers.
    seed = sim.seed
    sim.seed = (seed + 0x5EED_0F_3A11) % 2**63
    try:
        freeze(sim, walls, equilibrate_steps=cfg.geometry.wall_equilibration)
    finally:
        sim.seed = seed
    sim.state.step = 0
    sim.state.time = 0.0
    sim.add(WallReflection(walls))
    return walls


def body_force(cfg: ExperimentConfig) -> Any:
    """The force operation of ``[body_force]`` (None without one):
    ``BodyForce`` (uniform, on every fluid particle) or
    ``ReversePoiseuilleForce`` (+g below half the period, -g above)."""
    bf = cfg.body_force
    if bf is None:
        return None
    if bf.kind == "uniform":
        from ..flow.walls import BodyForce

        return BodyForce((bf.g, 0.0, 0.0))
    from ..flow.poiseuille import ReversePoiseuilleForce

    return ReversePoiseuilleForce(bf.g)


def measured_region(
    cfg: ExperimentConfig, domain: FlowDomain | None
) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of the measured region: the core less
    ``measurement.core_margin`` on every side for a boundary flow, else the
    whole box."""
    D = cfg.geometry.dim
    if domain is not None:
        lo, hi = domain.core_lo.copy(), domain.core_hi.copy()
        margin = cfg.measurement.core_margin
        lo[:D] += margin
        hi[:D] -= margin
        if D == 2:
            lo[2], hi[2] = 0.0, 1.0
        return lo, hi
    lo = np.zeros(3)
    hi = np.ones(3)
    hi[:D] = cfg.box_lengths
    return lo, hi
