"""Experiment: a validated config turned into a running, measured simulation.

``Experiment(cfg)`` builds the box, the particles, the fluid, the
``Simulation`` and the operations (flow imposition, sampling, trajectory),
then :meth:`Experiment.run_to` advances it in chunks (for progress display and
checkpoints), and :meth:`Experiment.results` returns every reported quantity
with its standard error. Configuration objects stop here: the engine only
sees numbers and arrays (style guide, "configuration never reaches kernels").

The measurement state (time series, profile sums) lives in plain NumPy arrays
that go into the checkpoint next to ``Simulation.state_dict()``, so a resumed
run reproduces the uninterrupted one bitwise (same seed, same thread count).

Derived quantities (physics.md section 11 item 13, section 6): with ``U`` the
largest imposed speed over the imposed region and ``l`` the core edge,
``Re = rho0 U l / eta``, ``Ma = U / c``, ``Pe = h^(D-1) U eta / kT``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .errors import ConfigError
from .geometry.box import Box
from .geometry.lattice import lattice_positions, maxwell_boltzmann
from .integrate.timestep import time_step_limits
from .io.config import ExperimentConfig, chain_counts, resolve_dt
from .measure.stress import (
    PART_BONDED,
    PART_NAMES,
    PART_RANDOM,
    BinGrid,
    ik_stress_sums,
)
from .measure.thermo import kinetic_temperature
from .physics.fluid import SDPDFluid
from .simulation.simulation import Simulation
from .simulation.state import State

AXES = {"x": 0, "y": 1, "z": 2}
#: keys of vrheo.polymers errors -> keys of [fluid.chains]
_CHAIN_KEYS = {"N_chain": "N", "n_chains": "phi_p", "phi_p": "phi_p"}


# -- derived quantities ------------------------------------------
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


def _flow_domain(cfg: ExperimentConfig):
    """The flow package's FlowDomain for a boundary-driven flow, else None."""
    g = cfg.geometry
    if g.l_bc <= 0:
        return None
    try:
        from .flow.domain import FlowDomain
    except ImportError:  # the flow package is not there yet
        return None
    l = cfg.core_lengths
    return FlowDomain(l if len(set(l)) > 1 else float(l[0]), g.l_bc, g.l_0, g.dx, g.dim)


def derive(cfg: ExperimentConfig) -> Derived:
    """Particle counts, time-step limits, Re, Ma, Pe of a config."""
    g, fl = cfg.geometry, cfg.fluid
    box = Box(tuple(cfg.box_lengths))
    pos = lattice_positions(box, g.dx, g.lattice)
    n = pos.shape[0]
    mass = fl.rho0 * box.volume / n
    U = cfg.max_flow_speed()
    lim = time_step_limits(cfg.h, fl.c, fl.eta, fl.rho0, fl.kT, mass, U)
    dt = cfg.run.dt if isinstance(cfg.run.dt, float) else lim.recommended
    n_steps = cfg.n_steps(dt)
    domain = _flow_domain(cfg)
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


# -- statistics ------------------------------------------
def mean_and_error(x: np.ndarray) -> tuple[float, float, float]:
    """Mean, standard error and statistical inefficiency g of a time series.

    ``se = sqrt(g Var / N)`` with ``g = 1 + 2 tau`` (pymbar, through
    ``vrheo.measure.statistics.mean_with_error``; no equilibration detection:
    the configured equilibration steps are already discarded).
    """
    from .measure.statistics import mean_with_error

    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    m = mean_with_error(x, equilibrate=False)
    return m.mean, m.sem, m.g


_COMPONENTS = {
    2: [(a, b) for a in range(2) for b in range(2)],
    3: [(a, b) for a in range(3) for b in range(3)],
}


def _cname(a: int, b: int) -> str:
    return f"sigma_{'xyz'[a]}{'xyz'[b]}"


