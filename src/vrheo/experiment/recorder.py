"""The measurement recorder: the time series, slab profiles and velocity map
of a run's measured region (the core of a boundary-driven flow, else the
whole box), kept in NumPy arrays that go into the checkpoint.

The region's stress comes from one Irving-Kirkwood pair sum per sample
(``vrheo.measure.stress.ik_stress_sums``) that gives the slab stresses and,
summed, the region stress (docs/theory.md section 7); the engine sums it in
the force pass of the sampled step (``wants_pair_virial``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from ..measure.profiles import SlabProfile, VelocityMap
from ..measure.stress import PART_BONDED, BinGrid, ik_stress_sums, total_stress
from ..measure.thermo import kinetic_temperature
from ..simulation.simulation import Simulation

_COMPONENTS = {
    2: [(a, b) for a in range(2) for b in range(2)],
    3: [(a, b) for a in range(3) for b in range(3)],
}


def _cname(a: int, b: int) -> str:
    return f"sigma_{'xyz'[a]}{'xyz'[b]}"


class TracerShape:
    """Shape of a tracer droplet (particles of type 1) from its gyration tensor.

    Each sample gives ``[D, angle, a, b]``; every ``snapshot_every`` steps the
    droplet's positions about its centre are kept (for the report).
    """

    def __init__(
        self, dim: int, center: np.ndarray, box_lengths: np.ndarray, snapshot_every: int
    ) -> None:
        self.dim = dim
        self.tracer_center = np.array(center, float)
        self.box_L = np.asarray(box_lengths)
        self.snapshot_every = int(snapshot_every)
        self.tracer_snapshots: list[np.ndarray] = []
        self.tracer_snapshot_steps: list[int] = []

    def positions(self, st) -> np.ndarray:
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

    def sample(self, st) -> list[float]:
        """Deformation of the tracer region from its gyration tensor.

        ``G = <dr dr^T>``; for a uniform ellipse the semi-axes are
        ``a = 2 sqrt(g_1)``, ``b = 2 sqrt(g_2)`` (largest two eigenvalues) and the
        deformation is ``D = (a - b)/(a + b)`` (Taylor); ``angle`` is the
        orientation of the long axis to x [rad]. In planar extension about the
        stagnation point a material circle gives ``D = tanh(eps_dot t)``.
        """
        d = self.positions(st)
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

    def state_dict(self) -> dict[str, np.ndarray]:
        """Centre and snapshots (for checkpoints)."""
        return {
            "meas/tracer_center": self.tracer_center.copy(),
            "meas/tracer_snapshot_steps": np.array(
                self.tracer_snapshot_steps, dtype=np.int64
            ),
            "meas/tracer_snapshots": (
                np.array(self.tracer_snapshots)
                if self.tracer_snapshots
                else np.zeros((0, 0, self.dim))
            ),
        }

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.tracer_center = np.array(d["meas/tracer_center"], dtype=np.float64)
        self.tracer_snapshot_steps = [
            int(x) for x in np.asarray(d["meas/tracer_snapshot_steps"])
        ]
        self.tracer_snapshots = list(np.asarray(d["meas/tracer_snapshots"]))


class Recorder:
    """Post-step sampler of the scalar time series, profiles and velocity map.

    Every ``period`` steps it records, over the measured region (the core
    for a boundary-driven flow, else the whole box): the kinetic temperature
    of the peculiar velocities ``v - v_bar(r)``, the mean mass density, the
    mean Tait pressure and the region's IK stress tensor (docs/theory.md section 7,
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

    category = "sampler"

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
        extra_columns: tuple[str, ...] = (),
        extra_values: Callable[[], list[float]] | None = None,
        profile_blocks: tuple[int, int] = (0, 1),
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
        # the slab profiles and the velocity map after the equilibration steps
        self.slabs = SlabProfile(
            (self.lo, self.hi), axis, self.nbins, self.period, streaming,
            bonded=bonded, start=self.start + 1, keep_series=False,
            blocks=profile_blocks[0], block_samples=profile_blocks[1],
        )  # fmt: skip
        self.map = VelocityMap(self.lo, self.hi, dim, map_bin, *profile_blocks)
        self.tracer = bool(tracer)
        self.shape: TracerShape | None = None
        if self.tracer:
            self.shape = TracerShape(
                dim,
                np.zeros(3) if tracer_center is None else tracer_center,
                np.ones(3) if box_lengths is None else box_lengths,
                snapshot_every,
            )
            self.columns += ["tracer_D", "tracer_angle", "tracer_a", "tracer_b"]
        if self.chains is not None:
            self.columns += self.chain_columns(dim) + self.bond_columns(dim)
        # e.g. the protocol's current rate and accumulated strain
        self.extra_values = extra_values
        self.columns += list(extra_columns)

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
        """Bin grid over the measured region, ``bins`` slabs along ``axis``
        (the slab profile's grid: one IK pass serves both)."""
        self.slabs.attach(sim)
        self.grid = self.slabs.grid

    def wants_pair_virial(self, step: int) -> bool:
        """On its sample steps the engine sums the slabs' pair virial in its
        force pass (``pair_virial_grid``), so no second pass over the pairs
        is needed."""
        return self.grid is not None and step % self.period == 0

    @property
    def pair_virial_grid(self) -> BinGrid | None:
        """The slab grid of the measured region (the fused virial's bins)."""
        return self.grid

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
        grid = self.grid
        assert grid is not None, "the recorder is attached by Simulation.add"
        # (nb, parts, 3, 3); the bond virial enters PART_BONDED
        sums = ik_stress_sums(sim, grid, self.streaming, self.bonded)
        parts = -sums.sum(axis=0) / grid.volume  # (parts, 3, 3)
        sigma = total_stress(parts, self.random_stress)
        row = [float(st.step), st.time, kT, rho, p_eos] + [
            sigma[a, b] for a, b in _COMPONENTS[D]
        ]
        if self.shape is not None:
            row += self.shape.sample(st)
        if self.chains is not None:
            row += self._chain_sample(sim)
            row += [parts[PART_BONDED, a, b] for a, b in _COMPONENTS[D] if a <= b]
        if self.extra_values is not None:
            row += self.extra_values()
        self.rows.append(row)
        if st.step <= self.start:
            return
        self.slabs.accumulate(st, sums, vbar)
        self.map.accumulate(st.pos, st.vel, st.mass, mob)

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

    @property
    def prof_samples(self) -> int:
        """Samples in the profiles and the velocity map."""
        return self.slabs.n_samples

    @property
    def map_count(self) -> np.ndarray:
        """(K,) particle counts of the velocity-map bins."""
        return self.map.count

    def map_centres(self) -> np.ndarray:
        """(K, 3) centres of the velocity-map bins (C order of its shape)."""
        return self.map.centres()

    def map_velocity(self) -> np.ndarray:
        """(K, 3) time-mean velocity per map bin (NaN where empty)."""
        return self.map.velocity()

    def profiles(self) -> dict[str, np.ndarray]:
        """Time-averaged profiles across the axis (after equilibration; at
        least one sample)."""
        sl = self.slabs
        ax = self.axis
        edges = np.linspace(self.lo[ax], self.hi[ax], self.nbins + 1)
        stress = sl.stress_parts
        out = {
            "bin_edges": edges,
            "bin_centres": 0.5 * (edges[1:] + edges[:-1]),
            "number_density": sl.number_density,
            "mass_density": sl.mass_density,
            "velocity": sl.velocity,
            "kT": sl.temperature,
            "stress": stress,
            "stress_total": total_stress(stress, self.random_stress),
            **{
                f"{k}_error": v
                for k, v in sl.block_errors(self.random_stress).items()
                if sl.blocks
            },
            "map/centres": self.map.centres(),
            "map/shape": self.map.shape,
            "map/count": self.map.count,
            "map/velocity": self.map.velocity(),
        }
        if self.shape is not None and self.shape.tracer_snapshots:
            out["tracer/snapshots"] = np.array(self.shape.tracer_snapshots)
            out["tracer/steps"] = np.array(self.shape.tracer_snapshot_steps)
        if self.streaming is not None:
            pts = np.zeros((self.nbins, 3))
            pts[:, : self.dim] = 0.5 * (self.lo[: self.dim] + self.hi[: self.dim])
            pts[:, ax] = out["bin_centres"]
            out["target_velocity"] = self.streaming(pts)
            out["map/target_velocity"] = self.streaming(out["map/centres"])
        return out

    #: checkpoint keys of the slab profile's accumulators
    _SLAB_KEYS: ClassVar[dict[str, str]] = {
        "count": "prof_count",
        "mass": "prof_mass",
        "mom": "prof_mom",
        "mv2": "prof_ke",
        "stress": "prof_stress",
        "n_samples": "prof_samples",
    }
    #: the same for the block accumulators of the per-slab errors
    _BLOCK_KEYS: ClassVar[dict[str, str]] = {
        "b_n": "prof_block_samples",
        "b_count": "prof_block_count",
        "b_mass": "prof_block_mass",
        "b_mom": "prof_block_mom",
        "b_mv2": "prof_block_ke",
        "b_stress": "prof_block_stress",
    }
    _MAP_KEYS = ("count", "mass", "mom", "b_mass", "b_mom")

    def state_dict(self) -> dict[str, np.ndarray]:
        """Arrays of the measurement state (for checkpoints)."""
        d = {
            "meas/rows": np.array(self.rows, dtype=np.float64).reshape(
                -1, len(self.columns)
            ),
        }
        keys = {**self._SLAB_KEYS, **self._BLOCK_KEYS}
        for k, v in self.slabs.state_dict().items():
            d[f"meas/{keys[k]}"] = v
        for k in self._MAP_KEYS:
            d[f"meas/map_{k}"] = getattr(self.map, k)
        d["meas/map_n_samples"] = np.array(self.map.n_samples, dtype=np.int64)
        if self.shape is not None:
            d.update(self.shape.state_dict())
        if self.chains is not None:
            d.update(self.chains.state_dict("meas/chains/"))
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.rows = [list(r) for r in np.asarray(d["meas/rows"]).tolist()]
        keys = dict(self._SLAB_KEYS)
        if self.slabs.blocks:
            keys.update(self._BLOCK_KEYS)
        self.slabs.load_state_dict({k: d[f"meas/{name}"] for k, name in keys.items()})
        for k in self._MAP_KEYS:
            setattr(self.map, k, np.array(d[f"meas/map_{k}"], dtype=np.float64))
        self.map.n_samples = int(d["meas/map_n_samples"])
        if self.shape is not None:
            self.shape.load_state_dict(d)
        if self.chains is not None:
            self.chains.load_state_dict(d, "meas/chains/")


class TrajectoryOp:
    """Post-step operation appending a GSD frame every ``period`` steps."""

    category = "writer"

    def __init__(self, writer, period: int) -> None:
        self.writer = writer
        self.period = int(period)

    def __call__(self, sim: Simulation) -> None:
        """Write the frame."""
        self.writer.append(sim.state)
