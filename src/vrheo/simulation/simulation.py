"""The simulation loop.

Per-step order (modified velocity Verlet, docs/theory.md section 6)::

    kick_drift        v <- v + dt/2m f ; v~ <- v + lambda dt/m f ; r <- r + dt v ;
                      wrap (Lees-Edwards aware)
    box update        Lees-Edwards offset advances (no-op for a periodic box)
    step += 1         the forces below use the pair noise of the new step
    neighbour list    rebuilt (and particles re-sorted) when 2 max|dr| plus the
                      Lees-Edwards image drift exceeds the skin
    density           d_i by summation (self term included), Tait p_i
    forces            SDPD pair forces with v~ (and the whole-box pair virial
                      on the steps a sampler asks for it), then the force
                      operations (bonds, body forces) in the order added
    final_kick        v <- v + dt/2m f
    post-step ops     the operations whose trigger fires, by category:
                      constraints (wall bounce-back), samplers, updaters
                      (velocity imposition in the shell), writers;
                      insertion order inside a category (vrheo.operations)

Random numbers are keyed on (seed, stream, step, tags), so trajectories are
bitwise reproducible for a given seed whatever the number of threads.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any, cast

import numpy as np

from ..errors import ConfigError, SimulationUnstable
from ..integrate.timestep import TimeStepLimits, choose_time_step, time_step_limits
from ..integrate.verlet import final_kick, kick_drift
from ..neighbors.verlet import NeighborList, default_skin
from ..operations import (
    CATEGORY_ORDER,
    ForceOperation,
    Operation,
    Trigger,
    category_of,
)
from ..physics.fluid import SDPDFluid
from ..physics.sdpd import compute_density, compute_sdpd_forces
from ..physics.sdpd_pair import PairParams
from ..rng import STREAM_SDPD, step_key
from ..state import PER_PARTICLE, State


class Simulation:
    """An SDPD simulation of a state with a fluid.

    Args:
        state: particles and box.
        fluid: the SDPD fluid (kernel support, EOS, viscosity, kT).
        dt: time step; ``None`` picks the recommended step of docs/theory.md section 6.
        seed: seed of the counter-based random numbers (any int >= 0).
        skin: Verlet-list skin [length]; default ``default_skin`` (the
            measured cheapest: ``h sqrt(K_D dt v_fast / h)``, v_fast the flow
            speed plus three thermal speeds, within [0.075 h, 0.3 h]).
        v_flow: the largest imposed flow speed, used for the dt limits.
        force_dt: accept a dt above the stability limit.
        rho_bounds: relative density bounds (rho/rho0) outside which the run
            stops as unstable.
        predictor_lambda: Groot-Warren lambda of the velocity predictor
            ``v~ = v + lambda dt/m f`` entering the dissipative force. Default
            0.5: measured equipartition error < 0.5 % up to dt = 1.6e-3 for the
            paper fluid, whereas lambda = 1 (docs/theory.md section 6, LAMMPS fix sph)
            runs 6.6 % cold at the automatic dt (0.8 % at dt = 1e-4); see
            docs/validation.md.
    """

    #: the image across the y faces slides along x (Lees-Edwards): the pair
    #: passes' stripes must not be cut along x (``neighbors.blocks``)
    SLIDING_Y_FACES = False

    def __init__(
        self,
        state: State,
        fluid: SDPDFluid,
        dt: float | None = None,
        seed: int = 0,
        skin: float | None = None,
        v_flow: float = 0.0,
        force_dt: bool = False,
        rho_bounds: tuple[float, float] = (0.5, 2.0),
        predictor_lambda: float = 0.5,
    ) -> None:
        _check_system(state, fluid, seed)
        self.state = state
        self.fluid = fluid
        self.seed = int(seed)
        self.v_flow = float(v_flow)
        m_min = float(state.mass.min())
        self.limits: TimeStepLimits = time_step_limits(
            fluid.h, fluid.c, fluid.eta, fluid.rho0, fluid.kT, m_min, self.v_flow
        )
        self.dt = _checked_dt(choose_time_step(dt, self.limits), self.limits, force_dt)
        if skin is None:
            v_fast = self.v_flow + 3.0 * math.sqrt(fluid.kT / m_min)
            skin = default_skin(fluid.h, state.dim, self.dt, v_fast)
        self.skin = float(skin)
        if self.skin < 0:
            raise ConfigError("skin", skin, "a skin >= 0")
        self.rho_bounds = (rho_bounds[0] * fluid.rho0, rho_bounds[1] * fluid.rho0)
        self.L = state.box.L3
        self.nlist = NeighborList(
            self.L, state.dim, fluid.h, self.skin, state.n, sliding=self.SLIDING_Y_FACES
        )
        # post-step operations: (category rank, insertion number, trigger, op)
        self._scheduled: list[tuple[int, int, Trigger, Operation]] = []
        self._operations: tuple[Operation, ...] = ()  # in run order
        self._n_added = 0
        self.force_operations: list[ForceOperation] = []
        self.reorder_callbacks: list[Callable[[np.ndarray], None]] = []
        # Lees-Edwards: x offset of the image above the top y face and the
        # velocity jump gamma_dot L_y across it (both 0 for a periodic box)
        self.le_offset = 0.0
        self.le_dv = 0.0
        self._le_offset_at_build = 0.0
        # Groot-Warren predictor v~ = v + lam dt/m f (docs/theory.md section 6)
        self.lam = float(predictor_lambda)
        if not 0.0 <= self.lam <= 1.0:
            raise ConfigError("predictor_lambda", predictor_lambda, "0 <= lambda <= 1")
        w0, f0 = fluid.kernel_prefactors()
        self._w0, self._f0 = w0, f0
        self._forces_valid = False
        # the pair virial summed in the force pass on the steps where an
        # operation asks for it (``wants_pair_virial(step)``), over its
        # ``pair_virial_grid`` (a ``measure.stress.BinGrid``; None or one exact
        # bin: the whole box): one row per block of the list (n_blocks, 27)
        # by part, or (n_blocks, 18) the total and its random part when no
        # asking operation needs the parts (``pair_virial_parts`` False:
        # Green-Kubo); per bin for a grid of several bins, with the whole
        # box's total and random part beside it when a total-only operation
        # asks on the same step. ``pair_virial_mode``,
        # ``pair_virial_grid`` and ``pair_virial_whole_box`` (the rows are the
        # whole box's) say what the pass of ``pair_virial_step`` summed
        # (``_virial_request``)
        self.pair_virial_whole_box = False
        self.pair_virial: np.ndarray | None = None
        self.pair_virial_bins: np.ndarray | None = None
        self.pair_virial_step = -1
        self.pair_virial_mode = 0
        self.pair_virial_grid: Any = None
        self._virial_buffers: dict[int, np.ndarray] = {}
        self._bin_buffer = np.zeros((1, 1, 3, 3, 3))
        self._no_bins = np.zeros((1, 1, 3, 3, 3))
        self._no_virial = np.zeros((0, 27))

    # -- set-up ----------------------------------------------------------------
    def add(self, op: object, trigger: Trigger | None = None) -> None:
        """Add an operation: a post-step ``Operation`` and/or a ``ForceOperation``.

        A post-step operation fires on ``trigger`` (default: every
        ``op.period`` steps at phase ``op.phase``, 0 if absent) and runs in
        the order of its ``category`` (``vrheo.operations``), so the order of
        ``add`` calls matters only inside a category.
        """
        if hasattr(op, "attach"):
            op.attach(self)
        if isinstance(op, ForceOperation):
            self.force_operations.append(op)
        if trigger is None and isinstance(op, Operation):
            trigger = Trigger(int(op.period), int(getattr(op, "phase", 0)))
        if trigger is not None and callable(op):
            rank = CATEGORY_ORDER.index(category_of(op))
            entry = (rank, self._n_added, trigger, cast(Operation, op))
            self._n_added += 1
            self._scheduled.append(entry)
            self._scheduled.sort(key=lambda e: (e[0], e[1]))
            self._operations = tuple(e[3] for e in self._scheduled)
        self._forces_valid = False

    def remove(self, op: object) -> None:
        """Remove an operation added with :meth:`add` (its post-step and force
        parts). Removing a force operation marks the forces stale."""
        n = len(self._scheduled)
        self._scheduled = [e for e in self._scheduled if e[3] is not op]
        found = len(self._scheduled) != n
        self._operations = tuple(e[3] for e in self._scheduled)
        if any(f is op for f in self.force_operations):
            self.force_operations = [f for f in self.force_operations if f is not op]
            self._forces_valid = False
            found = True
        if not found:
            raise ConfigError(
                "operation", type(op).__name__, "an operation added to this simulation"
            )

    @property
    def operations(self) -> tuple[Operation, ...]:
        """The post-step operations in the order they run (read-only: use
        :meth:`add` and :meth:`remove`)."""
        return self._operations

    @property
    def time(self) -> float:
        """Simulated time."""
        return self.state.time

    @property
    def step(self) -> int:
        """Number of completed steps."""
        return self.state.step

    # -- the kernels -----------------------------------------------------------
    def _update_neighbors(self) -> None:
        st = self.state
        # a sliding (Lees-Edwards) image moves pairs across the y face by the
        # change of offset: count it against the skin as well
        drift = abs(self.le_offset - self._le_offset_at_build)
        drift = min(drift, self.L[0] - drift)
        if not self.nlist.needs_rebuild(st.pos, extra=drift):
            return
        order = self.nlist.cell_order(st.pos)
        st.permute(order)
        for cb in self.reorder_callbacks:
            cb(order)
        self.nlist.build(st.pos, self.le_offset)
        self._le_offset_at_build = self.le_offset

    def compute_density(self) -> None:
        """Density and pressure of every particle (for the current positions)."""
        st, fl, nl = self.state, self.fluid, self.nlist
        bad = compute_density(
            st.pos,
            st.mass,
            nl.start,
            nl.nbrs,
            *nl.block_arrays,
            nl.blocks.scatter_d,
            self.L,
            st.dim,
            self.le_offset,
            fl.h * fl.h,
            1.0 / fl.h,
            self._w0,
            1.0 / fl.rho0,
            fl.tait_B,
            fl.pb,
            self.rho_bounds[0],
            self.rho_bounds[1],
            st.d,
            st.p,
            st.P,
            st.inv_d,
            st.inv_sqrt_d,
        )
        if bad:
            rho = st.mass * st.d
            raise SimulationUnstable(
                f"step {st.step}: {bad} particle(s) have a density outside "
                f"[{self.rho_bounds[0]:g}, {self.rho_bounds[1]:g}] (min "
                f"{np.nanmin(rho):.4g}, max {np.nanmax(rho):.4g}); likely cause: "
                f"dt = {self.dt:g} too large or c = {self.fluid.c:g} too small for "
                "the flow (keep Mach = U/c below 0.1)"
            )

    def pair_params(self) -> PairParams:
        """``PairParams`` of the pair force for the current step: the one
        record the force pass and the stress drivers read, so that they
        evaluate exactly the same forces (noise amplitudes: docs/theory.md
        section 4.2)."""
        fl = self.fluid
        kT = fl.kT
        a, b = float(fl.a), float(fl.b)
        f0 = float(self._f0)
        return PairParams(
            h2=float(fl.h * fl.h),
            inv_h=float(1.0 / fl.h),
            f0=f0,
            sqrt_f0=math.sqrt(f0),
            a=a,
            b=b,
            c_par=a + b,
            sig_par=math.sqrt(2.0 * kT * (a + b) / self.dt),
            sig_perp=math.sqrt(2.0 * kT * a / self.dt),
            key=np.uint64(step_key(self.seed, STREAM_SDPD, self.state.step)),
            noise_kind=int(fl.noise_kind),
        )

    def compute_forces(self, predictor: bool = False) -> None:
        """Density, pressure and all forces for the current positions.

        With ``predictor`` the dissipative force uses the integrator's
        velocity predictor ``state.vel_pred``, otherwise ``state.vel``.
        """
        st, nl = self.state, self.nlist
        self._update_neighbors()  # may re-sort the state: read arrays after it
        self.compute_density()
        v = st.vel_pred if predictor else st.vel
        mode, grid, total = (
            self._virial_request(st.step) if predictor else (0, None, False)
        )
        lo, hi, width, nb = _grid_arrays(grid)
        virial, bins = self._no_virial, self._no_bins
        if mode in (1, 2, 3) or total:
            virial = self._virial_rows(27 if mode in (1, 3) else 18)
            self.pair_virial = virial
        if mode == 4 and grid is not None:
            if not total:
                virial = self._virial_rows(0)
            shape = (nl.block_arrays[2].shape[0] - 1, grid.n_bins, 3, 3, 3)
            if self._bin_buffer.shape != shape:
                self._bin_buffer = np.zeros(shape)
            else:
                self._bin_buffer[:] = 0.0
            bins = self._bin_buffer
        compute_sdpd_forces(
            st.pos,
            v,
            st.d,
            st.P,
            st.inv_d,
            st.inv_sqrt_d,
            st.tag,
            st.frozen,
            nl.start,
            nl.nbrs,
            *nl.block_arrays,
            nl.blocks.scatter_f,
            self.L,
            st.dim,
            self.le_offset,
            self.le_dv,
            self.pair_params(),
            st.force,
            5 if total else mode,
            virial,
            lo,
            hi,
            width,
            nb,
            bins,
        )
        if mode == 4:
            self.pair_virial_bins = bins.sum(axis=0)  # the blocks in order
        self.pair_virial_step = st.step if mode else -1
        self.pair_virial_mode = mode
        self.pair_virial_whole_box = mode in (1, 2) or total
        self.pair_virial_grid = grid
        for op in self.force_operations:
            op.add_forces(self)
        self._forces_valid = True

    def _virial_rows(self, cols: int) -> np.ndarray:
        """The zeroed (n_blocks, cols) virial rows of this step's force pass
        (one row per block of the neighbour list, reused between steps)."""
        n_rows = self.nlist.block_arrays[2].shape[0] - 1
        buf = self._virial_buffers.get(cols)
        if buf is None or buf.shape[0] != n_rows:
            buf = self._virial_buffers[cols] = np.zeros((n_rows, cols))
        else:
            buf[:] = 0.0
        return buf

    def _virial_request(self, step: int) -> tuple[int, Any, bool]:
        """The fused virial ``step``'s force pass sums (only the step's
        predictor pass asks: the forces the stress samples), its grid, and
        whether the whole box's total comes with a grid: 0 none; the whole
        box (grid None) 1 by part (conservative, dissipative, random), 2 the
        total and its random part ("total only": no other part); the grid
        of the first asking operation, 3 one bin (a region) by part, 4
        several bins by part. A whole-box request by part
        wins; a total-only one shares the step with a grid of several bins
        (mode 4 and the total); an operation not served makes a pass of its
        own."""
        asks = [
            op
            for op in self.operations
            if hasattr(op, "wants_pair_virial") and op.wants_pair_virial(step)
        ]
        box = [op for op in asks if _whole_box(getattr(op, "pair_virial_grid", None))]
        grids = [op for op in asks if op not in box]
        if box and any(getattr(op, "pair_virial_parts", True) for op in box):
            return 1, None, False
        if grids:
            grid = cast(Any, grids[0]).pair_virial_grid
            if grid.n_bins > 1:
                return 4, grid, bool(box)
            if not box:
                return 3, grid, False
        return (2, None, False) if box else (0, None, False)

    # -- the loop --------------------------------------------------------------
    def run(self, n_steps: int) -> None:
        """Advance ``n_steps`` steps."""
        if not (isinstance(n_steps, int | np.integer) and n_steps >= 0):
            raise ConfigError("n_steps", n_steps, "an integer >= 0")
        st = self.state
        if not self._forces_valid:
            self.compute_forces()
        h2 = self.fluid.h**2
        dt = self.dt
        for _ in range(int(n_steps)):
            bad = kick_drift(
                st.pos,
                st.vel,
                st.vel_pred,
                st.force,
                st.mass,
                st.frozen,
                dt,
                self.L,
                st.dim,
                h2,
                self.le_offset,
                self.le_dv,
                self.lam,
            )
            if bad:
                raise SimulationUnstable(
                    f"step {st.step + 1}: {bad} particle(s) moved more than h = "
                    f"{self.fluid.h:g} in one step or have NaN velocities; likely "
                    f"cause: dt = {dt:g} too large (recommended "
                    f"{self.limits.recommended:.3g}) or c = {self.fluid.c:g} too "
                    "small"
                )
            self.state.time += dt
            self._advance_box(dt)
            # the forces of step n+1 use the noise of step n+1
            st.step += 1
            self.compute_forces(predictor=True)
            final_kick(st.vel, st.force, st.mass, st.frozen, dt)
            for _, _, trigger, op in self._scheduled:
                if st.step % trigger.period == trigger.phase:
                    op(self)
        self._forces_valid = True

    # -- exact restart -----------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything an exact restart needs, as NumPy arrays (for checkpoints).

        The counter-based random numbers carry no hidden state, so the
        particle arrays (in their current order), the forces of the last step,
        the neighbour-list reference positions and a few scalars suffice:
        restoring them continues the run bitwise identically.
        """
        out = self.state.copy_arrays()
        out["index_of_tag"] = self.state.index_of_tag.copy()
        out["nlist_pos_ref"] = self.nlist.pos_ref.copy()
        out["scalars"] = np.array(
            [
                self.state.step,
                self.state.time,
                self.le_offset,
                self.le_dv,
                self._le_offset_at_build,
                self.dt,
                self.seed,
                self.nlist.n_builds,
            ],
            dtype=np.float64,
        )
        out["seed"] = np.array(self.seed, dtype=np.int64)
        out["step"] = np.array(self.state.step, dtype=np.int64)
        out["forces_valid"] = np.array(int(self._forces_valid), dtype=np.int64)
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore a ``state_dict`` (same particle count and fluid)."""
        st = self.state
        if data["pos"].shape != st.pos.shape:
            raise ConfigError(
                "checkpoint.pos", data["pos"].shape, f"shape {st.pos.shape}"
            )
        for name in PER_PARTICLE:
            setattr(st, name, np.ascontiguousarray(data[name]).copy())
        st.index_of_tag = np.asarray(data["index_of_tag"]).copy()
        sc = data["scalars"]
        st.step = int(data["step"])
        st.time = float(sc[1])
        self.le_offset, self.le_dv = float(sc[2]), float(sc[3])
        self._le_offset_at_build = float(sc[4])
        self.dt = float(sc[5])
        self.seed = int(data["seed"])
        # rebuild the list exactly as it was: same reference positions, same
        # (already cell-sorted) order, no re-sorting
        self.nlist.build(
            np.ascontiguousarray(data["nlist_pos_ref"]).copy(), self._le_offset_at_build
        )
        self.nlist.n_builds = int(sc[7])
        self._forces_valid = bool(int(data["forces_valid"]))
        self.pair_virial_step = -1

    def _advance_box(self, dt: float) -> None:
        """Hook for deforming/sliding boxes (Lees-Edwards); nothing by default."""

    def invalidate_forces(self) -> None:
        """Mark forces stale (call after editing positions by hand)."""
        self._forces_valid = False
        self.pair_virial_step = -1


def _whole_box(grid: Any) -> bool:
    """A fused-virial grid that is the whole box (None, or one exact bin)."""
    return grid is None or bool(grid.exact_box)


_NO_GRID = (np.zeros(3), np.zeros(3), np.zeros(3), np.ones(3, dtype=np.int64))


def _grid_arrays(grid: Any) -> tuple[np.ndarray, ...]:
    """``(lo, hi, width, nb)`` of a fused-virial grid for the force kernel
    (``hi = lo + nb width``, as the separate binned pass computes it)."""
    if grid is None:
        return _NO_GRID
    nb = np.asarray(grid.nb, dtype=np.int64)
    hi = grid.hi if grid.n_bins == 1 else grid.lo + nb * grid.width
    return grid.lo, np.asarray(hi, dtype=np.float64), grid.width, nb


def _check_system(state: State, fluid: SDPDFluid, seed: int) -> None:
    """The fluid's dimension, the seed and the box edges (each > 2h)."""
    if fluid.dim != state.dim:
        raise ConfigError("fluid.dim", fluid.dim, f"the box dimension {state.dim}")
    if not (isinstance(seed, int | np.integer) and 0 <= seed < 2**63):
        raise ConfigError("seed", seed, "an integer in [0, 2^63)")
    for k, Lk in enumerate(state.box.lengths):
        if Lk <= 2.0 * fluid.h:
            raise ConfigError(
                f"box.lengths[{k}]",
                Lk,
                f"a box edge > 2h = {2 * fluid.h:g} (the kernel support h must "
                "be below half the box)",
            )


def _checked_dt(dt: float, limits: TimeStepLimits, force_dt: bool) -> float:
    """``dt`` if it is a step > 0 within the stability limit (or forced); a
    warning above the recommended step."""
    if not (dt > 0 and math.isfinite(dt)):
        raise ConfigError("dt", dt, "a time step > 0")
    if dt > limits.stability and not force_dt:
        raise ConfigError(
            "dt",
            dt,
            f"dt <= {limits.stability:.3g}, the stability limit "
            f"min(0.25 h/(c+v_max), 0.04 rho0 h^2/eta); pass force_dt=True to "
            "override",
        )
    if dt > limits.recommended:
        warnings.warn(
            f"dt = {dt:g} is above the recommended {limits.recommended:.3g} "
            "(0.1 h/(c+v_max), 0.02 rho0 h^2/eta)",
            stacklevel=3,
        )
    return float(dt)
