"""Velocity imposition in Omega_bc and the optional buffer thermostat.

docs/theory.md section 8. Every ``N_u`` steps (``period``), each mobile particle
``i`` currently in Omega_bc gets

.. math::
    \\mathbf v_i \\leftarrow \\bar{\\mathbf v}(\\mathbf r_i) + \\delta\\mathbf v_i,
    \\qquad \\delta\\mathbf v_i \\sim N(0, k_BT/m_i\\,\\mathbf I_D),

so that ``<v> = v_bar`` and ``<|v - v_bar|^2> = D kT/m`` in Omega_bc. Positions
are untouched (open boundary; mass is conserved by periodicity); momentum is
deliberately not conserved. The Gaussians come from
``vrheo.rng.particle_gaussians`` on ``STREAM_VELOCITY_RESET`` keyed on
``(seed, step, tag)``: reproducible, independent of array order and threads.

Variant ``keep_peculiar=True``: the thermal part already carried by the
particles is kept and only the *local mean* is corrected. Relative to
``v_bar`` the "current peculiar velocity" ``v_i - v_bar(r_i)`` would make the
reset the identity, so the peculiar velocity is taken relative to the current
local mean flow: with ``u_c = <v - v_bar>_c`` the mass-weighted mean deviation
of the Omega_bc particles in the same cell ``c`` (cubic cells of edge ~h),

.. math::  \\mathbf v_i \\leftarrow \\mathbf v_i - \\mathbf u_{c(i)}
    = \\bar{\\mathbf v}(\\mathbf r_i) + [\\mathbf v_i - \\bar{\\mathbf v}(\\mathbf r_i)
      - \\mathbf u_{c(i)}],

which restores ``<v>_c = v_bar`` and removes only the cell's centre-of-mass
fluctuation (a fraction ``1/n_c`` of its thermal energy).

Chains (``chain_tags`` set, ``chain_mode = "centre_of_mass"``): a chain whose
centre of mass lies in Omega_bc is reset as a whole at its centre, its beads'
velocities relative to the centre kept (``flow.chain_reset``); chain beads are
left out of the bead-wise reset. ``chain_mode = "beads"`` resets chain beads
like any other particle.

Buffer thermostat (``buffer_kT`` not None): every ``buffer_period`` steps
the peculiar velocities of the mobile buffer particles are resampled about
their cell's mean velocity ``u_c`` (mass-weighted, cells of edge ~h) with a
momentum-conserving, variance-exact draw on ``STREAM_THERMOSTAT``:

.. math::
    \\mathbf v_i \\leftarrow \\mathbf u_c + \\sqrt{\\tfrac{n_c}{n_c-1}}\\,
    (\\sigma_i\\boldsymbol\\xi_i - \\overline{\\sigma\\boldsymbol\\xi}_c),\\quad
    \\sigma_i = \\sqrt{k_BT_0/m_i},

``\\overline{\\sigma\\xi}_c`` the mass-weighted cell mean; the cell momentum is
unchanged and, for equal masses, ``<|v_i - u_c|^2> = D k_BT_0/m``. Cells with a
single buffer particle are left alone. It is a local Andersen-type
(Lowe-Andersen in spirit) thermostat that does not damp the buffer flow.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import ConfigError
from ..rng import STREAM_THERMOSTAT, STREAM_VELOCITY_RESET, particle_gaussians
from .chain_reset import chain_centres, reset_chain_velocities
from .domain import REGION_BC, REGION_BUFFER, FlowDomain, classify_regions
from .fields import VelocityField, as_field, check_divergence

if TYPE_CHECKING:
    from ..operations import SimulationView
    from ..state import State


@njit(cache=True)
def cell_means(pos, values, weights, rows, lo, cell, ncell, dim, mean, count):
    """Weighted mean of ``values`` over the ``rows`` that share a cell.

    Args:
        pos: (N, 3) positions. values: (N, 3). weights: (N,) (masses).
        rows: (M,) int64 particle rows taking part.
        lo: (3,) grid origin. cell: (3,) cell edges. ncell: (3,) int64 cells
            per axis (third = 1 in 2D).
        mean: (M, 3) output, the mean of the cell of each row.
        count: (M,) int64 output, the number of rows in that cell.
    """
    ncells = ncell[0] * ncell[1] * ncell[2]
    s = np.zeros((ncells, 3))
    w = np.zeros(ncells)
    nc = np.zeros(ncells, dtype=np.int64)
    cid = np.empty(rows.shape[0], dtype=np.int64)
    for k in range(rows.shape[0]):
        i = rows[k]
        c = 0
        for a in range(dim):
            q = math.floor((pos[i, a] - lo[a]) / cell[a])
            if q < 0:
                q = 0
            elif q >= ncell[a]:
                q = ncell[a] - 1
            c = c * ncell[a] + q
        if dim == 2:
            c = c * ncell[2]
        cid[k] = c
        wi = weights[i]
        s[c, 0] += wi * values[i, 0]
        s[c, 1] += wi * values[i, 1]
        s[c, 2] += wi * values[i, 2]
        w[c] += wi
        nc[c] += 1
    for k in range(rows.shape[0]):
        c = cid[k]
        inv = 1.0 / w[c]
        mean[k, 0] = s[c, 0] * inv
        mean[k, 1] = s[c, 1] * inv
        mean[k, 2] = s[c, 2] * inv
        count[k] = nc[c]


def _cell_grid(lengths: np.ndarray, dim: int, target: float):
    """Cells of edge >= ``target`` tiling the box: (cell (3,), ncell (3,))."""
    ncell = np.ones(3, dtype=np.int64)
    cell = np.ones(3)
    for a in range(dim):
        ncell[a] = max(1, int(lengths[a] // target))
        cell[a] = lengths[a] / ncell[a]
    return cell, ncell


#: how chains are reset in Omega_bc
CHAIN_MODES = ("beads", "centre_of_mass")


class VelocityImposition:
    """Post-step operation imposing ``v_bar`` in Omega_bc every ``period`` steps.

    Args:
        field: target field ``v_bar`` (a ``VelocityField``, a callable on (N, 3)
            positions, or a (D, D) gradient about the origin).
        domain: the ``FlowDomain`` (regions are re-evaluated on the current
            positions at every imposition).
        period: ``N_u``, steps between impositions (>= 1, seed: 10).
        kT: thermal energy of the peculiar velocities, default the fluid's.
        keep_peculiar: keep the particles' thermal velocities and correct only
            the local (cell) mean to ``v_bar`` (see the module docstring).
        buffer_kT: if not None, thermostat the buffer at ``kT_0 = buffer_kT``.
        buffer_period: steps between buffer thermostat calls (default
            ``period``; must be a multiple of nothing, any int >= 1).
        cell_size: edge of the cells of the local means [length], default the
            kernel support h of the fluid.
        seed: seed of the random streams, default the simulation's seed.
        check_div: warn if ``field`` is not divergence-free on Omega_bc's box.
        chain_tags: (n_chains, N_chain) tags of the chains in chain order, or
            None (no chains; settable later).
        chain_mode: ``"centre_of_mass"`` (reset chains whose centre is in
            Omega_bc as a whole, ``flow.chain_reset``) or ``"beads"`` (reset
            their beads like single particles).

    Attributes:
        n_impositions: number of Omega_bc resets done.
        last_counts: (N_core, N_bc, N_0) at the last call.
    """

    #: resets the shell's velocities for the next step
    category = "updater"

    def __init__(
        self,
        field: object,
        domain: FlowDomain,
        period: int = 10,
        kT: float | None = None,
        keep_peculiar: bool = False,
        buffer_kT: float | None = None,
        buffer_period: int | None = None,
        cell_size: float | None = None,
        seed: int | None = None,
        check_div: bool = True,
        chain_tags: np.ndarray | None = None,
        chain_mode: str = "beads",
    ) -> None:
        if not (isinstance(period, int | np.integer) and period >= 1):
            raise ConfigError("period", period, "an integer number of steps >= 1")
        if buffer_period is None:
            buffer_period = period
        if not (isinstance(buffer_period, int | np.integer) and buffer_period >= 1):
            raise ConfigError("buffer_period", buffer_period, "an integer >= 1")
        if kT is not None and not (math.isfinite(kT) and kT >= 0):
            raise ConfigError("kT", kT, "a thermal energy >= 0")
        if buffer_kT is not None and not (math.isfinite(buffer_kT) and buffer_kT >= 0):
            raise ConfigError("buffer_kT", buffer_kT, "a thermal energy >= 0 or None")
        if cell_size is not None and not cell_size > 0:
            raise ConfigError("cell_size", cell_size, "a length > 0")
        if chain_mode not in CHAIN_MODES:
            raise ConfigError("chain_mode", chain_mode, f"one of {CHAIN_MODES}")
        if chain_mode == "centre_of_mass" and keep_peculiar:
            raise ConfigError(
                "keep_peculiar",
                keep_peculiar,
                "false with the centre-of-mass chain reset (it draws the "
                "chains' centre velocities)",
            )
        self.domain = domain
        self.field: VelocityField = as_field(field, domain.dim)
        # the loop calls us every gcd-compatible step: fire on both triggers
        self.imposition_period = int(period)
        self.buffer_period = int(buffer_period)
        self.period = (
            math.gcd(self.imposition_period, self.buffer_period)
            if buffer_kT is not None
            else self.imposition_period
        )
        self.kT = kT
        self.keep_peculiar = bool(keep_peculiar)
        self.buffer_kT = buffer_kT
        self.cell_size = cell_size
        self.seed = seed
        self.chain_tags = chain_tags
        self.chain_mode = chain_mode
        self.n_impositions = 0
        self.n_thermostat = 0
        self.last_counts = np.zeros(3, dtype=np.int64)
        self._region = np.empty(0, dtype=np.int8)
        if check_div:
            check_divergence(self.field, domain.bc_lo, domain.bc_hi)
        self._cell: np.ndarray | None = None
        self._ncell: np.ndarray | None = None

    def attach(self, sim: SimulationView) -> None:
        """Take kT, seed and cell size from the simulation (called by ``sim.add``)."""
        st = sim.state
        if st.dim != self.domain.dim:
            raise ConfigError("domain.dim", self.domain.dim, f"the state's {st.dim}")
        if not np.allclose(st.box.lengths, self.domain.box.lengths):
            raise ConfigError(
                "domain.box", self.domain.box.lengths, f"the state's {st.box.lengths}"
            )
        if self.kT is None:
            self.kT = float(sim.fluid.kT)
        if self.seed is None:
            self.seed = int(sim.seed)
        size = sim.fluid.h if self.cell_size is None else self.cell_size
        self._cell, self._ncell = _cell_grid(self.domain.lengths, st.dim, size)

    # -- the operation -----------------------------------------------------------
    def classify(self, state: State) -> np.ndarray:
        """Region codes of the current positions (also stored in ``last_counts``)."""
        pos = state.pos
        if self._region.shape[0] != pos.shape[0]:
            self._region = np.empty(pos.shape[0], dtype=np.int8)
        d = self.domain
        self.last_counts = classify_regions(
            pos, d.core_lo, d.core_hi, d.bc_lo, d.bc_hi, d.dim, self._region
        )
        return self._region

    def __call__(self, sim: SimulationView) -> None:
        """Impose (and thermostat) for the step just completed."""
        if self._cell is None:  # called without sim.add
            self.attach(sim)
        st = sim.state
        region = self.classify(st)
        mobile = st.frozen == 0
        if st.step % self.imposition_period == 0:
            reset = (region == REGION_BC) & mobile
            chains = self._whole_chains()
            if chains is not None:
                beads = st.index_of_tag[chains]  # (n_chains, N_chain) rows
                reset[beads.ravel()] = False
                self.impose_chains(sim, chains, beads)
            self.impose(st, np.flatnonzero(reset))
            self.n_impositions += 1
        if self.buffer_kT is not None and st.step % self.buffer_period == 0:
            rows = np.flatnonzero((region == REGION_BUFFER) & mobile)
            self.thermostat(st, rows)
            self.n_thermostat += 1

    def impose(self, st: State, rows: np.ndarray) -> None:
        """``v = v_bar + delta v`` on ``rows`` (or the local-mean correction)."""
        if rows.size == 0:
            return
        dim = self.domain.dim
        pos = st.pos
        vel = st.vel
        mass = st.mass
        vbar = self.field(pos[rows])
        if self.keep_peculiar:
            dev = np.zeros_like(vel)
            dev[rows] = vel[rows] - vbar
            mean = np.empty((rows.size, 3))
            count = np.empty(rows.size, dtype=np.int64)
            cell_means(
                pos, dev, mass, rows, np.zeros(3), self._cell, self._ncell, dim,
                mean, count,
            )  # fmt: skip
            vel[rows, :dim] -= mean[:, :dim]
            return
        tags = st.tag[rows]
        xi = particle_gaussians(self.seed, STREAM_VELOCITY_RESET, st.step, tags, dim)
        sigma = np.sqrt(self.kT / mass[rows])
        vel[rows, :dim] = vbar[:, :dim] + sigma[:, None] * xi

    def _whole_chains(self) -> np.ndarray | None:
        """The chain tags when chains are reset whole, else None."""
        ct = self.chain_tags
        if self.chain_mode == "centre_of_mass" and ct is not None and ct.size:
            return ct
        return None

    def impose_chains(
        self, sim: SimulationView, ct: np.ndarray, beads: np.ndarray
    ) -> None:
        """Reset the chains whose centre of mass is in Omega_bc as a whole:
        ``v_i += v_bar(R_c) + delta V_c - V_c`` (``flow.chain_reset``).
        ``ct``: (n_chains, N_chain) tags of the chains, ``beads`` their rows."""
        st = sim.state
        d = self.domain
        n = ct.shape[0]
        com = np.empty((n, 3))
        vcom = np.empty((n, 3))
        mtot = np.empty(n)
        chain_centres(
            st.pos, st.vel, st.mass, st.index_of_tag, ct, sim.L, d.dim, com,
            vcom, mtot,
        )  # fmt: skip
        where = np.empty(n, dtype=np.int8)
        classify_regions(com, d.core_lo, d.core_hi, d.bc_lo, d.bc_hi, d.dim, where)
        sel = (where == REGION_BC) & np.all(st.frozen[beads] == 0, axis=1)
        if not sel.any():
            return
        target = np.zeros((int(sel.sum()), 3))
        target[:, : d.dim] = self.field(com[sel])[:, : d.dim]
        xi = particle_gaussians(
            self.seed, STREAM_VELOCITY_RESET, st.step, ct[sel, 0], d.dim
        )
        target[:, : d.dim] += np.sqrt(self.kT / mtot[sel])[:, None] * xi
        reset_chain_velocities(st.vel, beads[sel], vcom[sel], target, d.dim)

    def thermostat(self, st: State, rows: np.ndarray) -> None:
        """Momentum-conserving cell resampling of the buffer at ``buffer_kT``."""
        if rows.size == 0:
            return
        dim = self.domain.dim
        pos = st.pos
        vel = st.vel
        mass = st.mass
        n = pos.shape[0]
        origin = np.zeros(3)
        u = np.empty((rows.size, 3))
        count = np.empty(rows.size, dtype=np.int64)
        cell_means(pos, vel, mass, rows, origin, self._cell, self._ncell, dim, u, count)
        tags = st.tag[rows]
        xi = particle_gaussians(self.seed, STREAM_THERMOSTAT, st.step, tags, dim)
        noise = np.zeros((n, 3))
        noise[rows, :dim] = np.sqrt(self.buffer_kT / mass[rows])[:, None] * xi
        nbar = np.empty((rows.size, 3))
        cell_means(
            pos, noise, mass, rows, origin, self._cell, self._ncell, dim, nbar, count
        )
        ok = count > 1
        scale = np.sqrt(count[ok] / (count[ok] - 1.0))[:, None]
        r = rows[ok]
        vel[r, :dim] = u[ok, :dim] + scale * (noise[r, :dim] - nbar[ok, :dim])