# -- the measurement recorder ------------------------------------------
class Recorder:
    """Post-step sampler of the scalar time series, profiles and velocity map.

    Every ``period`` steps it records, over the measured region (the core
    for a boundary-driven flow, else the whole box): the kinetic temperature
    of the peculiar velocities ``v - v_bar(r)``, the mean mass density, the
    mean Tait pressure and the region's IK stress tensor (physics.md 7,
    ``vrheo.measure.stress.ik_stress_sums``: one pair pass gives the slab
    stresses and, summed, the region stress). The random-force virial is left
    out of the reported stress unless ``random_stress``: it has zero mean
    and, at the paper's parameters, ~12x the standard deviation of all other
    parts together.

    After the equilibration steps it also accumulates the slab profiles
    across ``profile_axis`` (number and mass density, velocity, peculiar
    temperature, stress by part) and a velocity map of the region on bins of
    edge ~``map_bin`` (counts and momenta), from which the measured velocity
    gradient and the relative L2 error against the target field follow.
    """

    def __init__(
        self,
        period: int,
        start: int,
        dim: int,
        region: tuple[np.ndarray, np.ndarray],
        bins: int,
        axis: int,
        streaming: Callable[[np.ndarray], np.ndarray] | None,
        map_bin: float,
        random_stress: bool = False,
        tracer: bool = False,
        tracer_center: np.ndarray | None = None,
        box_lengths: np.ndarray | None = None,
        snapshot_every: int = 0,
        bonded: Callable[[Simulation], tuple] | None = None,
        chains: Any = None,
    ) -> None:
        self.period = int(period)
        self.bonded = bonded
        self.chains = chains
        self.random_stress = bool(random_stress)
        self.start = int(start)
        self.dim = dim
        self.lo, self.hi = (np.asarray(r, dtype=np.float64) for r in region)
        self.axis = axis
        self.nbins = int(bins)
        self.streaming = streaming
        self.columns = self.column_names(dim)
        self.rows: list[list[float]] = []
        self.grid: BinGrid | None = None
        nb = self.nbins
        self.prof_count = np.zeros(nb)
        self.prof_mass = np.zeros(nb)
        self.prof_mom = np.zeros((nb, 3))
        self.prof_ke = np.zeros(nb)
        self.prof_stress = np.zeros((nb, len(PART_NAMES), 3, 3))
        self.prof_samples = 0
        ext = self.hi[:dim] - self.lo[:dim]
        self.map_shape = np.maximum(1, np.rint(ext / map_bin)).astype(np.int64)
        n_map = int(np.prod(self.map_shape))
        self.map_count = np.zeros(n_map)
        self.map_mass = np.zeros(n_map)
        self.map_mom = np.zeros((n_map, 3))
        self.tracer = bool(tracer)
        self.tracer_center = (
            np.zeros(3) if tracer_center is None else np.array(tracer_center, float)
        )
        self.box_L = np.ones(3) if box_lengths is None else np.asarray(box_lengths)
        self.snapshot_every = int(snapshot_every)
        self.tracer_snapshots: list[np.ndarray] = []
        self.tracer_snapshot_steps: list[int] = []
        if self.tracer:
            self.columns += ["tracer_D", "tracer_angle", "tracer_a", "tracer_b"]
        if self.chains is not None:
            self.columns += self.chain_columns(dim) + self.bond_columns(dim)

    @staticmethod
    def chain_columns(dim: int) -> list[str]:
        """Chain-statistics columns (NaN in a sample without a chain inside)."""
        rr = [f"chain_RR_{'xyz'[a]}{'xyz'[b]}" for a, b in _COMPONENTS[dim] if a <= b]
        return ["chain_R2", "chain_Rg2", "chain_theta", *rr]

    @staticmethod
    def bond_columns(dim: int) -> list[str]:
        """IK stress of the bond forces alone (``PART_BONDED``) over the
        measured region: the chains' own contribution to sigma."""
        return ["bond_" + _cname(a, b) for a, b in _COMPONENTS[dim] if a <= b]

    @staticmethod
    def column_names(dim: int) -> list[str]:
        """Time-series columns."""
        return ["step", "time", "kT", "rho", "p_eos"] + [
            _cname(a, b) for a, b in _COMPONENTS[dim]
        ]

    def attach(self, sim: Simulation) -> None:
        """Bin grid over the measured region, ``bins`` slabs along ``axis``."""
        bins = [1, 1, 1][: self.dim]
        bins[self.axis] = self.nbins
        self.grid = BinGrid(sim.L, self.dim, (self.lo, self.hi), bins)

    def _mask(self, pos: np.ndarray) -> np.ndarray:
        D = self.dim
        return np.all((pos[:, :D] >= self.lo[:D]) & (pos[:, :D] < self.hi[:D]), axis=1)

    def __call__(self, sim: Simulation) -> None:
        """Record the sample of the current completed step."""
        st = sim.state
        D = self.dim
        mob = (st.frozen == 0) & self._mask(st.pos)
        vbar = self.streaming(st.pos) if self.streaming is not None else None
        kT = kinetic_temperature(st.vel, st.mass, D, mob, vbar)
        rho = float(np.mean(st.mass[mob] * st.d[mob])) if mob.any() else math.nan
        p_eos = float(np.mean(st.p[mob])) if mob.any() else math.nan
        # (nb, parts, 3, 3); the bond virial enters PART_BONDED
        sums = ik_stress_sums(sim, self.grid, self.streaming, self.bonded)
        parts = -sums.sum(axis=0) / self.grid.volume  # (parts, 3, 3)
        sigma = parts.sum(axis=0)
        if not self.random_stress:
            sigma = sigma - parts[PART_RANDOM]
        row = [float(st.step), st.time, kT, rho, p_eos] + [
            sigma[a, b] for a, b in _COMPONENTS[D]
        ]
        if self.tracer:
            row += self._tracer_shape(st)
        if self.chains is not None:
            row += self._chain_sample(sim)
            row += [parts[PART_BONDED, a, b] for a, b in _COMPONENTS[D] if a <= b]
        self.rows.append(row)
        if st.step <= self.start:
            return
        # slab profiles (after equilibration)
        ax = self.axis
        w = (self.hi[ax] - self.lo[ax]) / self.nbins
        k = np.floor((st.pos[mob, ax] - self.lo[ax]) / w).astype(np.int64)
        k = np.clip(k, 0, self.nbins - 1)
        m = st.mass[mob]
        v = st.vel[mob]
        vpec = v - vbar[mob] if vbar is not None else v
        nb = self.nbins
        self.prof_count += np.bincount(k, minlength=nb)
        self.prof_mass += np.bincount(k, weights=m, minlength=nb)
        for c in range(3):
            self.prof_mom[:, c] += np.bincount(k, weights=m * v[:, c], minlength=nb)
        ke = (m[:, None] * vpec[:, :D] ** 2).sum(axis=1)
        self.prof_ke += np.bincount(k, weights=ke, minlength=nb)
        self.prof_stress += -sums / self.grid.bin_volume
        self.prof_samples += 1
        # velocity map
        rel = (st.pos[mob, :D] - self.lo[:D]) / (self.hi[:D] - self.lo[:D])
        ijk = np.clip((rel * self.map_shape).astype(np.int64), 0, self.map_shape - 1)
        flat = np.ravel_multi_index(tuple(ijk.T), tuple(self.map_shape))
        n_map = self.map_count.size
        self.map_count += np.bincount(flat, minlength=n_map)
        self.map_mass += np.bincount(flat, weights=m, minlength=n_map)
        for c in range(3):
            self.map_mom[:, c] += np.bincount(
                flat, weights=m * v[:, c], minlength=n_map
            )

    def _chain_sample(self, sim: Simulation) -> list[float]:
        """``<R^2>, <Rg^2>, <theta>, <R R>`` of this sample (``ChainSampler``
        over the chains whose centre is in the measured region)."""
        cs = self.chains
        n0 = cs.n_samples
        cs(sim)
        n_rr = len(self.chain_columns(self.dim)) - 3
        if cs.n_samples == n0:  # no chain centre inside the region
            return [math.nan] * (3 + n_rr)
        RR = cs.RR[-1]
        rr = [RR[a, b] for a, b in _COMPONENTS[self.dim] if a <= b]
        return [cs.R2[-1], cs.Rg2[-1], cs.theta[-1], *rr]

    def _tracer_positions(self, st) -> np.ndarray:
        """(n_tracer, D) tracer positions about their centre, tag order.

        Minimum image about the previous centre (the droplet stays compact
        compared with the box), the centre then updated to the new mean.
        """
        D = self.dim
        sel = st.typeid == 1
        order = np.argsort(st.tag[sel])
        x = st.pos[sel][order, :D]
        L = self.box_L[:D]
        d = x - self.tracer_center[:D]
        d -= L * np.round(d / L)
        shift = d.mean(axis=0)
        self.tracer_center[:D] = (self.tracer_center[:D] + shift) % L
        return d - shift

    def _tracer_shape(self, st) -> list[float]:
        """Deformation of the tracer region from its gyration tensor.

        ``G = <dr dr^T>``; for a uniform ellipse the semi-axes are
        ``a = 2 sqrt(g_1)``, ``b = 2 sqrt(g_2)`` (largest two eigenvalues) and the
        deformation is ``D = (a - b)/(a + b)`` (Taylor); ``angle`` is the
        orientation of the long axis to x [rad]. In planar extension about the
        stagnation point a material circle gives ``D = tanh(eps_dot t)``.
        """
        d = self._tracer_positions(st)
        if self.snapshot_every and st.step % self.snapshot_every == 0:
            self.tracer_snapshots.append(d.copy())
            self.tracer_snapshot_steps.append(int(st.step))
        G = d.T @ d / max(d.shape[0], 1)
        w, V = np.linalg.eigh(G)
        g1, g2 = max(w[-1], 0.0), max(w[-2], 0.0)
        a, b = 2.0 * math.sqrt(g1), 2.0 * math.sqrt(g2)
        angle = math.atan2(V[1, -1], V[0, -1])
        angle = (angle + math.pi / 2) % math.pi - math.pi / 2
        return [(a - b) / (a + b) if a + b > 0 else 0.0, angle, a, b]

    # -- access ------------------------------------------
    def series(self) -> dict[str, np.ndarray]:
        """Time series columns (all samples, equilibration included)."""
        arr = np.array(self.rows, dtype=np.float64).reshape(-1, len(self.columns))
        return {c: arr[:, i] for i, c in enumerate(self.columns)}

    def production(self) -> dict[str, np.ndarray]:
        """Time series after the equilibration steps."""
        s = self.series()
        keep = s["step"] > self.start
        return {k: v[keep] for k, v in s.items()}

    def stress_series(self, part: str = "") -> np.ndarray:
        """(n, 3, 3) region stress of the production samples; ``part="bond_"``:
        the bond-force part alone (runs with chains)."""
        prod = self.production()
        n = prod["step"].size
        out = np.zeros((n, 3, 3))
        for a, b in _COMPONENTS[self.dim]:
            c = _cname(min(a, b), max(a, b)) if part else _cname(a, b)
            out[:, a, b] = prod[part + c]
        return out

    def map_centres(self) -> np.ndarray:
        """(K, 3) centres of the velocity-map bins (C order of ``map_shape``)."""
        D = self.dim
        edges = [
            np.linspace(self.lo[a], self.hi[a], self.map_shape[a] + 1) for a in range(D)
        ]
        mids = [0.5 * (e[1:] + e[:-1]) for e in edges]
        grids = np.meshgrid(*mids, indexing="ij")
        out = np.zeros((int(np.prod(self.map_shape)), 3))
        for a in range(D):
            out[:, a] = grids[a].ravel()
        return out

    def map_velocity(self) -> np.ndarray:
        """(K, 3) time-mean velocity per map bin (NaN where empty)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.map_mom / self.map_mass[:, None]

    def profiles(self) -> dict[str, np.ndarray]:
        """Time-averaged profiles across the axis (after equilibration)."""
        nb = self.nbins
        ax = self.axis
        edges = np.linspace(self.lo[ax], self.hi[ax], nb + 1)
        ns = max(self.prof_samples, 1)
        vol = self.grid.bin_volume if self.grid is not None else math.nan
        with np.errstate(invalid="ignore", divide="ignore"):
            cnt = np.where(self.prof_count > 0, self.prof_count, np.nan)
            mass = np.where(self.prof_mass > 0, self.prof_mass, np.nan)
            out = {
                "bin_edges": edges,
                "bin_centres": 0.5 * (edges[1:] + edges[:-1]),
                "number_density": self.prof_count / ns / vol,
                "mass_density": self.prof_mass / ns / vol,
                "velocity": self.prof_mom / mass[:, None],
                "kT": self.prof_ke / (self.dim * cnt),
                "stress": self.prof_stress / ns,
                "stress_total": self._total(self.prof_stress / ns),
                "map/centres": self.map_centres(),
                "map/shape": self.map_shape,
                "map/count": self.map_count,
                "map/velocity": self.map_velocity(),
            }
        if self.tracer and self.tracer_snapshots:
            out["tracer/snapshots"] = np.array(self.tracer_snapshots)
            out["tracer/steps"] = np.array(self.tracer_snapshot_steps)
        if self.streaming is not None:
            pts = np.zeros((nb, 3))
            pts[:, : self.dim] = 0.5 * (self.lo[: self.dim] + self.hi[: self.dim])
            pts[:, ax] = out["bin_centres"]
            out["target_velocity"] = self.streaming(pts)
            out["map/target_velocity"] = self.streaming(out["map/centres"])
        return out

    def _total(self, parts: np.ndarray) -> np.ndarray:
        """Sum over the parts (axis 1), less the random virial unless asked."""
        tot = parts.sum(axis=1)
        if not self.random_stress:
            tot = tot - parts[:, PART_RANDOM]
        return tot

    _ARRAYS = (
        "prof_count",
        "prof_mass",
        "prof_mom",
        "prof_ke",
        "prof_stress",
        "map_count",
        "map_mass",
        "map_mom",
    )

    def state_dict(self) -> dict[str, np.ndarray]:
        """Arrays of the measurement state (for checkpoints)."""
        d = {
            "meas/rows": np.array(self.rows, dtype=np.float64).reshape(
                -1, len(self.columns)
            ),
            "meas/prof_samples": np.array(self.prof_samples, dtype=np.int64),
        }
        d.update({f"meas/{k}": getattr(self, k) for k in self._ARRAYS})
        if self.tracer:
            d["meas/tracer_center"] = self.tracer_center.copy()
            d["meas/tracer_snapshot_steps"] = np.array(
                self.tracer_snapshot_steps, dtype=np.int64
            )
            d["meas/tracer_snapshots"] = (
                np.array(self.tracer_snapshots)
                if self.tracer_snapshots
                else np.zeros((0, 0, self.dim))
            )
        if self.chains is not None:
            d.update(self.chains.state_dict("meas/chains/"))
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.rows = [list(r) for r in np.asarray(d["meas/rows"]).tolist()]
        for name in self._ARRAYS:
            setattr(self, name, np.array(d[f"meas/{name}"], dtype=np.float64))
        self.prof_samples = int(d["meas/prof_samples"])
        if self.tracer:
            self.tracer_center = np.array(d["meas/tracer_center"], dtype=np.float64)
            self.tracer_snapshot_steps = [
                int(x) for x in np.asarray(d["meas/tracer_snapshot_steps"])
            ]
            self.tracer_snapshots = list(np.asarray(d["meas/tracer_snapshots"]))
        if self.chains is not None:
            self.chains.load_state_dict(d, "meas/chains/")


class TrajectoryOp:
    """Post-step operation appending a GSD frame every ``period`` steps."""

    def __init__(self, writer, period: int) -> None:
        self.writer = writer
        self.period = int(period)

    def __call__(self, sim: Simulation) -> None:
        """Write the frame."""
        self.writer.append(sim.state)


# -- the experiment ------------------------------------------
@dataclass
class Progress:
    """What a progress display shows."""

    step: int
    end: int
    elapsed: float
    steps_per_s: float
    estimate: tuple[str, float, float] | None = None
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def remaining_s(self) -> float:
        """Estimated remaining wall time [s]."""
        return (
            (self.end - self.step) / self.steps_per_s if self.steps_per_s else math.nan
        )


def _set_threads(threads: int | None) -> int:
    import numba

    cap = int(numba.config.NUMBA_NUM_THREADS)
    n = cap if threads is None else int(threads)
    if n > cap:
        warnings.warn(
            f"run.threads = {n} exceeds NUMBA_NUM_THREADS = {cap}; using {cap}",
            stacklevel=3,
        )
        n = cap
    numba.set_num_threads(n)
    return n


class Experiment:
    """A runnable experiment built from an :class:`ExperimentConfig`.

    Flow set-ups (``cfg.flow``):

    * ``preset = "none"``: a periodic box at equilibrium (the whole box is
      measured);
    * ``method = "lees_edwards"`` (simple shear only): sliding periodic images,
      ``vrheo.flow.lees_edwards.LeesEdwardsSimulation`` (whole box measured);
    * ``method = "boundary"`` (the virtual rheometer, physics.md 8): the
      ``FlowDomain`` core / Omega_bc / buffer box, the target field
      ``v_bar = v_c + L (x - x_c)`` (or the gridded ``field_file`` over the
      outer box of Omega_bc) imposed in Omega_bc every ``N_u`` steps by
      ``VelocityImposition``; the core is measured.

    Args:
        cfg: the validated config.
        run_dir: folder for the trajectory (None: no trajectory is written).

    Raises:
        ConfigError: the engine refused a value (e.g. a dt above the limit).
    """

    def __init__(self, cfg: ExperimentConfig, run_dir=None) -> None:
        self.cfg = cfg
        self.derived = derive(cfg)
        self.threads = _set_threads(cfg.run.threads)
        g, fl = cfg.geometry, cfg.fluid
        self.fluid = SDPDFluid(
            dim=g.dim,
            h=cfg.h,
            rho0=fl.rho0,
            c=fl.c,
            eta=fl.eta,
            kT=fl.kT,
            pb=fl.pb,
            zeta=fl.zeta,
            noise=fl.noise,
        )
        self.domain = None
        self.field = None
        self.bonds = None  # vrheo.polymers.FENEBonds of [fluid.chains]
        self.streaming: Callable[[np.ndarray], np.ndarray] | None = None
        self.user_field = (
            cfg.flow.field_file is not None or cfg.flow.nodal_velocities is not None
        )
        self.L = np.zeros((3, 3))
        self.L[: g.dim, : g.dim] = cfg.gradient_tensor()
        imposition = None
        sim_kw = {
            "dt": resolve_dt(cfg),
            "seed": cfg.run.seed,
            "v_flow": self.derived.U,
            "force_dt": cfg.run.force_dt,
        }
        with warnings.catch_warnings():
            # the config layer already warned (dt, divergence), with the reason
            warnings.simplefilter("ignore")
            if cfg.flow.preset == "none" and not self.user_field:
                self.sim = Simulation(
                    self._chained(self._box_state()), self.fluid, **sim_kw
                )
            elif cfg.flow.method == "lees_edwards":
                from .flow.lees_edwards import LeesEdwardsSimulation

                self.sim = LeesEdwardsSimulation(
                    self._chained(self._box_state()), self.fluid, cfg.flow.gamma_dot,
                    add_profile=True, **sim_kw,
                )  # fmt: skip
                self.streaming = self.sim.streaming_velocity
            else:
                state, imposition = self._boundary_flow()
                self.sim = Simulation(self._chained(state), self.fluid, **sim_kw)
        if self.bonds is not None:
            self.sim.add(self.bonds)  # right after the SDPD pair forces
        lo, hi = self._measured_region()
        m = cfg.measurement
        self.chains = None
        if self.bonds is not None:
            from .measure.chains import ChainSampler

            ch = cfg.fluid.chains
            n_dir = np.zeros(3)
            n_dir[: len(ch.direction)] = ch.direction
            self.chains = ChainSampler(
                self.bonds.chain_tags,
                period=m.sample_every,
                direction=n_dir,
                r2_reference=ch.R2_reference,
                lambda_max=self.bonds.lambda_max,
                # boundary flows: the chains whose centre is in the core
                region=(lo, hi) if self.domain is not None else None,
                histogram_start=m.equilibration,
            )
        tracer_c = np.zeros(3)
        if m.tracer_radius is not None:
            tracer_c[: g.dim] = (
                m.tracer_center if m.tracer_center is not None else cfg.box_lengths / 2
            )
            self._mark_tracer(tracer_c, m.tracer_radius)
        self.recorder = Recorder(
            m.sample_every,
            m.equilibration,
            g.dim,
            (lo, hi),
            m.bins,
            AXES[m.profile_axis],
            self.streaming,
            map_bin=0.5 * cfg.h,
            random_stress=m.random_stress,
            tracer=m.tracer_radius is not None,
            tracer_center=tracer_c,
            box_lengths=self.sim.L,
            snapshot_every=max(m.sample_every, self.derived.n_steps // 6)
            // m.sample_every
            * m.sample_every,
            bonded=None if self.bonds is None else self.bonds.pair_forces,
            chains=self.chains,
        )
        self.walls = self._freeze_walls()
        # sample before the imposition resets Omega_bc (the core is untouched)
        self.sim.add(self.recorder)
        if imposition is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.sim.add(imposition)
        self.n_steps = self.derived.n_steps
        self.trajectory = None
        if run_dir is not None and cfg.output.trajectory_every > 0:
            from .io.outputs import TRAJECTORY_NAME, TrajectoryWriter

            self.trajectory = TrajectoryWriter(
                run_dir / TRAJECTORY_NAME,
                g.dim,
                cfg.box_lengths,
                bonds=None if self.bonds is None else self.bonds.bonds,
            )
            self.sim.add(TrajectoryOp(self.trajectory, cfg.output.trajectory_every))
        self.wall_time = 0.0
        self.steps_timed = 0

    @classmethod
    def from_file(cls, path, run_dir=None) -> Experiment:
        """Load, validate and build an experiment file (the Python API).

        >>> exp = Experiment.from_file("examples/simple_shear.toml")  # doctest: +SKIP
        >>> exp.run_to(2000); exp.results()["eta_s_over_eta"]      # doctest: +SKIP
        """
        from .io.config import load_experiment

        return cls(load_experiment(path), run_dir=run_dir)

    # -- building ------------------------------------------
    def _mark_tracer(self, center: np.ndarray, radius: float) -> None:
        """Type 1 for the particles within ``radius`` of ``center`` (a droplet of
        the same fluid: only the label differs)."""
        st = self.sim.state
        D = st.dim
        d = st.pos[:, :D] - center[:D]
        L = self.sim.L[:D]
        d -= L * np.round(d / L)
        inside = (d**2).sum(axis=1) < radius * radius
        if not inside.any():
            raise ConfigError(
                "measurement.tracer_radius",
                radius,
                "a radius that holds at least one particle",
            )
        st.typeid[inside] = 1

    def _chained(self, state: State) -> State:
        """Place the FENE chains of ``[fluid.chains]`` on a fresh lattice state
        (sets ``self.bonds``; chain beads get typeid 1, the same SDPD physics)."""
        ch = self.cfg.fluid.chains
        if ch is None:
            return state
        from .polymers import place_on_state

        try:
            self.bonds = place_on_state(
                state,
                self.cfg.geometry.dx,
                ch.N,
                self.derived.chains["n_chains"],
                self.cfg.run.seed,
                h=self.cfg.h,
                kT=self.fluid.kT,
                k=ch.k,
                lambda_max=ch.lambda_max,
            )
        except ConfigError as exc:
            key = _CHAIN_KEYS.get(exc.key, exc.key)
            raise ConfigError(f"fluid.chains.{key}", exc.value, exc.allowed) from None
        return state

    def chain_summary(self) -> dict[str, Any] | None:
        """Counts, FENE parameters, histograms (production samples) and the
        conformation tensor of the chains, for results.json (None: no chains)."""
        if self.chains is None:
            return None
        cs = self.chains
        eq = self.cfg.measurement.equilibration
        out: dict[str, Any] = dict(self.derived.chains)
        out["direction"] = cs.direction.tolist()
        out["region"] = "core" if cs.region is not None else "box"
        b, pb = cs.bond_length_distribution()
        t, pt = cs.theta_distribution()
        n_hist = sum(1 for st in cs.steps if st > eq)
        out["bond_length_histogram"] = {
            "bin_centres": b.tolist(),
            "density": pb.tolist(),
            "counts": cs.bond_hist.tolist(),
            "outside": int(cs.bond_outside),
            "n_samples": n_hist,
        }
        out["theta_histogram"] = {
            "bin_centres": t.tolist(),
            "density": pt.tolist(),
            "counts": cs.theta_hist.tolist(),
            "n_samples": n_hist,
        }
        prod = [rr for rr, st in zip(cs.RR, cs.steps, strict=True) if st > eq]
        if prod:
            out["conformation_tensor"] = np.mean(np.array(prod), axis=0).tolist()
        return out

    def _freeze_walls(self) -> list:
        """Freeze the walls of ``geometry.walls`` after a free-fluid run."""
        g = self.cfg.geometry
        if not g.walls:
            return []
        from .flow.walls import (
            BoxRegion,
            HalfSpace,
            Slab,
            Wall,
            WallReflection,
            freeze_walls,
        )

        walls = []
        for k, w in enumerate(g.walls):
            axis = AXES[w.axis]
            if axis >= g.dim:
                raise ConfigError(
                    f"geometry.walls[{k}].axis", w.axis, f"an axis of {g.dim}D"
                )
            if w.kind == "slab":
                region = Slab(axis, w.lo[0], w.hi[0])
            elif w.kind == "half_space":
                region = HalfSpace(axis, w.position, w.side)
            else:
                if len(w.lo) != g.dim:
                    raise ConfigError(
                        f"geometry.walls[{k}].lo",
                        w.lo,
                        f"{g.dim} values (one per axis)",
                    )
                region = BoxRegion(tuple(w.lo), tuple(w.hi))
            walls.append(Wall(region, tuple(w.velocity), f"geometry.walls[{k}]"))
        # the wall run is preparation: the experiment's clock starts afterwards.
        # It draws its noise from a derived seed, so that restarting the step
        # counter does not replay the same random numbers.
        seed = self.sim.seed
        self.sim.seed = (seed + 0x5EED_0F_3A11) % 2**63
        try:
            freeze_walls(self.sim, walls, equilibrate_steps=g.wall_equilibration)
        finally:
            self.sim.seed = seed
        self.sim.state.step = 0
        self.sim.state.time = 0.0
        self.sim.add(WallReflection(walls))
        return walls

    def _box_state(self) -> State:
        cfg = self.cfg
        g = cfg.geometry
        box = Box(tuple(cfg.box_lengths))
        pos = lattice_positions(box, g.dx, g.lattice)
        n = pos.shape[0]
        mass = self.fluid.rho0 * box.volume / n
        vel = maxwell_boltzmann(n, g.dim, self.fluid.kT, mass, cfg.run.seed)
        return State(box, pos, vel, mass=mass)

    def _boundary_flow(self):
        """(state, imposition) of the arbitrary-flow boundary condition."""
        cfg = self.cfg
        flow, g = cfg.flow, cfg.geometry
        try:
            from .flow.fields import GridField, LinearFlow
            from .flow.imposition import VelocityImposition
        except ImportError:
            raise ConfigError(
                "flow.method", "boundary",
                "'lees_edwards' (simple shear): the boundary-condition flow "
                "(vrheo.flow.imposition) is not available in this build",
            ) from None  # fmt: skip
        domain = _flow_domain(cfg)
        if domain is None:
            raise ConfigError("geometry.l_bc", g.l_bc, "> 0 for a boundary flow")
        self.domain = domain
        D = g.dim
        if flow.field_file is not None:
            from .io.config import load_field_file

            values = load_field_file(flow.field_file, D)
            field = GridField(values, domain.bc_lo[:D], domain.bc_hi[:D])
        elif flow.nodal_velocities is not None:
            from .flow.fields import NodalField, node_bounds

            corners = np.asarray(flow.nodal_velocities, dtype=np.float64)
            lo, hi = node_bounds(domain, flow.nodes)
            field = NodalField(corners.reshape((2,) * D + (D,)), lo[:D], hi[:D])
        else:
            xc = np.zeros(3)
            xc[:D] = cfg.flow_center()
            vc = np.zeros(3)
            if flow.v_c is not None:
                vc[:D] = flow.v_c
            field = LinearFlow(cfg.gradient_tensor(), xc[:D], vc[:D], dim=D)
        self.field = field
        self.streaming = field.evaluate
        state = domain.build(
            self.fluid, cfg.run.seed, lattice=g.lattice, field=field, flow_init="inner"
        )
        imposition = VelocityImposition(
            field,
            domain,
            period=flow.N_u,
            keep_peculiar=flow.keep_peculiar,
            buffer_kT=flow.buffer_kT,
            check_div=False,
        )
        return state, imposition

    def _measured_region(self) -> tuple[np.ndarray, np.ndarray]:
        if self.domain is not None:
            lo, hi = self.domain.core_lo.copy(), self.domain.core_hi.copy()
            D = self.cfg.geometry.dim
            margin = self.cfg.measurement.core_margin
            lo[:D] += margin
            hi[:D] -= margin
            if D == 2:
                lo[2], hi[2] = 0.0, 1.0
            return lo, hi
        lo = np.zeros(3)
        hi = np.ones(3)
        hi[: self.cfg.geometry.dim] = self.cfg.box_lengths
        return lo, hi

    # -- running ------------------------------------------
    @property
    def step(self) -> int:
        """Completed steps."""
        return self.sim.state.step

    def run_to(
        self,
        end: int | None = None,
        progress: Callable[[Progress], None] | None = None,
        checkpoint: Callable[[Experiment], None] | None = None,
        progress_interval: float = 0.5,
    ) -> None:
        """Advance to step ``end`` (default: the configured length).

        Calls ``checkpoint(self)`` after every multiple of
        ``run.checkpoint_every`` and ``progress(Progress)`` about every
        ``progress_interval`` seconds. Chunking does not change the
        trajectory: operations fire on ``step % period``.
        """
        end = self.n_steps if end is None else int(end)
        every = self.cfg.run.checkpoint_every
        chunk = 10
        t_start = time.perf_counter()
        last_report = t_start
        while self.step < end:
            target = min(end, self.step + chunk)
            if every:
                target = min(target, (self.step // every + 1) * every)
            n = target - self.step
            t0 = time.perf_counter()
            self.sim.run(n)
            dt_wall = time.perf_counter() - t0
            self.wall_time += dt_wall
            self.steps_timed += n
            # aim at a chunk of ~progress_interval seconds
            rate = n / dt_wall if dt_wall > 0 else 1e6
            chunk = int(min(max(1, rate * progress_interval), 100_000))
            if every and self.step % every == 0 and checkpoint is not None:
                checkpoint(self)
            now = time.perf_counter()
            if progress is not None and (
                now - last_report >= progress_interval or self.step >= end
            ):
                last_report = now
                progress(
                    Progress(
                        step=self.step,
                        end=end,
                        elapsed=now - t_start,
                        steps_per_s=self.steps_timed / max(self.wall_time, 1e-12),
                        estimate=self.main_estimate(),
                    )
                )

    # -- results ------------------------------------------
    def main_quantity(self) -> tuple[str, str]:
        """(name, unit) of the headline quantity of this experiment."""
        preset = self.cfg.flow.preset
        return {
            "none": ("kT", "energy"),
            "simple_shear": ("eta_s_over_eta", "1"),
            "planar_extension": ("trouton_input", "1"),
            "uniaxial_extension": ("trouton_input", "1"),
            "mixed": ("eta_principal_over_eta", "1"),
            "user": ("velocity_l2_error", "1"),
        }[preset if not self.user_field else "user"]

    def main_estimate(self) -> tuple[str, float, float] | None:
        """The headline quantity's current mean and error, or None (no data)."""
        name, _ = self.main_quantity()
        try:
            res = self.results(include_performance=False)
        except Exception:  # too few samples for the statistics yet
            return None
        if name not in res or not math.isfinite(res[name]["value"]):
            return None
        return name, res[name]["value"], res[name]["error"]

    def results(self, include_performance: bool = True) -> dict[str, Any]:
        """Every reported quantity: ``{name: {value, error, unit, n_eff, ...}}``.

        The statistics' warnings about too few uncorrelated samples are not
        repeated at every progress update: each result carries ``n_eff``
        (effectively independent samples, ``n / g``) instead; below 20 its
        error bar is unreliable (``vrheo.measure.statistics``).
        """
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return self._results(include_performance)

    def _results(self, include_performance: bool = True) -> dict[str, Any]:
        """Every reported quantity: ``{name: {value, error, unit, n_samples, ...}}``.

        Rheology (physics.md 7, ``vrheo.measure.rheology``) uses the imposed
        rates; the core's measured gradient (a linear fit of the velocity map,
        ``vrheo.flow.metrics.fit_linear_field``) is reported next to them.
        """
        prod = self.recorder.production()
        cfg = self.cfg
        D = cfg.geometry.dim
        eta = cfg.fluid.eta
        out: dict[str, Any] = {}

        def put(name: str, mwe, unit: str, doc: str) -> None:
            out[name] = {
                "value": float(mwe.mean),
                "error": float(mwe.sem),
                "unit": unit,
                "n_samples": int(mwe.n),
                "statistical_inefficiency": float(mwe.g),
                "n_eff": float(mwe.n_eff),
                "description": doc,
            }

        def put_series(name: str, series: np.ndarray, unit: str, doc: str) -> None:
            from .measure.statistics import mean_with_error

            put(name, mean_with_error(np.asarray(series), equilibrate=False), unit, doc)

        if prod["step"].size < 2:
            return out
        su = "force/length" if D == 2 else "force/length^2"
        vu = "mass/time" if D == 2 else "mass/(length time)"
        put_series(
            "kT",
            prod["kT"],
            "energy",
            "kinetic temperature of the peculiar velocities v - v_bar",
        )
        put_series("rho", prod["rho"], "mass/length^D", "mean mass density m d_i")
        put_series("p_eos", prod["p_eos"], su, "mean Tait pressure p_i")
        trace = sum(prod[_cname(a, a)] for a in range(D))
        put_series("pressure", -trace / D, su, "virial pressure -tr(sigma)/D")
        for a, b in _COMPONENTS[D]:
            if a <= b:
                put_series(
                    _cname(a, b),
                    prod[_cname(a, b)],
                    su,
                    f"IK stress {'xyz'[a]}{'xyz'[b]} of the measured region",
                )
        from .measure import rheology as rh

        S = self.recorder.stress_series()
        flow = cfg.flow
        preset = flow.preset if not self.user_field else "none"
        rates = rh.strain_rates(self.L)
        total = None  # the preset's viscosity, for the chains' part below
        if preset == "simple_shear":
            es = total = rh.shear_viscosity(S, flow.gamma_dot)
            put("eta_s", es, vu, "shear viscosity sigma_xy / gamma_dot")
            put(
                "eta_s_over_eta",
                es.scaled(1.0 / eta),
                "1",
                "measured shear viscosity over the input eta",
            )
            n1, n2 = rh.normal_stress_differences(S)
            put("N1", n1, su, "first normal stress difference sigma_xx - sigma_yy")
            put(
                "Psi1",
                n1.scaled(1.0 / flow.gamma_dot**2),
                f"{su}*time^2",
                "first normal stress coefficient N1 / gamma_dot^2",
            )
            if D == 3:
                put("N2", n2, su, "second normal stress difference sigma_yy - sigma_zz")
        elif preset == "planar_extension":
            eE = total = rh.planar_extensional_viscosity(S, flow.epsilon_dot)
            put(
                "eta_E",
                eE,
                vu,
                "planar extensional viscosity "
                "(sigma_xx - sigma_yy)/eps_dot (Newtonian 4 eta)",
            )
            put(
                "trouton_input",
                eE.scaled(1.0 / eta),
                "1",
                "eta_E / input eta (Newtonian 4)",
            )
            eP = rh.planar_extensional_viscosity(S, rates["lambda_E"], "principal")
            put("eta_E_principal", eP, vu, "(sigma_1 - sigma_2)/lambda_E")
        elif preset == "uniaxial_extension":
            eU = total = rh.uniaxial_extensional_viscosity(S, flow.epsilon_dot)
            put(
                "eta_U",
                eU,
                vu,
                "uniaxial extensional viscosity "
                "[sigma_xx - (sigma_yy + sigma_zz)/2]/eps_dot (Newtonian 3 eta)",
            )
            put(
                "trouton_input",
                eU.scaled(1.0 / eta),
                "1",
                "eta_U / input eta (Newtonian 3)",
            )
        elif preset == "mixed" and rates["lambda_E"] > 0:
            eP = rh.planar_extensional_viscosity(S, rates["lambda_E"], "principal")
            # sigma_1 - sigma_2 = 4 eta lambda_E for any 2D linear flow
            put(
                "eta_principal_over_eta",
                eP.scaled(0.25 / eta),
                "1",
                "(sigma_1 - sigma_2)/(4 lambda_E eta): 1 for a Newtonian fluid",
            )
            cmp_ = rh.newtonian_comparison(S, self.L, eta, D)
            for a in range(D):
                for b in range(a, D):
                    x = cmp_.measured[a, b]
                    put(
                        f"dev_{'xyz'[a]}{'xyz'[b]}",
                        x,
                        su,
                        f"deviatoric stress; Newtonian {cmp_.predicted[a, b]:.6g}",
                    )
        if self.recorder.tracer:
            full = self.recorder.series()
            out["tracer_D_final"] = {
                "value": float(full["tracer_D"][-1]),
                "error": float("nan"),
                "unit": "1",
                "n_samples": 1,
                "description": "deformation (a-b)/(a+b) of the tracer droplet at "
                "the last sample (planar extension: tanh(eps_dot t))",
            }
        if self.chains is not None:
            self._chain_results(prod, put_series)
            self._polymer_stress_results(preset, total, eta, put, su, vu)
        if self.domain is not None or self.streaming is not None:
            out.update(self._flow_metrics())
        if include_performance and self.steps_timed:
            rate = self.steps_timed / max(self.wall_time, 1e-12)
            out["performance"] = {
                "steps_per_s": rate,
                "particle_steps_per_s": rate * self.sim.state.n,
                "threads": self.threads,
                "wall_time_s": self.wall_time,
            }
        return out

    def _polymer_stress_results(
        self, preset: str, total, eta: float, put, su, vu
    ) -> None:
        """The chains' part of the rheology (paper Fig. 11b): the same
        quantities from the bond (FENE) stress alone, and the measured
        viscosity ``total`` (the preset's, already analysed) less the input
        SDPD viscosity (the solvent's)."""
        import dataclasses

        from .measure import rheology as rh

        Sb = self.recorder.stress_series("bond_")
        flow = self.cfg.flow

        def less(x, v: float):
            return dataclasses.replace(x, mean=x.mean - v)

        extension = {
            "planar_extension": ("eta_E", rh.planar_extensional_viscosity, 4),
            "uniaxial_extension": ("eta_U", rh.uniaxial_extensional_viscosity, 3),
        }

        if preset == "simple_shear":
            gd = flow.gamma_dot
            put(
                "eta_bonded",
                rh.shear_viscosity(Sb, gd),
                vu,
                "bond (FENE) part of the shear viscosity sigma^bond_xy / gamma_dot",
            )
            put(
                "eta_minus_eta_input",
                less(total, eta),
                vu,
                "polymer contribution eta_s - eta (input eta as the solvent's)",
            )
            put(
                "N1_bonded",
                rh.normal_stress_differences(Sb)[0],
                su,
                "bond part of N1, sigma^bond_xx - sigma^bond_yy",
            )
        elif preset in extension:
            name, viscosity, trouton = extension[preset]
            e = flow.epsilon_dot
            put(
                f"{name}_bonded",
                viscosity(Sb, e),
                vu,
                f"bond (FENE) part of {name}",
            )
            put(
                f"{name}_minus_{trouton}eta_input",
                less(total, trouton * eta),
                vu,
                f"polymer contribution {name} - {trouton} eta (Newtonian solvent)",
            )

    def _chain_results(self, prod: dict[str, np.ndarray], put_series) -> None:
        """Chain statistics of the production samples with standard errors
        (``vrheo.measure.chains``; samples without a chain in the measured
        region are skipped)."""
        ok = np.isfinite(prod["chain_R2"])
        if ok.sum() < 2:
            return
        where = "core" if self.domain is not None else "box"
        put_series(
            "chain_R2",
            prod["chain_R2"][ok],
            "length^2",
            f"mean squared end-to-end distance <R^2> of the chains ({where})",
        )
        ref = self.cfg.fluid.chains.R2_reference
        if ref is not None:
            put_series(
                "chain_R2_over_R2_0",
                prod["chain_R2"][ok] / ref,
                "1",
                f"chain stretch <R^2>/<R^2>_0 (<R^2>_0 = {ref:g} without flow)",
            )
        put_series(
            "chain_Rg2",
            prod["chain_Rg2"][ok],
            "length^2",
            "mean squared radius of gyration <Rg^2>",
        )
        iso = {2: "pi/4", 3: "1 rad"}[self.cfg.geometry.dim]
        put_series(
            "chain_theta",
            prod["chain_theta"][ok],
            "rad",
            "mean angle <theta> of the end-to-end vectors to the direction "
            f"{self.chains.direction.round(6).tolist()} (isotropic {iso})",
        )
        put_series(
            "chain_theta_deg",
            np.degrees(prod["chain_theta"][ok]),
            "deg",
            "<theta> in degrees",
        )
        D = self.cfg.geometry.dim
        for a, b in _COMPONENTS[D]:
            if a <= b:
                c = f"chain_RR_{'xyz'[a]}{'xyz'[b]}"
                put_series(
                    c,
                    prod[c][ok],
                    "length^2",
                    f"conformation tensor <R_{'xyz'[a]} R_{'xyz'[b]}>",
                )

    def _flow_metrics(self) -> dict[str, Any]:
        """Measured core gradient and relative L2 error of the velocity map."""
        from .flow.metrics import fit_linear_field

        rec = self.recorder
        D = self.cfg.geometry.dim
        ok = rec.map_count > 0
        if ok.sum() < D + 1:
            return {}
        v = rec.map_velocity()
        cen = rec.map_centres()
        G, _, _ = fit_linear_field(cen, np.nan_to_num(v), rec.map_count, D)
        target = self.streaming(cen)
        num = np.sqrt(np.sum((v[ok, :D] - target[ok, :D]) ** 2))
        den = np.sqrt(np.sum(target[ok, :D] ** 2))
        out: dict[str, Any] = {}
        for a in range(D):
            for b in range(D):
                if self.user_field or self.L[a, b] != 0 or (a, b) == (0, 1):
                    out[f"L_{'xyz'[a]}{'xyz'[b]}_measured"] = {
                        "value": float(G[a, b]),
                        "error": float("nan"),
                        "unit": "1/time",
                        "n_samples": int(rec.prof_samples),
                        "description": "core velocity gradient, linear fit of "
                        "the velocity map"
                        + ("" if self.user_field else f" (imposed {self.L[a, b]:.6g})"),
                    }
        if den > 0:
            out["velocity_l2_error"] = {
                "value": float(num / den),
                "error": float("nan"),
                "unit": "1",
                "n_samples": int(rec.prof_samples),
                "description": "||v - v_bar||_2 / ||v_bar||_2 over the map bins "
                "(edge ~h/2) of the measured region",
            }
        return out

    # -- restart ------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Simulation and measurement arrays (exact restart)."""
        d = {f"sim/{k}": v for k, v in self.sim.state_dict().items()}
        d.update(self.recorder.state_dict())
        if self.bonds is not None:  # the bond table (tags) is part of the state
            d["chains/bonds"] = self.bonds.bonds.copy()
            d["chains/chain_tags"] = self.bonds.chain_tags.copy()
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.sim.load_state_dict(
            {k[4:]: v for k, v in d.items() if k.startswith("sim/")}
        )
        self.recorder.load_state_dict(d)
        if self.bonds is not None:
            bonds = np.ascontiguousarray(d["chains/bonds"], dtype=np.int64)
            tags = np.ascontiguousarray(d["chains/chain_tags"], dtype=np.int64)
            if bonds.shape != self.bonds.bonds.shape:
                raise ConfigError(
                    "checkpoint.chains/bonds",
                    bonds.shape,
                    f"the bond table shape {self.bonds.bonds.shape} of this config",
                )
            self.bonds.bonds = bonds
            self.bonds.chain_tags = tags
            self.chains.chain_tags = tags


