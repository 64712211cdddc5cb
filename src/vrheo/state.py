"""Particle state: structure of float64 arrays, C-contiguous, three columns.

Particles are re-sorted in cell order when the neighbour list is rebuilt
(memory locality), so array order changes during a run; ``tag`` is the stable
identity. ``index_of_tag[t]`` gives the current row of the particle tagged t.
"""

from __future__ import annotations

import numpy as np

from .errors import ConfigError
from .geometry.box import Box
from .geometry.reorder import take_rows

PER_PARTICLE = (
    "pos",
    "vel",
    "force",
    "vel_pred",
    "d",
    "p",
    "P",
    "mass",
    "typeid",
    "tag",
    "frozen",
)


class State:
    """Positions, velocities, forces, density, pressure, mass, type, tag.

    Args:
        box: the periodic box.
        pos: (N, D) or (N, 3) positions [length].
        vel: (N, D) or (N, 3) velocities [length/time]; zeros if omitted.
        mass: scalar or (N,) masses [mass].
        typeid: (N,) integer type ids (0 = solvent by convention).
        frozen: (N,) bool, True for wall particles (not integrated).
    """

    def __init__(
        self,
        box: Box,
        pos: np.ndarray,
        vel: np.ndarray | None = None,
        mass: float | np.ndarray = 1.0,
        typeid: np.ndarray | None = None,
        frozen: np.ndarray | None = None,
    ) -> None:
        self.box = box
        pos = np.asarray(pos, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] not in (box.dim, 3):
            raise ConfigError("pos", pos.shape, f"an (N, {box.dim}) array")
        n = pos.shape[0]
        self.pos = np.zeros((n, 3))
        self.pos[:, : box.dim] = pos[:, : box.dim]
        self.pos = box.wrap(self.pos)
        self.vel = np.zeros((n, 3))
        if vel is not None:
            vel = np.asarray(vel, dtype=np.float64)
            if vel.shape[0] != n:
                raise ConfigError("vel", vel.shape, f"{n} rows like pos")
            self.vel[:, : box.dim] = vel[:, : box.dim]
        self.force = np.zeros((n, 3))
        self.vel_pred = np.zeros((n, 3))
        self.d = np.zeros(n)
        self.p = np.zeros(n)
        self.P = np.zeros(n)
        self.inv_d = np.zeros(n)
        self.inv_sqrt_d = np.zeros(n)
        self.mass = np.ascontiguousarray(
            np.broadcast_to(np.asarray(mass, dtype=np.float64), (n,))
        ).copy()
        if np.any(~(self.mass > 0)):
            raise ConfigError("mass", float(self.mass.min()), "masses > 0")
        self.typeid = (
            np.zeros(n, dtype=np.int32)
            if typeid is None
            else np.asarray(typeid, dtype=np.int32).copy()
        )
        self.tag = np.arange(n, dtype=np.int64)
        self.frozen = (
            np.zeros(n, dtype=np.uint8)
            if frozen is None
            else np.asarray(frozen, dtype=np.uint8).copy()
        )
        self.index_of_tag = np.arange(n, dtype=np.int64)
        self.step = 0
        self.time = 0.0

    @property
    def n(self) -> int:
        """Number of particles (fluid and frozen)."""
        return self.pos.shape[0]

    @property
    def dim(self) -> int:
        """Spatial dimension."""
        return self.box.dim

    @property
    def mobile(self) -> np.ndarray:
        """Boolean mask of integrated (non-frozen) particles."""
        return self.frozen == 0

    def permute(self, order: np.ndarray) -> None:
        """Reorder every per-particle array by ``order`` (new row k = old order[k])."""
        order = np.ascontiguousarray(order, dtype=np.int64)
        for name in PER_PARTICLE:
            setattr(self, name, take_rows(getattr(self, name), order))
        self.index_of_tag[self.tag] = np.arange(self.n, dtype=np.int64)

    def by_tag(self, name: str) -> np.ndarray:
        """A per-particle array in tag order (copy), e.g. ``by_tag("pos")``."""
        out = np.empty_like(getattr(self, name))
        out[self.tag] = getattr(self, name)
        return out

    def copy_arrays(self) -> dict[str, np.ndarray]:
        """All per-particle arrays (copies) plus step and time, for checkpoints."""
        out = {name: getattr(self, name).copy() for name in PER_PARTICLE}
        return out
