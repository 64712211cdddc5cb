"""The micro cell: a boundary-driven rheometer that persists between calls of
a continuum solver (docs/theory.md section 13).

A :class:`MicroCell` is an :class:`~vrheo.experiment.Experiment` of the
boundary method whose target is a :class:`~vrheo.flow.schedule.GradientSchedule`:
each :meth:`MicroCell.advance` sets the macro gradient ``L`` (held, or ramped
from the previous one across the call), runs the cell for the call's
duration and returns the core's stress over the call's sampling window, with
its standard error and effective sample count, and the core's measured
velocity gradient. The particles (and the chains' conformations) carry over
from one call to the next: the memory of a viscoelastic cell is the state of
its particles.

The flow table of the cell's config is its *reference* gradient: it sets the
time step (``dt = "auto"`` follows the largest flow speed) and nothing else;
the cell starts at rest (``L = 0``) unless ``initial`` says otherwise.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..experiment import Experiment
from ..flow.fields import LinearFlow, VelocityField, max_linear_speed
from ..flow.metrics import fit_linear_field
from ..flow.schedule import GradientSchedule, ScheduleDrive, as_gradient
from ..io.checkpoint import load_checkpoint, save_arrays
from ..io.schema import ExperimentConfig
from ..measure.statistics import mean_with_error

#: format tag of a cell checkpoint
CELL_FORMAT = "vrheo-micro-cell-1"


@dataclass(frozen=True)
class CellResponse:
    """What one :meth:`MicroCell.advance` returns.

    Attributes:
        stress: (D, D) mean core stress ``sigma`` over the sampling window
            (total: ``-p I + tau``; the random-force virial left out, as in
            every vrheo stress) [pressure].
        stress_error: (D, D) standard errors of ``stress`` (1 sigma,
            ``vrheo.measure.statistics.mean_with_error``, conservative).
        n_eff: the smallest effective sample count of the components; below
            about 20 the error bars are unreliable.
        n_samples: samples in the window.
        gradient: (D, D) core velocity gradient measured over the window
            (linear fit of the core's velocity map) [1/time].
        imposed: (D, D) the gradient imposed at the end of the call.
        time: the cell's time at the end of the call.
        steps: steps run in this call.
        wall_s: wall time of the call [s].
        source: ``"cell"`` (simulated) or ``"table"`` (a ``NewtonianTable``).
    """

    stress: np.ndarray
    stress_error: np.ndarray
    n_eff: float
    n_samples: int
    gradient: np.ndarray
    imposed: np.ndarray
    time: float
    steps: int
    wall_s: float
    source: str = "cell"
    extra: dict[str, Any] = field(default_factory=dict)

    def shear_stress(self, a: int = 0, b: int = 1) -> tuple[float, float]:
        """``(sigma_ab, error)``, default ``sigma_xy``."""
        return float(self.stress[a, b]), float(self.stress_error[a, b])

    def normal_stress_differences(self) -> tuple[float, float]:
        """``N_1 = sigma_xx - sigma_yy`` and ``N_2 = sigma_yy - sigma_zz``
        (``N_2`` is nan in 2D)."""
        s = self.stress
        n2 = float(s[1, 1] - s[2, 2]) if s.shape[0] == 3 else math.nan
        return float(s[0, 0] - s[1, 1]), n2

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CellResponse:
        """The inverse of :meth:`as_dict` (exact: JSON keeps every float)."""
        kw = dict(d)
        for k in ("stress", "stress_error", "gradient", "imposed"):
            kw[k] = np.array(kw[k], dtype=np.float64)
        return cls(**kw)

    def as_dict(self) -> dict[str, Any]:
        """Plain lists and floats (JSON)."""
        return {
            "stress": self.stress.tolist(),
            "stress_error": self.stress_error.tolist(),
            "n_eff": self.n_eff,
            "n_samples": self.n_samples,
            "gradient": self.gradient.tolist(),
            "imposed": self.imposed.tolist(),
            "time": self.time,
            "steps": self.steps,
            "wall_s": self.wall_s,
            "source": self.source,
        }


def cell_config(cfg: ExperimentConfig) -> ExperimentConfig:
    """The config a micro cell runs: ``cfg`` with the boundary method checked
    and the run-folder parts off (no trajectory, no checkpoints by step, no
    equilibration window: every call chooses its own)."""
    if cfg.flow.method != "boundary" or cfg.flow.preset == "none":
        raise ConfigError(
            "flow.method",
            f"{cfg.flow.method} (preset {cfg.flow.preset})",
            "'boundary' with a linear preset or L (the reference gradient of the cell)",
        )
    if cfg.flow.field_file is not None or cfg.flow.nodal_velocities is not None:
        raise ConfigError(
            "flow.field_file", "a user field", "a linear reference flow (preset or L)"
        )
    if cfg.protocol.kind != "steady":
        raise ConfigError(
            "protocol.kind", cfg.protocol.kind, "'steady' (the caller sets L(t))"
        )
    return cfg.model_copy(
        update={
            "measurement": cfg.measurement.model_copy(update={"equilibration": 0}),
            "output": cfg.output.model_copy(update={"trajectory_every": 0}),
            "run": cfg.run.model_copy(update={"checkpoint_every": 0}),
        }
    )


class MicroCell:
    """A boundary-driven micro rheometer driven by a caller's gradient.

    Args:
        cfg: a validated experiment config of the boundary method with a
            linear flow (its gradient is the reference that sets ``dt``).
        initial: the gradient at the start (default: rest, ``L = 0``).
        drive: add the homogeneous drive (:class:`ScheduleDrive`): a change
            of ``L`` reaches the core at once instead of by momentum
            diffusion from the shell (time ``~ l^2 / (pi^2 nu)``).

    >>> cell = MicroCell.from_file("examples/simple_shear.toml")  # doctest: +SKIP
    >>> r = cell.advance([[0, 1], [0, 0]], 2.0, discard=0.5)  # doctest: +SKIP
    >>> r.shear_stress()  # doctest: +SKIP
    """

    dt: float
    reference_speed: float
    calls: int
    target_step: float

    def __init__(
        self,
        cfg: ExperimentConfig,
        initial: object | None = None,
        drive: bool = True,
    ) -> None:
        self.cfg = cell_config(cfg)
        D = self.cfg.geometry.dim
        self.dim = D
        self.drive_on = bool(drive)
        L0 = None if initial is None else as_gradient(initial, D, "initial")
        self.schedule: GradientSchedule | None = None

        def target(base: VelocityField) -> VelocityField:
            assert isinstance(base, LinearFlow)
            self.schedule = GradientSchedule(base.x_c, D, L0, base.v_c)
            return self.schedule

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.exp = Experiment(self.cfg, target=target)
        assert self.schedule is not None and self.exp.domain is not None
        self.dt = float(self.exp.derived.dt)
        self.reference_speed = float(self.exp.derived.U)
        self.drive: ScheduleDrive | None = None
        if self.drive_on:
            d = self.exp.domain
            self.drive = ScheduleDrive(self.schedule, (d.bc_lo, d.bc_hi))
            self.exp.sim.add(self.drive)
        self.calls = 0
        self.target_step = float(self.exp.step)

    # -- construction ------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path, **kw: Any) -> MicroCell:
        """A cell from an experiment file (boundary method, linear flow)."""
        from ..io.config import load_experiment

        return cls(load_experiment(path), **kw)

    @classmethod
    def from_parts(cls, initial: object | None = None, drive: bool = True,
                   **sections: Any) -> MicroCell:  # fmt: skip
        """A cell from section objects or dicts, as
        :meth:`vrheo.experiment.Experiment.from_parts` (``flow`` defaults to
        the boundary method in simple shear at ``gamma_dot = 1``; ``run``
        needs no length)."""
        from ..io.config import validate_experiment

        data = {
            k: v.model_dump() if hasattr(v, "model_dump") else v
            for k, v in sections.items()
        }
        data.setdefault("flow", {"preset": "simple_shear", "gamma_dot": 1.0})
        run = data.setdefault("run", {})
        if run.get("steps") is None and run.get("time") is None:
            run["steps"] = 1  # the calls set the length
        return cls(validate_experiment(data), initial=initial, drive=drive)

    # -- the call ------------------------------------------------------------
    @property
    def time(self) -> float:
        """The cell's simulated time."""
        return float(self.exp.sim.state.time)

    @property
    def step(self) -> int:
        """Completed steps."""
        return int(self.exp.step)

    def steps_for(self, duration: float) -> int:
        """Steps of a call of ``duration`` [time]: the cell's clock follows the
        caller's (the rounding of one call is made up by the next)."""
        if not (math.isfinite(duration) and duration > 0):
            raise ConfigError("duration", duration, "a time > 0")
        end = self.target_step + duration / self.dt
        return max(0, round(end) - self.step)

    def advance(
        self,
        L: object,
        duration: float,
        ramp: bool = False,
        discard: float = 0.0,
    ) -> CellResponse:
        """Impose ``L`` for ``duration`` and measure the core's response.

        Args:
            L: (D, D) macro velocity gradient ``L_ab = dv_a/dx_b`` [1/time].
            duration: micro time of the call [time] (rounded to steps; the
                rounding is carried to the next call).
            ramp: ramp linearly from the gradient in force to ``L`` over the
                call (a macro gradient interpolated in time) instead of
                jumping to it.
            discard: time at the start of the call left out of the averages
                (the core's adjustment to a new gradient) [time].

        Returns:
            :class:`CellResponse` over the window after ``discard``.
        """
        Lm = as_gradient(L, self.dim)
        self._check_speed(Lm)
        n = self.steps_for(duration)
        if not (math.isfinite(discard) and 0.0 <= discard < duration):
            raise ConfigError("discard", discard, f"a time in [0, duration={duration})")
        n_skip = min(n - 1, round(discard / self.dt)) if n > 0 else 0
        assert self.schedule is not None
        self.schedule.set(Lm, ramp=duration if ramp else 0.0)
        self.target_step += duration / self.dt
        rec = self.exp.recorder
        t0 = time.perf_counter()
        rec.rows.clear()  # keep memory bounded: a call needs its own window
        self.exp.sim.run(n_skip)
        first = len(rec.rows)
        before = (rec.map.count.copy(), rec.map.mass.copy(), rec.map.mom.copy())
        self.exp.sim.run(n - n_skip)
        wall = time.perf_counter() - t0
        self.calls += 1
        stress, err, n_eff = self._window_stress(rec.rows[first:])
        return CellResponse(
            stress=stress,
            stress_error=err,
            n_eff=n_eff,
            n_samples=len(rec.rows) - first,
            gradient=self._window_gradient(before),
            imposed=self.schedule.at(self.time)[: self.dim, : self.dim].copy(),
            time=self.time,
            steps=n,
            wall_s=wall,
        )

    def _check_speed(self, L: np.ndarray) -> None:
        """Warn when ``L`` drives the shell faster than the reference flow that
        set ``dt`` (the time step may then be too large)."""
        cfg = self.cfg
        inner = cfg.core_lengths + 2 * cfg.geometry.l_bc
        U = max_linear_speed(
            L[: self.dim, : self.dim], cfg.box_lengths, inner, cfg.flow_center()
        )
        if 1.5 * self.reference_speed < U:
            warnings.warn(
                f"MicroCell.advance: |L| drives the shell at {U:.3g}, above the "
                f"reference flow's {self.reference_speed:.3g} that set dt = "
                f"{self.dt:.3g}; set a larger reference gradient in [flow]",
                RuntimeWarning,
                stacklevel=3,
            )

    def _window_stress(self, rows: list[list[float]]):
        """Mean, error and smallest ``n_eff`` of the stress components."""
        D = self.dim
        cols = self.exp.recorder.columns
        stress = np.full((D, D), math.nan)
        err = np.full((D, D), math.nan)
        if not rows:
            return stress, err, 0.0
        arr = np.asarray(rows, dtype=np.float64)
        n_eff = math.inf
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            for a in range(D):
                for b in range(D):
                    x = arr[:, cols.index(f"sigma_{'xyz'[a]}{'xyz'[b]}")]
                    m = mean_with_error(x, equilibrate=False)
                    stress[a, b], err[a, b] = m.mean, m.sem
                    if math.isfinite(m.n_eff):
                        n_eff = min(n_eff, m.n_eff)
        return stress, err, (n_eff if math.isfinite(n_eff) else float(len(rows)))

    def _window_gradient(self, before: tuple[np.ndarray, ...]) -> np.ndarray:
        """Linear fit of the core's velocity map accumulated in the window."""
        vm = self.exp.recorder.map
        count = vm.count - before[0]
        mass = vm.mass - before[1]
        mom = vm.mom - before[2]
        D = self.dim
        if np.count_nonzero(count) < D + 1:
            return np.full((D, D), math.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            v = mom / mass[:, None]
        G, _, _ = fit_linear_field(vm.centres(), np.nan_to_num(v), count, D)
        return G

    # -- state ----------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything an exact restart needs (particles, measurement
        accumulators, the gradient schedule and the drive)."""
        assert self.schedule is not None
        d = self.exp.state_dict()
        d.update(self.schedule.state_dict())
        if self.drive is not None:
            d.update(self.drive.state_dict())
        d["cell/counters"] = np.array([self.calls], dtype=np.int64)
        d["cell/target_step"] = np.array([self.target_step])
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        assert self.schedule is not None
        self.exp.load_state_dict(d)
        self.schedule.load_state_dict(d)
        if self.drive is not None:
            self.drive.load_state_dict(d)
        self.calls = int(np.asarray(d["cell/counters"])[0])
        self.target_step = float(np.asarray(d["cell/target_step"])[0])

    def config_text(self) -> str:
        """The cell's resolved config and options as JSON text."""
        return json.dumps(
            {
                "format": CELL_FORMAT,
                "config": self.cfg.model_dump(mode="json"),
                "drive": self.drive_on,
            }
        )

    def save(self, path: str | Path) -> Path:
        """Write the cell to the ``.npz`` file ``path`` atomically."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        save_arrays(path, self.state_dict(), self.config_text())
        return path

    @classmethod
    def load(cls, path: str | Path, seed: int | None = None) -> MicroCell:
        """The cell saved at ``path``; it continues bitwise as the saved one
        would have. ``seed``: a warm start, see :meth:`warm_copy`."""
        arrays, text = load_checkpoint(path)
        cell = cls.from_text(text, seed=seed)
        cell.load_state_dict(arrays)
        if seed is not None:
            cell._reseed(seed)
        return cell

    @classmethod
    def from_text(cls, text: str, seed: int | None = None) -> MicroCell:
        """A fresh cell of the config in :meth:`config_text` (``seed``: replace
        the run's seed)."""
        from ..io.config import validate_experiment

        meta = json.loads(text)
        if meta.get("format") != CELL_FORMAT:
            raise ConfigError("format", meta.get("format"), repr(CELL_FORMAT))
        data = meta["config"]
        if seed is not None:
            data["run"]["seed"] = int(seed)
        return cls(validate_experiment(data), drive=bool(meta["drive"]))

    def warm_copy(self, seed: int) -> MicroCell:
        """A new cell starting from this one's particles (e.g. relaxed at
        rest), with its own random streams (``seed``) and no calls made: the
        equilibration is paid once for a family of cells."""
        cell = MicroCell.from_text(self.config_text(), seed=seed)
        cell.load_state_dict(self.state_dict())
        cell._reseed(seed)
        return cell

    def _reseed(self, seed: int) -> None:
        """New random streams from ``seed`` (pair noise, shell resets)."""
        self.exp.sim.seed = int(seed)
        self.calls = 0