# -- run folders ------------------------------------------
class RunFolderError(Exception):
    """A run folder cannot be used (exists already, not a run, incomplete)."""


def _write_checkpoint(exp: Experiment, run_dir, config_text: str) -> None:
    from .io.checkpoint import save_checkpoint

    save_checkpoint(
        run_dir,
        exp.step,
        exp.state_dict(),
        config_text,
        keep=exp.cfg.output.keep_checkpoints,
    )
    # the partial outputs go with each checkpoint (a killed run still shows them)
    _write_outputs(exp, run_dir, final=False)


def _write_outputs(exp: Experiment, run_dir, final: bool) -> dict[str, Any]:
    from .io.outputs import (
        PROFILES_NAME,
        RESULTS_NAME,
        SERIES_NAME,
        write_json,
        write_profiles,
        write_time_series,
    )

    cfg = exp.cfg
    res = exp.results()
    main, unit = exp.main_quantity()
    payload = {
        "experiment": cfg.name,
        "finished": final,
        "step": exp.step,
        "n_steps": exp.n_steps,
        "time": exp.sim.state.time,
        "dt": exp.sim.dt,
        "main_quantity": main,
        "results": {k: v for k, v in res.items() if k != "performance"},
        "performance": res.get("performance", {}),
        "derived": exp.derived.as_dict(),
    }
    if exp.chains is not None:
        payload["chains"] = exp.chain_summary()
    if cfg.units is not None:
        from .io.outputs import UnitConverter

        conv = UnitConverter(cfg.units.model_dump(), cfg.geometry.dim)
        conv.convert_results(payload["results"])
        payload["units"] = cfg.units.model_dump()
    write_json(run_dir / RESULTS_NAME, payload)
    if cfg.output.time_series:
        write_time_series(run_dir / SERIES_NAME, exp.recorder.series())
    if cfg.output.profiles and exp.recorder.prof_samples > 0:
        prof = exp.recorder.profiles()
        flow = cfg.flow
        if flow.preset == "planar_extension":
            from .measure.profiles import trouton_profile

            # against the input eta: Newtonian 4 (paper Fig. 7b)
            prof["trouton_input"] = trouton_profile(
                prof["stress_total"], flow.epsilon_dot, cfg.fluid.eta
            )
        attrs = {
            "axis": cfg.measurement.profile_axis,
            "n_samples": exp.recorder.prof_samples,
            "stress_parts": ",".join(PART_NAMES),
            "region_lo": exp.recorder.lo[: cfg.geometry.dim],
            "region_hi": exp.recorder.hi[: cfg.geometry.dim],
            "step": exp.step,
        }
        write_profiles(run_dir / PROFILES_NAME, prof, attrs)
    return payload


