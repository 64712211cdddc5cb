"""Core / boundary-condition / buffer decomposition of a periodic box.

docs/theory.md section 8 (seed sec. III.A). Per axis the periodic domain is
``[0, L_tot)`` with ``L_tot = l + 2 l_bc + 2 l_0``:

* core ``Omega``: ``[l_0 + l_bc, l_0 + l_bc + l]`` on every axis (rheology is
  measured here);
* ``Omega_bc``: the box ``[l_0, l_0 + 2 l_bc + l]^D`` minus the core (the
  target velocity is imposed there);
* buffer ``Omega_0``: the rest (free SDPD, absorbs the mismatch between the
  imposed flow and periodicity).

Particle counts scale as ``N_core ~ l^D``, ``N_bc ~ (l + 2 l_bc)^D - l^D``,
``N_0 ~ L_tot^D - (l + 2 l_bc)^D`` (replacing seed eqs. 7-8). Membership is a
function of the current positions: :func:`classify_regions` is re-evaluated
whenever it is needed (particles move freely between regions).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import ConfigError
from ..geometry.box import Box
from ..geometry.lattice import lattice_positions, maxwell_boltzmann
from ..state import State

if TYPE_CHECKING:
    from ..physics.fluid import SDPDFluid
    from .fields import VelocityField

REGION_CORE = 0
REGION_BC = 1
REGION_BUFFER = 2
REGION_NAMES = {"core": REGION_CORE, "bc": REGION_BC, "buffer": REGION_BUFFER}


@njit(cache=True)
def classify_regions(pos, core_lo, core_hi, bc_lo, bc_hi, dim, region):
    """Region code of every particle: 0 core, 1 Omega_bc, 2 buffer.

    Args:
        pos: (N, 3) positions in the box [length].
        core_lo, core_hi: (3,) core bounds (half-open ``[lo, hi)``).
        bc_lo, bc_hi: (3,) bounds of the outer box of Omega_bc.
        dim: 2 or 3.
        region: (N,) int8 output.

    Returns:
        (3,) int64 counts (N_core, N_bc, N_0).
    """
    counts = np.zeros(3, dtype=np.int64)
    for i in range(pos.shape[0]):
        in_core = True
        in_bc = True
        for a in range(dim):
            x = pos[i, a]
            if x < core_lo[a] or x >= core_hi[a]:
                in_core = False
            if x < bc_lo[a] or x >= bc_hi[a]:
                in_bc = False
        code = REGION_CORE if in_core else (REGION_BC if in_bc else REGION_BUFFER)
        region[i] = code
        counts[code] += 1
    return counts


def _per_axis(value: object, dim: int, key: str, allow_zero: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).ravel()
    if arr.size == 1:
        arr = np.full(dim, float(arr[0]))
    if arr.size != dim:
        raise ConfigError(key, value, f"a scalar or {dim} values (one per axis)")
    ok = arr >= 0 if allow_zero else arr > 0
    if not np.all(np.isfinite(arr) & ok):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(key, value, f"finite lengths {bound}")
    return arr


def box_lengths(l, l_bc, l_0) -> np.ndarray:
    """Box edges ``l + 2 l_bc + 2 l_0`` of the boundary-condition box
    (core, shell on both sides, buffer on both sides; docs/theory.md section 8)."""
    return (
        np.asarray(l, dtype=np.float64) + 2.0 * np.asarray(l_bc) + 2.0 * np.asarray(l_0)
    )


class FlowDomain:
    """Geometry of the arbitrary-flow boundary condition.

    Args:
        l: core edge length(s) [length], scalar or one per axis.
        l_bc: width of Omega_bc [length] (seed: 2h), scalar or per axis.
        l_0: width of the buffer [length] (seed: 3.75h), scalar or per axis
            (0 allowed: no buffer).
        dx: particle spacing [length]; number density ``1/dx^D``.
        dim: 2 or 3.

    Attributes:
        box: the periodic ``Box`` of edges ``l + 2 l_bc + 2 l_0``.
        core_lo, core_hi, bc_lo, bc_hi: (3,) region bounds.
        center: (3,) centre of the box (= centre of the core).
    """

    def __init__(self, l, l_bc, l_0, dx: float, dim: int) -> None:
        if dim not in (2, 3):
            raise ConfigError("dim", dim, "2 or 3")
        if not (math.isfinite(dx) and dx > 0):
            raise ConfigError("dx", dx, "a spacing > 0")
        self.dim = int(dim)
        self.dx = float(dx)
        self.l = _per_axis(l, dim, "l", allow_zero=False)
        self.l_bc = _per_axis(l_bc, dim, "l_bc", allow_zero=False)
        self.l_0 = _per_axis(l_0, dim, "l_0", allow_zero=True)
        self.lengths = box_lengths(self.l, self.l_bc, self.l_0)
        self.box = Box(tuple(self.lengths))
        self.core_lo = np.zeros(3)
        self.core_hi = np.ones(3)
        self.bc_lo = np.zeros(3)
        self.bc_hi = np.ones(3)
        self.core_lo[:dim] = self.l_0 + self.l_bc
        self.core_hi[:dim] = self.l_0 + self.l_bc + self.l
        self.bc_lo[:dim] = self.l_0
        self.bc_hi[:dim] = self.l_0 + 2.0 * self.l_bc + self.l
        if dim == 2:  # z is ignored; make the bounds admit z = 0
            self.core_lo[2] = self.bc_lo[2] = -1.0
        self.center = np.zeros(3)
        self.center[:dim] = 0.5 * self.lengths

    # -- geometry ----------------------------------------------------------------
    @property
    def volumes(self) -> dict[str, float]:
        """Region volumes (areas in 2D): core, bc, buffer, total."""
        v_core = float(np.prod(self.l))
        v_inner = float(np.prod(self.l + 2.0 * self.l_bc))
        v_tot = float(np.prod(self.lengths))
        return {
            "core": v_core,
            "bc": v_inner - v_core,
            "buffer": v_tot - v_inner,
            "total": v_tot,
        }

    def expected_counts(self, n_total: int | None = None) -> dict[str, float]:
        """Particle counts implied by the volumes at uniform density.

        ``n_total`` defaults to ``V_tot / dx^D``.
        """
        vol = self.volumes
        n = vol["total"] / self.dx**self.dim if n_total is None else n_total
        return {k: n * vol[k] / vol["total"] for k in ("core", "bc", "buffer")}

    def classify(self, pos: np.ndarray) -> np.ndarray:
        """(N,) int8 region codes (REGION_CORE/BC/BUFFER) of (N, 3) positions."""
        region = np.empty(pos.shape[0], dtype=np.int8)
        classify_regions(
            np.ascontiguousarray(pos, dtype=np.float64),
            self.core_lo,
            self.core_hi,
            self.bc_lo,
            self.bc_hi,
            self.dim,
            region,
        )
        return region

    def counts(self, pos: np.ndarray) -> dict[str, float]:
        """N_core, N_bc, N_0 and the overhead ratios for (N, 3) positions.

        Returns a dict with ``N_core``, ``N_bc``, ``N_0``, ``N_total``,
        ``buffer_overhead`` (``N_0/N_core``) and ``total_overhead``
        (``(N_bc + N_0)/N_core``).
        """
        region = np.empty(pos.shape[0], dtype=np.int8)
        c = classify_regions(
            np.ascontiguousarray(pos, dtype=np.float64),
            self.core_lo,
            self.core_hi,
            self.bc_lo,
            self.bc_hi,
            self.dim,
            region,
        )
        n_core, n_bc, n_0 = (int(v) for v in c)
        return {
            "N_core": n_core,
            "N_bc": n_bc,
            "N_0": n_0,
            "N_total": n_core + n_bc + n_0,
            "buffer_overhead": n_0 / n_core if n_core else math.inf,
            "total_overhead": (n_bc + n_0) / n_core if n_core else math.inf,
        }

    def stagnation_point(self, placement: str = "core") -> np.ndarray:
        """Centre ``x_c`` of a linear flow, (3,).

        ``"core"``: the box centre (stagnation point inside the core).
        ``"outside"``: the lower outer corner of Omega_bc (``x = l_0`` per axis),
        outside the core, for the stagnation-free variant of planar extension
        (seed Fig. 2): the core then sees ``v_bar = L (x - x_c)`` with no zero.
        """
        if placement == "core":
            return self.center.copy()
        if placement == "outside":
            out = np.zeros(3)
            out[: self.dim] = self.l_0
            return out
        raise ConfigError("placement", placement, "'core' or 'outside'")

    # -- filling -----------------------------------------------------------------
    def build(
        self,
        fluid: SDPDFluid,
        seed: int,
        kT: float | None = None,
        lattice: str | None = None,
        field: VelocityField | Callable[[np.ndarray], np.ndarray] | None = None,
        flow_init: str = "bc",
        positions: np.ndarray | None = None,
        velocities: np.ndarray | None = None,
    ) -> State:
        """A filled ``vrheo.State``: lattice, mass ``rho0 V/N``, MB velocities.

        Args:
            fluid: an ``SDPDFluid`` (``rho0``, ``kT``, ``dim``).
            seed: seed of the velocity draw.
            kT: temperature of the draw, default ``fluid.kT``.
            lattice: ``lattice_positions`` kind (default square / cubic).
            field: target velocity field ``v_bar`` (callable on (N, 3)); if given
                it is added to the thermal velocities where ``flow_init`` says.
            flow_init: ``"bc"`` (Omega_bc only), ``"inner"`` (core and
                Omega_bc: the core starts at its steady target) or ``"all"``.
            positions: (N, 3) positions instead of the lattice (a start from
                a saved frame); ``velocities``: theirs (then no field is
                added: they carry the flow already).
        """
        fdim = fluid.dim
        if fdim != self.dim:
            raise ConfigError("fluid.dim", fdim, f"the domain dimension {self.dim}")
        if flow_init not in ("bc", "inner", "all"):
            raise ConfigError("flow_init", flow_init, "'bc', 'inner' or 'all'")
        if positions is None:
            pos = lattice_positions(self.box, self.dx, lattice)
        else:
            pos = np.ascontiguousarray(positions, dtype=np.float64)
        n = pos.shape[0]
        rho0 = fluid.rho0
        mass = rho0 * self.box.volume / n
        kT = fluid.kT if kT is None else float(kT)
        if velocities is not None:
            vel = np.array(velocities, dtype=np.float64)
            return State(self.box, pos, vel, mass=mass)
        vel = maxwell_boltzmann(n, self.dim, kT, mass, seed)
        if field is not None:
            region = self.classify(pos)
            if flow_init == "bc":
                sel = region == REGION_BC
            elif flow_init == "inner":
                sel = region != REGION_BUFFER
            else:
                sel = np.ones(n, dtype=bool)
            vbar = np.asarray(field(pos[sel]))
            vel[sel, : self.dim] += vbar[:, : self.dim]

        return State(self.box, pos, vel, mass=mass)

    def __repr__(self) -> str:
        return (
            f"FlowDomain(l={self.l.tolist()}, l_bc={self.l_bc.tolist()}, "
            f"l_0={self.l_0.tolist()}, dx={self.dx}, dim={self.dim})"
        )
