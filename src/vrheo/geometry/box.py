"""Periodic rectangular simulation box (2D or 3D).

All particle arrays are stored with three columns; in 2D the third column is
zero and ignored by every kernel, which keeps one code path for both
dimensions. The box is always periodic on every axis: walls are made of frozen
particles, not of box faces.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import ConfigError


@dataclass(frozen=True)
class Box:
    """A periodic box ``[0, L_x) x [0, L_y) (x [0, L_z))``.

    Args:
        lengths: edge lengths [length], 2 or 3 values, each > 0.
    """

    lengths: tuple[float, ...]
    dim: int = field(init=False)

    def __post_init__(self) -> None:
        lengths = tuple(float(x) for x in self.lengths)
        if len(lengths) not in (2, 3):
            raise ConfigError("box.lengths", self.lengths, "2 or 3 edge lengths")
        for k, x in enumerate(lengths):
            if not (np.isfinite(x) and x > 0):
                raise ConfigError(f"box.lengths[{k}]", x, "a finite length > 0")
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "dim", len(lengths))

    @property
    def L3(self) -> np.ndarray:
        """Edge lengths as a (3,) float64 array (L_z = 1 in 2D, never used)."""
        out = np.ones(3)
        out[: self.dim] = self.lengths
        return out

    @property
    def volume(self) -> float:
        """Area in 2D, volume in 3D."""
        return float(np.prod(self.lengths))

    def wrap(self, pos: np.ndarray) -> np.ndarray:
        """Positions folded into the box (returns a new array)."""
        out = np.array(pos, dtype=np.float64, copy=True)
        wrap_positions(out, self.L3, self.dim)
        return out

    def minimum_image(self, dr: np.ndarray) -> np.ndarray:
        """Minimum-image separation vectors (NumPy, for analysis)."""
        out = np.array(dr, dtype=np.float64, copy=True)
        L = np.asarray(self.lengths)
        out[..., : self.dim] -= L * np.round(out[..., : self.dim] / L)
        return out


@njit(cache=True)
def wrap_positions(pos, L, dim):
    """Fold positions (N,3) into [0, L) in place."""
    for i in range(pos.shape[0]):
        for k in range(dim):
            x = pos[i, k]
            if x >= L[k] or x < 0.0:
                x -= L[k] * np.floor(x / L[k])
                if x >= L[k]:  # round-off at the upper edge
                    x -= L[k]
                pos[i, k] = x