def _finish(exp: Experiment, run_dir, config_text: str) -> dict[str, Any]:
    from .io.outputs import MANIFEST_NAME, read_json, write_json

    payload = _write_outputs(exp, run_dir, final=True)
    np.savez(run_dir / "final_state.npz", **exp.state_dict())
    man = read_json(run_dir / MANIFEST_NAME)
    man["status"] = "finished"
    man["finished_step"] = exp.step
    write_json(run_dir / MANIFEST_NAME, man)
    if exp.cfg.output.report:
        from .analysis.report import write_report

        write_report(run_dir)
    return payload


def prepare_run_dir(run_dir, overwrite: bool = False, remove: bool = True):
    """Check that ``run_dir`` can receive a new run (does not create it).

    With ``overwrite`` an existing run folder is removed (only if ``remove``;
    else only checked, so that the caller can remove it once the new run is
    known to build)."""
    import shutil
    from pathlib import Path

    from .io.outputs import MANIFEST_NAME

    run_dir = Path(run_dir)
    if run_dir.exists() and any(run_dir.iterdir()):
        if not overwrite:
            raise RunFolderError(
                f"run folder {run_dir} exists and is not empty: choose another "
                "--out, pass --overwrite, or continue it with `vrheo resume`"
            )
        if not (run_dir / MANIFEST_NAME).exists():
            raise RunFolderError(
                f"--overwrite refused: {run_dir} is not a vrheo run folder "
                f"(no {MANIFEST_NAME})"
            )
        if remove:
            shutil.rmtree(run_dir)
    return run_dir


