"""The experiment: a validated config turned into a running, measured simulation.

``Experiment(cfg)`` builds the box, the particles, the fluid, the
``Simulation`` and the operations (flow imposition, sampling, trajectory),
then :meth:`Experiment.run_to` advances it in chunks (for progress display and
checkpoints), and :meth:`Experiment.results` returns every reported quantity
with its standard error. :meth:`Experiment.from_parts` builds one from the
section objects in Python (no file); :meth:`Experiment.from_file` reads a
TOML file. Both go through the same validation and give the same results,
run folder and checkpoints.

The measurement state (time series, profile sums) lives in plain NumPy arrays
that go into the checkpoint next to ``Simulation.state_dict()``, so a resumed
run reproduces the uninterrupted one bitwise (same seed).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError
from ..flow.protocol import ClockedField
from ..flow.schedule import GradientSchedule
from ..io.body_force import couette_speed
from ..io.derived import Derived, derive, protocol_amplitude
from ..io.schema import ExperimentConfig
from ..simulation.simulation import Simulation
from . import build
from .protocol_results import PROTOCOL_MAIN
from .protocols import (
    PROTOCOL_COLUMNS,
    ProtocolOps,
    add_protocol_ops,
    green_kubo_sampler,
)
from .recorder import Recorder, TrajectoryOp
from .results import MAIN_QUANTITY, NOT_QUANTITIES, experiment_results

if TYPE_CHECKING:
    from ..flow.fields import VelocityField
    from ..io.outputs import TrajectoryWriter


#: blocks of the production samples behind the profiles' per-slab errors
PROFILE_BLOCKS = 16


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


#: the progress estimate costs at most about 1 / ESTIMATE_SPACING of a run
ESTIMATE_SPACING = 20.0


class _Estimate:
    """The progress line's headline estimate, recomputed only when the time
    since the last one is ``ESTIMATE_SPACING`` times what that one cost: the
    statistics take longer as the series grow (~3 ms at 12 000 steps of the
    Quickstart, O(samples)), and at a report every half second a long run
    would spend a growing share of its wall time on them."""

    def __init__(self, exp: Experiment) -> None:
        self.exp = exp
        self.value: tuple[str, float, float] | None = None
        self.cost = 0.0
        self.at = -math.inf

    def get(self, now: float, final: bool) -> tuple[str, float, float] | None:
        if final or now - self.at >= ESTIMATE_SPACING * self.cost:
            t0 = time.perf_counter()
            self.value = self.exp.main_estimate()
            self.at = time.perf_counter()
            self.cost = self.at - t0
        return self.value


class Experiment:
    """A runnable experiment built from an :class:`ExperimentConfig`.

    Flow set-ups (``cfg.flow``):

    * ``preset = "none"``: a periodic box at equilibrium (the whole box is
      measured);
    * ``method = "lees_edwards"`` (simple shear only): sliding periodic images,
      ``vrheo.simulation.lees_edwards.LeesEdwardsSimulation`` (whole box
      measured);
    * ``method = "boundary"`` (the virtual rheometer, docs/theory.md section
      8): the ``FlowDomain`` core / shell / buffer box, the target field
      ``v_bar = v_c + L (x - x_c)`` (or the gridded ``field_file`` over the
      outer box of the shell) imposed in the shell every ``N_u`` steps by
      ``VelocityImposition``; the core is measured.

    Args:
        cfg: the validated config.
        run_dir: folder for the trajectory (None: no trajectory is written;
            :meth:`open_trajectory` adds one later).
        target: boundary flows only: the imposed field becomes
            ``target(field)`` of the flow table's field (a coupled micro
            cell's ``vrheo.flow.schedule.GradientSchedule``); a field with a
            ``bind`` method is given the simulation clock.

    Raises:
        ConfigError: the engine refused a value (e.g. a dt above the limit).
    """

    def __init__(
        self,
        cfg: ExperimentConfig,
        run_dir: str | Path | None = None,
        target: Callable[[VelocityField], VelocityField] | None = None,
    ) -> None:
        self.cfg = cfg
        self._target = target
        self.derived: Derived = derive(cfg)
        self.threads = build.set_threads(cfg.run.threads)
        self.fluid = build.build_fluid(cfg)
        self.domain = None
        self.field = None
        self.streaming: Callable[[np.ndarray], np.ndarray] | None = None
        self.user_field = (
            cfg.flow.field_file is not None or cfg.flow.nodal_velocities is not None
        )
        self.L = np.zeros((3, 3))
        self.L[: cfg.geometry.dim, : cfg.geometry.dim] = cfg.gradient_tensor()
        self.protocol = ProtocolOps(
            protocol_amplitude(cfg, self.derived.n_steps, self.derived.dt)
        )
        imposition = self._build_simulation()
        self.imposition = imposition
        if self.bonds is not None:
            self.sim.add(self.bonds)  # right after the SDPD pair forces
        self.chains = self._chain_sampler()
        self.recorder = self._build_recorder()
        self.walls = build.freeze_walls(cfg, self.sim)
        force = build.body_force(cfg)
        if force is not None:  # after the walls froze: they take no force
            self.sim.add(force)
        # sample before the imposition resets the shell (the core is untouched)
        self.sim.add(self.recorder)
        self.green_kubo = green_kubo_sampler(self)
        if self.green_kubo is not None:
            self.sim.add(self.green_kubo)
        add_protocol_ops(self, self.protocol)
        if imposition is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.sim.add(imposition)
        self.n_steps = self.derived.n_steps
        self.trajectory: TrajectoryWriter | None = None
        if run_dir is not None:
            self.open_trajectory(Path(run_dir))
        self.wall_time = 0.0
        self.steps_timed = 0

    # -- building ------------------------------------------
    def _build_simulation(self):
        """The state, chains and ``Simulation`` of the flow set-up; returns the
        boundary condition's imposition (None for other flows)."""
        cfg = self.cfg
        imposition = None
        sim_kw = {
            "dt": self.derived.dt,
            "seed": cfg.run.seed,
            "v_flow": self.derived.U,
            "force_dt": cfg.run.force_dt,
        }
        with warnings.catch_warnings():
            # the config layer already warned (dt, divergence), with the reason
            warnings.simplefilter("ignore")
            if cfg.flow.preset == "none" and not self.user_field:
                state = build.box_state(cfg, self.fluid)
                self.bonds = self._chains_on(state)
                self.sim = Simulation(state, self.fluid, **sim_kw)
            elif cfg.flow.method == "lees_edwards":
                from ..simulation.lees_edwards import LeesEdwardsSimulation

                state = build.box_state(cfg, self.fluid)
                self.bonds = self._chains_on(state)
                self.sim = LeesEdwardsSimulation(
                    state,
                    self.fluid,
                    cfg.flow.gamma_dot,
                    add_profile=True,
                    amplitude=self.protocol.amplitude,
                    **sim_kw,
                )
                self.streaming = self.sim.streaming_velocity
            else:
                self.domain, self.field, state, imposition = build.boundary_flow(
                    cfg, self.fluid, self.protocol.amplitude, self._target
                )
                self.streaming = self.field.evaluate
                self.bonds = self._chains_on(state)
                if self.bonds is not None:  # the shell resets chains whole
                    imposition.chain_tags = self.bonds.chain_tags
                self.sim = Simulation(state, self.fluid, **sim_kw)
                if isinstance(self.field, ClockedField | GradientSchedule):
                    sim = self.sim
                    self.field.bind(lambda: sim.state.time)
        return imposition

    def _chains_on(self, state):
        chains = self.derived.chains
        n = chains["n_chains"] if chains is not None else 0
        return build.place_chains(self.cfg, state, self.fluid, n)

    def _chain_sampler(self):
        """The ``ChainSampler`` of the chains (None without chains)."""
        if self.bonds is None:
            return None
        from ..measure.chains import ChainSampler

        ch, m = self.cfg.fluid.chains, self.cfg.measurement
        lo, hi = build.measured_region(self.cfg, self.domain)
        n_dir = np.zeros(3)
        n_dir[: len(ch.direction)] = ch.direction
        return ChainSampler(
            self.bonds.chain_tags,
            period=m.sample_every,
            direction=n_dir,
            r2_reference=ch.R2_reference,
            lambda_max=self.bonds.lambda_max,
            # boundary flows: the chains whose centre is in the core
            region=(lo, hi) if self.domain is not None else None,
            histogram_start=m.equilibration,
        )

    def _build_recorder(self) -> Recorder:
        """The recorder of the measured region (marks the tracer droplet)."""
        cfg = self.cfg
        g, m = cfg.geometry, cfg.measurement
        lo, hi = build.measured_region(cfg, self.domain)
        tracer_c = np.zeros(3)
        if m.tracer_radius is not None:
            tracer_c[: g.dim] = (
                m.tracer_center if m.tracer_center is not None else cfg.box_lengths / 2
            )
            build.mark_tracer(self.sim, tracer_c, m.tracer_radius)
        snapshot_every = (
            max(m.sample_every, self.derived.n_steps // 6)
            // m.sample_every
            * m.sample_every
        )
        timed = self.protocol.amplitude is not None
        # per-slab errors from PROFILE_BLOCKS blocks of the production samples
        n_prod = max(1, (self.derived.n_steps - m.equilibration) // m.sample_every)
        block_samples = max(1, -(-n_prod // PROFILE_BLOCKS))
        return Recorder(
            m.sample_every,
            m.equilibration,
            g.dim,
            (lo, hi),
            m.bins,
            build.AXES[m.profile_axis],
            self.streaming,
            map_bin=0.5 * cfg.h,
            random_stress=m.random_stress,
            tracer=m.tracer_radius is not None,
            tracer_center=tracer_c,
            box_lengths=self.sim.L,
            snapshot_every=snapshot_every,
            bonded=None if self.bonds is None else self.bonds.pair_forces,
            chains=self.chains,
            extra_columns=PROTOCOL_COLUMNS if timed else (),
            extra_values=(lambda: self.protocol.values(self)) if timed else None,
            profile_blocks=(PROFILE_BLOCKS, block_samples),
        )

    def open_trajectory(self, run_dir: Path) -> None:
        """Write a GSD trajectory into ``run_dir`` every
        ``output.trajectory_every`` steps (nothing when that is 0), each
        frame with the particles' regions in ``log/particles/region``."""
        cfg = self.cfg
        if self.trajectory is not None or cfg.output.trajectory_every <= 0:
            return
        from ..io.outputs import TRAJECTORY_NAME, TrajectoryWriter

        domain = self.domain
        self.trajectory = TrajectoryWriter(
            run_dir / TRAJECTORY_NAME,
            cfg.geometry.dim,
            cfg.box_lengths,
            bonds=None if self.bonds is None else self.bonds.bonds,
            # core / shell / buffer (walls are marked by the writer)
            regions=(
                (lambda st: domain.classify(st.pos))
                if domain is not None
                else (lambda st: np.zeros(st.n, dtype=np.int8))
            ),
        )
        self.sim.add(TrajectoryOp(self.trajectory, cfg.output.trajectory_every))

    @classmethod
    def from_file(cls, path, run_dir=None) -> Experiment:
        """Load, validate and build an experiment file.

        >>> exp = Experiment.from_file("examples/simple_shear.toml")  # doctest: +SKIP
        >>> exp.run_to(2000); exp.results()["eta_s_over_eta"]      # doctest: +SKIP
        """
        from ..io.config import load_experiment

        return cls(load_experiment(path), run_dir=run_dir)

    @classmethod
    def from_parts(cls, run_dir=None, **sections: Any) -> Experiment:
        """Build an experiment from Python objects, without a file.

        ``sections`` are the experiment's tables, each a section object of
        :mod:`vrheo.io.schema` (``FluidConfig``, ``GeometryConfig``,
        ``FlowConfig``, ``RunConfig``, ``MeasurementConfig``, ``OutputConfig``,
        ``UnitsConfig``) or a plain dict of its keys, and ``name`` /
        ``description`` strings. They pass the same validation as a file
        (``ConfigProblems`` names every bad key)::

            exp = Experiment.from_parts(
                geometry=GeometryConfig(dim=2, l=[3.2], l_bc=1.6, l_0=3.0),
                flow=FlowConfig(preset="simple_shear", gamma_dot=1.0),
                run=RunConfig(steps=2000),
            )
        """
        from ..io.config import validate_experiment

        data = {
            k: v.model_dump() if hasattr(v, "model_dump") else v
            for k, v in sections.items()
        }
        return cls(validate_experiment(data), run_dir=run_dir)

    def chain_summary(self) -> dict[str, Any] | None:
        """Counts, FENE parameters, histograms (production samples) and the
        conformation tensor of the chains, for results.json (None: no chains)."""
        if self.chains is None:
            return None
        cs = self.chains
        eq = self.cfg.measurement.equilibration
        out: dict[str, Any] = dict(self.derived.chains or {})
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
        trajectory: operations fire on their step triggers.
        """
        end = self.n_steps if end is None else int(end)
        every = self.cfg.run.checkpoint_every
        chunk = 10
        t_start = time.perf_counter()
        last_report = t_start
        estimate = _Estimate(self)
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
                        estimate=estimate.get(now, final=self.step >= end),
                    )
                )

    # -- results ------------------------------------------
    def main_quantity(self) -> tuple[str, str]:
        """(name, unit) of the headline quantity of this experiment."""
        kind = self.cfg.protocol.kind
        if kind in PROTOCOL_MAIN:
            return PROTOCOL_MAIN[kind]
        if self.green_kubo is not None and self.cfg.flow.preset == "none":
            return ("eta_0_green_kubo", "viscosity")
        if self.cfg.body_force is not None:
            return ("eta_poiseuille_over_eta", "1")
        if couette_speed(self.cfg) is not None:
            return ("eta_couette_over_eta", "1")
        return MAIN_QUANTITY["user" if self.user_field else self.cfg.flow.preset]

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
            return experiment_results(self, include_performance)

    def results_table(self):
        """The results as a pandas DataFrame, one row per quantity (columns
        value, error, unit, n_samples, n_eff, description)."""
        from ..extras import require

        pd = require("pandas", "Experiment.results_table")

        res = self.results(include_performance=False)
        for k in NOT_QUANTITIES[1:]:  # curves, not quantities
            res.pop(k, None)
        return pd.DataFrame.from_dict(res, orient="index")

    # -- restart ------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Simulation and measurement arrays (exact restart)."""
        d = {f"sim/{k}": v for k, v in self.sim.state_dict().items()}
        d.update(self.recorder.state_dict())
        d.update(self.protocol.state_dict())
        if self.green_kubo is not None:
            d.update(self.green_kubo.state_dict())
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
        self.protocol.load_state_dict(d)
        if self.green_kubo is not None:
            self.green_kubo.load_state_dict(d)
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
            if self.imposition is not None:
                self.imposition.chain_tags = tags
