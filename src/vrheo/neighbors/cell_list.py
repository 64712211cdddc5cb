"""O(N) cell list by counting sort into contiguous (CSR) arrays.

The box is cut into ``n_k = floor(L_k / r_cut)`` cells per axis (at least one),
so that every pair closer than ``r_cut`` lies in the same or an adjacent cell.
With fewer than three cells on an axis the periodic stencil would visit a
cell twice; the stencil is reduced per axis so that each neighbour cell is
visited exactly once (boxes only 1-2 cells wide work).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def cell_grid(L: np.ndarray, dim: int, r_cut: float, reach: int = 1) -> np.ndarray:
    """Number of cells per axis, (3,) int64 (1 on the unused z axis in 2D).

    Cells are at least ``r_cut / reach`` wide, so a stencil of ``reach``
    cells each way holds every pair closer than ``r_cut``.
    """
    nc = np.ones(3, dtype=np.int64)
    for k in range(dim):
        nc[k] = max(1, int(np.floor(L[k] * reach / r_cut)))
    return nc


@njit(cache=True)
def bin_particles(pos, L, nc, dim, cell_of, cell_start, cell_particles):
    """Counting sort of particles into cells.

    Args:
        pos: (N,3) positions inside [0, L).
        L: (3,) box lengths; nc: (3,) cells per axis; dim: 2 or 3.
        cell_of: (N,) int32 out, linear cell index of each particle.
        cell_start: (n_cells+1,) int64 out, CSR offsets.
        cell_particles: (N,) int32 out, particle indices sorted by cell
            (stable: increasing index within a cell).
    """
    n = pos.shape[0]
    ncell = nc[0] * nc[1] * nc[2]
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        c = 0
        for k in range(dim - 1, -1, -1):
            ck = np.int64(pos[i, k] / L[k] * nc[k])
            if ck >= nc[k]:
                ck = nc[k] - 1
            elif ck < 0:
                ck = 0
            c = c * nc[k] + ck
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        cell_particles[fill[c]] = i
        fill[c] += 1


@njit(inline="always", cache=True)
def stencil_range(nck, reach):
    """First offset and count of the per-axis stencil without duplicates."""
    if nck >= 2 * reach + 1:
        return -reach, 2 * reach + 1
    return 0, nck


class CellList:
    """Cell list of a periodic box for a cutoff ``r_cut``.

    ``reach`` = 2 halves the cell size (5^D stencil): fewer candidate pairs
    per particle (15.6 instead of 27 cell volumes in 3D).

    Attributes:
        nc: (3,) cells per axis.
        cell_start: CSR offsets, ``cell_particles[cell_start[c]:cell_start[c+1]]``
            are the particles of cell ``c``.
    """

    def __init__(
        self, L: np.ndarray, dim: int, r_cut: float, n: int, reach: int = 1
    ) -> None:
        self.L = np.asarray(L, dtype=np.float64)
        self.dim = dim
        self.r_cut = float(r_cut)
        self.reach = int(reach)
        self.nc = cell_grid(self.L, dim, r_cut, self.reach)
        self.n_cells = int(np.prod(self.nc))
        self.cell_start = np.zeros(self.n_cells + 1, dtype=np.int64)
        # int32 (4 bytes a particle each): the list's memory counts per particle
        self.cell_of = np.zeros(n, dtype=np.int32)
        self.cell_particles = np.zeros(n, dtype=np.int32)

    def build(self, pos: np.ndarray) -> None:
        """Sort the particles of ``pos`` (N,3) into cells."""
        n = pos.shape[0]
        if self.cell_of.shape[0] != n:
            self.cell_of = np.zeros(n, dtype=np.int32)
            self.cell_particles = np.zeros(n, dtype=np.int32)
        bin_particles(
            pos,
            self.L,
            self.nc,
            self.dim,
            self.cell_of,
            self.cell_start,
            self.cell_particles,
        )