def start_run(
    cfg: ExperimentConfig,
    run_dir,
    progress: Callable[[Progress], None] | None = None,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Build the experiment, create ``run_dir``, run it to the end, write outputs.

    Everything that can fail on the input (validation, the engine's checks)
    happens before the folder is created, so a refused run leaves nothing.
    """
    from pathlib import Path

    from .io.checkpoint import atomic_write_text
    from .io.config import dumps_toml
    from .io.outputs import CONFIG_NAME, MANIFEST_NAME, provenance, write_json

    run_dir = prepare_run_dir(Path(run_dir), overwrite, remove=False)
    exp = Experiment(cfg, run_dir=run_dir)  # may raise ConfigError: nothing touched
    prepare_run_dir(run_dir, overwrite)  # the old run goes only now
    config_text = dumps_toml(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(run_dir / CONFIG_NAME, config_text)
    man = provenance(cfg.run.seed, exp.threads)
    man.update(
        {
            "status": "running",
            "n_steps": exp.n_steps,
            "dt": exp.sim.dt,
            "n_particles": exp.sim.state.n,
        }
    )
    write_json(run_dir / MANIFEST_NAME, man)
    if exp.trajectory is not None:
        exp.trajectory.append(exp.sim.state)  # frame 0
    exp.run_to(
        progress=progress,
        checkpoint=lambda e: _write_checkpoint(e, run_dir, config_text),
    )
    return _finish(exp, run_dir, config_text)


def load_run_config(run_dir) -> ExperimentConfig:
    """The resolved config of a run folder."""
    from pathlib import Path

    from .io.config import load_experiment
    from .io.outputs import CONFIG_NAME

    path = Path(run_dir) / CONFIG_NAME
    if not path.exists():
        raise RunFolderError(f"{run_dir} is not a vrheo run folder (no {CONFIG_NAME})")
    return load_experiment(path)


def resume_run(
    run_dir, progress: Callable[[Progress], None] | None = None
) -> dict[str, Any]:
    """Continue ``run_dir`` from its newest checkpoint to the configured end.

    The result equals the uninterrupted run bitwise (same thread count). A run
    without a checkpoint restarts from step 0; a finished run is left as is.
    """
    from pathlib import Path

    from .io.checkpoint import latest_checkpoint, load_checkpoint
    from .io.config import dumps_toml
    from .io.outputs import MANIFEST_NAME, RESULTS_NAME, read_json, write_json

    run_dir = Path(run_dir)
    cfg = load_run_config(run_dir)
    man_path = run_dir / MANIFEST_NAME
    man = read_json(man_path) if man_path.exists() else {}
    if man.get("status") == "finished" and (run_dir / RESULTS_NAME).exists():
        return read_json(run_dir / RESULTS_NAME)
    exp = Experiment(cfg, run_dir=run_dir)
    config_text = dumps_toml(cfg)
    ckpt = latest_checkpoint(run_dir)
    if ckpt is not None:
        arrays, saved_text = load_checkpoint(ckpt)
        if saved_text != config_text:
            raise RunFolderError(
                f"{ckpt} was written for another config than "
                f"{run_dir}/config.resolved.toml"
            )
        exp.load_state_dict(arrays)
    if exp.trajectory is not None:
        exp.trajectory.truncate(exp.step)
    resumes = man.get("resumed_at_steps", [])
    man.update({"status": "running", "resumed_at_steps": [*resumes, exp.step]})
    write_json(man_path, man)
    exp.run_to(
        progress=progress,
        checkpoint=lambda e: _write_checkpoint(e, run_dir, config_text),
    )
    return _finish(exp, run_dir, config_text)


# -- sweeps ------------------------------------------
def run_sweep_member(config: dict[str, Any], run_dir: str) -> dict[str, Any]:
    """Run (or resume, or skip when finished) one sweep member; Dask task.

    Returns ``{"member", "status", "results", "main_quantity", "error"}``.
    """
    from pathlib import Path

    from .io.checkpoint import latest_checkpoint
    from .io.config import validate_experiment
    from .io.outputs import MANIFEST_NAME, RESULTS_NAME, read_json

    run_dir = Path(run_dir)
    name = run_dir.name
    try:
        man = (
            read_json(run_dir / MANIFEST_NAME)
            if (run_dir / MANIFEST_NAME).exists()
            else {}
        )
        if man.get("status") == "finished" and (run_dir / RESULTS_NAME).exists():
            payload = read_json(run_dir / RESULTS_NAME)
            status = "finished"
        elif latest_checkpoint(run_dir) is not None:
            payload = resume_run(run_dir)
            status = "finished"
        else:
            if run_dir.exists() and not (run_dir / MANIFEST_NAME).exists():
                import shutil

                shutil.rmtree(run_dir)  # killed before its manifest: start afresh
            cfg = validate_experiment(config)
            payload = start_run(cfg, run_dir, overwrite=True)
            status = "finished"
    except Exception as exc:  # a failed member must not sink the sweep
        return {
            "member": name,
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "results": {},
            "main_quantity": None,
        }
    return {
        "member": name,
        "status": status,
        "results": payload.get("results", {}),
        "main_quantity": payload.get("main_quantity"),
        "error": None,
    }


def _curve_points(
    rows: list[tuple[float, float, float]],
) -> tuple[list[float], list[float], list[float], list[int]]:
    """Replica means and errors of ``(x, value, error)`` rows, sorted by x."""
    groups: dict[float, list[tuple[float, float]]] = {}
    for x, v, e in rows:
        groups.setdefault(x, []).append((v, e))
    xs = sorted(groups)
    vals, errs, nrep = [], [], []
    for x in xs:
        arr = np.array(groups[x], dtype=np.float64)
        n = len(arr)
        vals.append(float(arr[:, 0].mean()))
        # independent replicas: error of the mean of n estimates
        e_in = float(np.sqrt(np.nansum(arr[:, 1] ** 2)) / n)
        e_out = float(arr[:, 0].std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0
        errs.append(max(e_in, e_out))
        nrep.append(n)
    return xs, vals, errs, nrep


def _flow_curve(spec: dict[str, Any], table: list[dict[str, Any]], qty: str | None):
    """Replica-averaged main quantity against the first numeric sweep axis.

    With one varying axis: ``x``, ``value``, ``error``, ``replicas``. When
    another axis takes several values at one x (a grid of rates x chain
    lengths, say; not a zip partner, which x fixes), members are never
    averaged across it: the curve holds one ``series`` entry per combination
    of those axes (``label``, ``fixed`` = their values, and its own ``x``,
    ``value``, ``error``, ``replicas``), and no top-level points.
    """
    axes = list(spec["axes"])
    if not axes or qty is None:
        return None
    x_name = next(
        (a for a in axes if all(isinstance(v, int | float) for v in spec["axes"][a])),
        None,
    )
    if x_name is None:
        return None
    done = [r for r in table if r.get("status") == "finished"]

    def splits(a: str) -> bool:
        # a series axis takes several values at one x (grid; not a zip
        # partner of x, whose value x itself fixes)
        seen: dict[float, set[str]] = {}
        for r in done:
            x = float(r["overrides"][x_name])
            seen.setdefault(x, set()).add(str(r["overrides"][a]))
        return any(len(v) > 1 for v in seen.values())

    others = [a for a in axes if a != x_name and splits(a)]
    by_series: dict[tuple, list[tuple[float, float, float]]] = {}
    for row in table:
        v = row.get("results", {}).get(qty)
        if row.get("status") != "finished" or not v:
            continue
        key = tuple(row["overrides"][a] for a in others)
        x = float(row["overrides"][x_name])
        by_series.setdefault(key, []).append((x, v["value"], v["error"]))
    curve: dict[str, Any] = {
        "x_name": x_name,
        "quantity": qty,
        "reference": 1.0 if qty.endswith("_over_eta") else None,
    }
    if not others:
        xs, vals, errs, nrep = _curve_points(by_series.get((), []))
        curve.update(x=xs, value=vals, error=errs, replicas=nrep)
        return curve

    def order(key: tuple) -> list[tuple[int, float, str]]:
        # numeric values in numeric order (N = 2 before N = 16)
        return [
            (0, float(v), "") if isinstance(v, int | float) else (1, 0.0, str(v))
            for v in key
        ]

    series = []
    for key in sorted(by_series, key=order):
        xs, vals, errs, nrep = _curve_points(by_series[key])
        fixed = dict(zip(others, key, strict=True))
        label = ", ".join(f"{a.rsplit('.', 1)[-1]} = {v}" for a, v in fixed.items())
        series.append(
            {
                "label": label,
                "fixed": fixed,
                "x": xs,
                "value": vals,
                "error": errs,
                "replicas": nrep,
            }
        )
    curve["series"] = series
    return curve


#: results assembled against the sweep axis besides the main quantity
CURVE_QUANTITIES = (
    "eta_s",
    "N1",
    "N2",
    "Psi1",
    "eta_E",
    "eta_U",
    "eta_bonded",
    "eta_minus_eta_input",
    "N1_bonded",
    "eta_E_bonded",
    "eta_E_minus_4eta_input",
    "eta_U_bonded",
    "eta_U_minus_3eta_input",
    "chain_theta_deg",
    "chain_R2",
    "chain_R2_over_R2_0",
    "chain_Rg2",
)


def _curves(spec: dict[str, Any], table: list[dict[str, Any]], qty: str | None):
    """``{name: curve}`` of the main quantity and of every ``CURVE_QUANTITIES``
    entry that the finished members report (error bars as ``_flow_curve``)."""
    names = [qty] if qty else []
    names += [q for q in CURVE_QUANTITIES if q != qty]
    out: dict[str, Any] = {}
    for q in names:
        if not any(q in r.get("results", {}) for r in table):
            continue
        c = _flow_curve(spec, table, q)
        if c is not None and (c.get("x") or c.get("series")):
            out[q] = c
    return out


def run_sweep(
    spec: dict[str, Any],
    members: list,
    out_dir,
    scheduler: str | None = None,
    n_workers: int | None = None,
    steps: int | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run sweep members in parallel on Dask; write ``sweep_results.json``.

    Args:
        spec: the sweep spec of ``load_sweep`` (mode, replicas, axes).
        members: the ``SweepMember`` list of ``load_sweep``.
        out_dir: sweep folder; member ``k`` runs in ``out_dir/members/<name>``.
        scheduler: address of an existing Dask scheduler (``tcp://host:8786``);
            default a ``LocalCluster`` of ``n_workers`` single-threaded worker
            processes (default: the machine's cores).
        steps: override ``run.steps`` of every member (trial runs).

    Members whose folder holds a finished run are not rerun; interrupted ones
    resume from their last checkpoint. With ``scheduler``, ``out_dir`` must be
    on a file system that the workers share (same path). Each member runs
    with ``run.threads`` (default 1: the parallelism is across members).
    """
    import os
    from pathlib import Path

    from dask.distributed import Client, LocalCluster, as_completed

    from .io.outputs import write_json

    log = log or (lambda s: None)
    out_dir = Path(out_dir)
    (out_dir / "members").mkdir(parents=True, exist_ok=True)
    tasks = []
    for m in members:
        d = m.config.model_dump()
        if d["run"]["threads"] is None:
            d["run"]["threads"] = 1
        if steps is not None:
            d["run"]["steps"], d["run"]["time"] = int(steps), None
            if d["measurement"]["equilibration"] >= steps:
                d["measurement"]["equilibration"] = int(steps) // 2
        tasks.append((m, d, str(out_dir / "members" / m.name)))
    cluster = None
    if scheduler is None:
        n = n_workers or os.cpu_count() or 1
        n = max(1, min(n, len(tasks)))
        os.environ.setdefault("NUMBA_NUM_THREADS", "1")
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
        log(f"local Dask cluster: {n} worker(s)")
    else:
        client = Client(scheduler)
        log(f"Dask scheduler {scheduler}")
    rows: dict[str, dict[str, Any]] = {}
    try:
        futures = {
            client.submit(
                run_sweep_member,
                d,
                path,
                key=f"vrheo-{m.name}-{os.getpid()}",
                pure=False,
            ): m
            for m, d, path in tasks
        }
        for fut in as_completed(futures):
            m = futures[fut]
            r = fut.result()
            r["overrides"] = m.overrides
            r["replica"] = m.replica
            rows[m.name] = r
            log(
                f"member {m.name}: {r['status']}"
                + (f" ({r['error']})" if r.get("error") else "")
            )
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    table = [rows[m.name] for m in members if m.name in rows]
    qty = next((r["main_quantity"] for r in table if r.get("main_quantity")), None)
    summary = {
        "mode": spec["mode"],
        "replicas": spec["replicas"],
        "axes": spec["axes"],
        "main_quantity": qty,
        "table": table,
        "flow_curve": _flow_curve(spec, table, qty),
        # N1, Psi1, chain orientation and stretch, ... against the same axis
        "curves": _curves(spec, table, qty),
    }
    write_json(out_dir / "sweep_results.json", summary)
    from .analysis.report import write_report

    write_report(out_dir)
    return summary


# -- calibration (seed sec. V.A) ------------------------------------------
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
    from .flow import calibrate as cal
    from .flow.metrics import FlowFieldSampler

    exp = Experiment(cfg)
    st = exp._box_state()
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
