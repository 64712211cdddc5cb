"""Coloured blocks: race-free, thread-count-independent scatter over a half list.

The pair passes visit each pair once (a half Verlet list, ``j > i``) and add
the pair's share to both ends. To do that in parallel without atomics, and
with results that do not depend on the number of threads, there are two
layouts, chosen from the box alone (``block_grid``):

- Stripes. A box whose longest axis is at least ``3 MIN_BLOCKS_PER_COLOUR
  r_list`` long (the list radius) is cut along that axis into ``n = 3
  floor(L / (3 r_list))`` stripes at least ``r_list`` wide, coloured by their
  index modulo 3. A stripe's rows write only to particles within ``r_list``
  of the stripe (at the positions of the list build); two stripes of one
  colour are two stripe widths apart, periodic images included, so the
  stripes of one colour run in parallel, the 3 colours one after the other.
  In a Lees-Edwards box the stripes are cut along y or z, never x (the image
  across the y faces slides along x).
- Private chunks. A smaller box is not cut: its rows are split into
  ``PRIVATE_CHUNKS`` runs of about equal list length, each writing to its own
  scatter buffer (``scatter_d``, ``scatter_f``), and the pair passes sum the
  buffers of every particle in chunk order afterwards. One parallel region a
  pass instead of one per colour, which a small box (short passes, where
  every barrier shows) needs; the buffers cost ``32 PRIVATE_CHUNKS`` bytes a
  particle, in such boxes only.

Either way the rows of a block run in index order and the blocks and chunks do
not depend on the thread count, so every particle's sum is accumulated in one
fixed order: bitwise the same on any number of threads. ARCHITECTURE.md,
"Parallelism and reproducibility".
"""

from __future__ import annotations

import numpy as np

from .cell_list import bin_particles

#: fewest stripes of one colour (the parallel width of a pass) for the stripe
#: layout; a box too short for it runs private chunks
MIN_BLOCKS_PER_COLOUR = 4

#: row chunks of a box without stripes, each with a private scatter buffer
#: (the parallel width there; fixed, so the sums do not depend on the threads)
PRIVATE_CHUNKS = 8


def block_grid(
    L: np.ndarray, dim: int, r_list: float, sliding: bool = False
) -> np.ndarray:
    """Blocks per axis, (3,) int64: ``3 floor(L_k / (3 r_list))`` stripes on
    the longest axis ``k`` (the first of equal ones) when that gives at least
    ``MIN_BLOCKS_PER_COLOUR`` stripes a colour, else one block (private
    chunks).

    ``sliding``: a Lees-Edwards box, whose image across the y faces is shifted
    along x: a pair across those faces joins particles at unrelated x, so
    stripes along x would not be independent; x is never cut there.
    """
    nb = np.ones(3, dtype=np.int64)
    lengths = np.asarray(L[:dim], dtype=np.float64).copy()
    if sliding:
        lengths[0] = 0.0
    k = int(np.argmax(lengths))
    m = int(np.floor(L[k] / (3.0 * r_list)))
    if m >= MIN_BLOCKS_PER_COLOUR:
        nb[k] = 3 * m
    return nb


def colour_order(nb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Blocks grouped by colour: ``(colour_start, colour_blocks)`` in CSR form.

    The colour of block ``(bx, by, bz)`` is ``bx%3 + 3 (by%3) + 9 (bz%3)``;
    colours without blocks are left out, and within a colour the blocks are
    in increasing linear index (x fastest), the linear index of
    ``cell_list.bin_particles``.
    """
    bz, by, bx = np.meshgrid(
        np.arange(nb[2]), np.arange(nb[1]), np.arange(nb[0]), indexing="ij"
    )
    colour = ((bx % 3) + 3 * (by % 3) + 9 * (bz % 3)).ravel()
    blocks = np.argsort(colour, kind="stable").astype(np.int64)
    counts = np.bincount(colour, minlength=27)
    counts = counts[counts > 0]
    start = np.zeros(counts.shape[0] + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    return start, blocks


class ColouredBlocks:
    """Particles by block and blocks by colour, rebuilt with the Verlet list.

    Attributes:
        nb: (3,) blocks per axis.
        colour_start, colour_blocks: the blocks of colour ``c`` are
            ``colour_blocks[colour_start[c]:colour_start[c+1]]`` (3 colours
            of stripes, or one of private chunks).
        block_start, block_particles: the particles of block ``b`` are
            ``block_particles[block_start[b]:block_start[b+1]]``, increasing.
        private: no stripes: ``PRIVATE_CHUNKS`` row chunks (one colour)
            with private buffers instead.
        scatter_d, scatter_f: (chunks, N) and (chunks, N, 3) scatter buffers
            of the density and force passes when ``private``, else empty
            (0, 1) and (0, 1, 3): the pair passes test ``shape[0] > 0``.
    """

    def __init__(
        self, L: np.ndarray, dim: int, r_list: float, n: int, sliding: bool = False
    ) -> None:
        self.L = np.asarray(L, dtype=np.float64)
        self.dim = dim
        self.nb = block_grid(self.L, dim, r_list, sliding)
        n_blocks = int(np.prod(self.nb))
        self.private = n_blocks == 1
        if self.private:
            self.colour_start = np.array([0, PRIVATE_CHUNKS], dtype=np.int64)
            self.colour_blocks = np.arange(PRIVATE_CHUNKS, dtype=np.int64)
            n_blocks = PRIVATE_CHUNKS
        else:
            self.colour_start, self.colour_blocks = colour_order(self.nb)
        self.block_start = np.zeros(n_blocks + 1, dtype=np.int64)
        self.block_of = np.zeros(n, dtype=np.int32)
        self.block_particles = np.zeros(n, dtype=np.int32)
        self.scatter_d = np.zeros((0, 1))
        self.scatter_f = np.zeros((0, 1, 3))

    def build(self, pos: np.ndarray, start: np.ndarray) -> None:
        """Sort the particles of ``pos`` (N,3) into blocks (counting sort);
        in a one-block box, cut the rows into chunks of about equal length
        in the list ``start`` (CSR offsets of the build)."""
        n = pos.shape[0]
        if self.block_of.shape[0] != n:
            self.block_of = np.zeros(n, dtype=np.int32)
            self.block_particles = np.zeros(n, dtype=np.int32)
        if self.private:
            self._chunk_rows(start)
            return
        bin_particles(
            pos,
            self.L,
            self.nb,
            self.dim,
            self.block_of,
            self.block_start,
            self.block_particles,
        )

    def _chunk_rows(self, start: np.ndarray) -> None:
        """Rows 0..N-1 in ``PRIVATE_CHUNKS`` runs of about equal list length."""
        n = self.block_particles.shape[0]
        target = np.linspace(0.0, float(start[n]), PRIVATE_CHUNKS + 1)
        bounds = np.searchsorted(start[: n + 1], target[1:-1], side="left")
        self.block_start[0] = 0
        self.block_start[1:-1] = bounds
        self.block_start[-1] = n
        if self.scatter_d.shape[1] != n:
            # rows in index order: set once per particle count
            self.block_particles[:] = np.arange(n, dtype=np.int32)
            self.scatter_d = np.zeros((PRIVATE_CHUNKS, n))
            self.scatter_f = np.zeros((PRIVATE_CHUNKS, n, 3))

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the block arrays."""
        return int(
            self.block_start.nbytes
            + self.block_of.nbytes
            + self.block_particles.nbytes
            + self.colour_start.nbytes
            + self.colour_blocks.nbytes
            + self.scatter_d.nbytes
            + self.scatter_f.nbytes
        )
