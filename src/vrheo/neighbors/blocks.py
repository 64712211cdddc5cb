"""Coloured blocks: race-free, thread-count-independent scatter over a half list.

The pair passes visit each pair once (a half Verlet list, ``j > i``) and add
the pair's share to both ends. To do that in parallel without atomics, and
with results that do not depend on the number of threads, the box is cut into
blocks at least ``r_list`` wide (the list radius), ``n_k = 3 floor(L_k / (3
r_list))`` on each cut axis (``block_grid``: usually x alone, so the blocks
are stripes), and the blocks are coloured by their index modulo 3 on each
cut axis (3, 9 or 27 colours).

A block's rows write only to particles within ``r_list`` of the block (at the
positions of the list build). Two distinct blocks of one colour are at least
two block widths apart on some axis, periodic and Lees-Edwards images
included (the sliding image shifts both blocks alike), so those regions do
not overlap: the blocks of one colour can run in parallel. Colours run one
after the other, and the rows of a block in index order, so every particle's
sum is accumulated in one fixed order: bitwise the same on any number of
threads. ARCHITECTURE.md, "Parallelism and reproducibility".
"""

from __future__ import annotations

import numpy as np

from .cell_list import bin_particles

#: fewest blocks of one colour (the parallel width of a pass) before a further
#: axis is cut: each cut axis triples the colours, i.e. the parallel regions
#: (and barriers) per pass, which cost dearly on a busy machine
MIN_BLOCKS_PER_COLOUR = 4


def block_grid(L: np.ndarray, dim: int, r_list: float) -> np.ndarray:
    """Blocks per axis, (3,) int64.

    An axis that is cut has a multiple of 3 blocks, each >= ``r_list`` wide;
    an axis not cut has one. Axes at least ``6 r_list`` long (so that a cut
    puts two or more blocks in a colour) are cut in order x, y, z until a
    colour holds at least ``MIN_BLOCKS_PER_COLOUR`` blocks: stripes (3
    colours) in most boxes, columns (9) or cubes (27) in small ones, one
    block (serial) in a box under ``6 r_list`` on every axis.
    """
    nb = np.ones(3, dtype=np.int64)
    per_colour = 1
    for k in range(dim):
        m = int(np.floor(L[k] / (3.0 * r_list)))
        if m < 2:
            continue  # a cut would add colours, not parallel width
        nb[k] = 3 * m
        per_colour *= m
        if per_colour >= MIN_BLOCKS_PER_COLOUR:
            break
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
            ``colour_blocks[colour_start[c]:colour_start[c+1]]`` (3, 9 or 27
            colours).
        block_start, block_particles: the particles of block ``b`` are
            ``block_particles[block_start[b]:block_start[b+1]]``, increasing.
    """

    def __init__(self, L: np.ndarray, dim: int, r_list: float, n: int) -> None:
        self.L = np.asarray(L, dtype=np.float64)
        self.dim = dim
        self.nb = block_grid(self.L, dim, r_list)
        self.colour_start, self.colour_blocks = colour_order(self.nb)
        n_blocks = int(np.prod(self.nb))
        self.block_start = np.zeros(n_blocks + 1, dtype=np.int64)
        self.block_of = np.zeros(n, dtype=np.int32)
        self.block_particles = np.zeros(n, dtype=np.int32)

    def build(self, pos: np.ndarray) -> None:
        """Sort the particles of ``pos`` (N,3) into blocks (counting sort)."""
        n = pos.shape[0]
        if self.block_of.shape[0] != n:
            self.block_of = np.zeros(n, dtype=np.int32)
            self.block_particles = np.zeros(n, dtype=np.int32)
        bin_particles(
            pos,
            self.L,
            self.nb,
            self.dim,
            self.block_of,
            self.block_start,
            self.block_particles,
        )

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the block arrays."""
        return int(
            self.block_start.nbytes
            + self.block_of.nbytes
            + self.block_particles.nbytes
            + self.colour_start.nbytes
            + self.colour_blocks.nbytes
        )
