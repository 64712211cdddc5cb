"""Verlet (neighbour) lists with a skin, built from a cell list.

Half lists in CSR form: particle ``i`` holds every ``j > i`` with
``|r_ij| < r_cut + skin`` at build time, in a deterministic order (stencil
cells in fixed order, particles by index), so each pair is listed once. A
row lists the pairs within ``r_cut`` at build time first, then the skin's,
each group in scan order: the pair passes skip the pairs beyond ``r_cut``
(a fifth to a half of the 3D entries, by the skin), and grouped that branch
is predictable. The pair passes add a pair's share to both ends, running
the coloured blocks of ``neighbors.blocks`` (built with the list) one colour
at a time: no races, and results that do not depend on the thread count.
The list stays valid while no particle has moved more than ``skin / 2``
since the build.

Lees-Edwards boxes pass ``le_offset`` (the x shift of the image above the top
y face); it is zero for a plain periodic box.

Storage (``NeighborList.nbrs``): in 2D ``off[k]`` is ``j`` itself (int32).
In 3D the list holds 16-bit offsets ``off[k] = j - i`` (1 ..
``MAX_OFFSET``). The particles are sorted in cell order at each build, so
almost every listed ``j`` is close to ``i`` in index. The few pairs
whose offset does not fit (pairs across the periodic faces of the slowest
cell axis, in large boxes) hold the escape value 0 and their ``j`` in a
second, int32 list ``far``, row ``i``'s from ``fstart[i]``, in the
list's order. A pair pass reads them with ``listed_neighbour`` and sees the
same ``j`` sequence as a plain int32 list, so sums keep their order: 2 bytes
an entry instead of 4 (3D: ~220 entries a particle).

Build: one pass over the pairs. The rows are cut into chunks, groups of whole
cells of the cell order (the same regions of space at every build); each
chunk writes its rows one after the other into a region of the list sized
from its entries at the previous build, and the chunks are then moved
together. Only a chunk that outgrew its region (the first build, a
local density change) costs a second pass, which writes every row at the
place its count gives. The list does not depend on the chunks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from .blocks import ColouredBlocks
from .cell_list import CellList, stencil_range


@njit(inline="always", cache=True)
def minimum_image(xi, yi, zi, xj, yj, zj, L, dim, le_offset):
    """Minimum-image r_ij = r_i - r_j (exactly antisymmetric in i, j).

    Positions must lie in the box. With a Lees-Edwards offset, crossing the
    y face shifts x by the offset. Returns (dx, dy, dz, crossing) where
    crossing is -1, 0 or +1: +1 when r_j's image was taken from the periodic
    image above (y_j + L_y, shifted by +offset in x), -1 from below.
    """
    Lx = L[0]
    Ly = L[1]
    dy = yi - yj
    cross = 0
    if dy > 0.5 * Ly:
        dy -= Ly
        cross = 1
    elif dy < -0.5 * Ly:
        dy += Ly
        cross = -1
    dx = xi - xj
    if cross != 0 and le_offset != 0.0:
        dx -= cross * le_offset
        dx -= Lx * np.floor(dx / Lx + 0.5)
    elif dx > 0.5 * Lx:
        dx -= Lx
    elif dx < -0.5 * Lx:
        dx += Lx
    dz = 0.0
    if dim == 3:
        Lz = L[2]
        dz = zi - zj
        if dz > 0.5 * Lz:
            dz -= Lz
        elif dz < -0.5 * Lz:
            dz += Lz
    return dx, dy, dz, cross


#: the largest ``j - i`` the 16-bit list stores; larger ones go to ``far``
MAX_OFFSET = 65535


def listed_neighbour(i, k, off, far, f):
    """Entry ``k`` of row ``i`` of the list ``(off, far)``: ``(j, f')``, where
    ``f`` is the row's next slot in ``far`` (``fstart[i]`` before its first
    entry) and ``f'`` the next one after this entry. Compiled per layout
    (``_listed_neighbour_impl``): a 16-bit list decodes ``j = i + off[k]``
    (escape 0: ``far[f]``), an int32 list holds ``j`` itself."""
    if off.dtype == np.uint16:
        o = int(off[k])
        return (i + o, f) if o != 0 else (int(far[f]), f + 1)
    return int(off[k]), f


@overload(listed_neighbour, inline="always")
def _listed_neighbour_impl(i, k, off, far, f):
    if off.dtype == types.uint16:

        def decode(i, k, off, far, f):
            o = off[k]
            if o != 0:
                return np.int64(i) + np.int64(o), f
            return np.int64(far[f]), f + 1

        return decode

    def plain(i, k, off, far, f):
        return np.int64(off[k]), f

    return plain


#: ``default_skin``: K_D of s = h sqrt(K_D dt v_fast / h), and its bounds in h
SKIN_K = {2: 4.0, 3: 1.7}
SKIN_MIN = 0.075
SKIN_MAX = 0.3


def default_skin(h: float, dim: int, dt: float, v_fast: float) -> float:
    """The Verlet skin that makes a step cheapest [length].

    A skin ``s`` costs the pair passes the pairs of the shell between ``h``
    and ``h + s`` (about linear in ``s``) and saves list builds, one every
    ``s / (2 v dt)`` steps for particles of speed ``v``: the sum is least at
    ``s = h sqrt(K_D dt v_fast / h)``. ``K_2 = 4``, ``K_3 = 1.7`` fit the
    fastest skins measured at dt = 1e-4 and 8e-4 (2D), 1e-4 and 6e-4 (3D),
    with ``v_fast`` the flow speed plus three thermal speeds
    (docs/performance.md, "One-pass list build and a measured skin");
    within [0.075 h, 0.3 h].
    """
    x = math.sqrt(SKIN_K[dim] * dt * v_fast / h)
    return h * min(max(x, SKIN_MIN), SKIN_MAX)


#: headroom of a build chunk's region over its expected entries
CHUNK_HEADROOM = 0.08

#: build chunks: about this many (the parallel width of the one-pass build)
BUILD_CHUNKS = 32


@njit(parallel=True, cache=True)
def scan_into_chunks(
    pos, L, dim, le_offset, nc, reach, cell_start, cell_particles, rc2, rin2,
    chunk_rows, chunk_base, far_base, off, far, counts, far_counts, compact,
    skin_off, skin_far,
):  # fmt: skip
    """One pass over the rows: chunk ``c`` (rows ``chunk_rows[c]`` to
    ``chunk_rows[c+1]``) writes its rows one after the other into
    ``off[chunk_base[c]:chunk_base[c+1]]`` (its far entries into
    ``far[far_base[c]:far_base[c+1]]``) and sets ``counts``, ``far_counts``
    of every row, also past a full region. ``skin_off[c]``, ``skin_far[c]``
    hold a row's skin entries while it is scanned (``_scan``). Returns the
    number of chunks whose entries did not fit (parallel over chunks)."""
    n_chunks = chunk_base.shape[0] - 1
    full = np.zeros(n_chunks, dtype=np.int64)
    for c in prange(n_chunks):
        cur = chunk_base[c]
        fcur = far_base[c]
        for i in range(chunk_rows[c], chunk_rows[c + 1]):
            k, f = _scan(
                i, pos, L, dim, le_offset, nc, reach, cell_start, cell_particles,
                rc2, rin2, off, far, cur, fcur, chunk_base[c + 1],
                far_base[c + 1], compact, skin_off[c], skin_far[c],
            )  # fmt: skip
            counts[i] = k
            far_counts[i] = f
            cur += k
            fcur += f
        if cur > chunk_base[c + 1] or fcur > far_base[c + 1]:
            full[c] = 1
    return full.sum()


@njit(cache=True)
def compact_chunks(arr, chunk_base, row_start, chunk_rows):
    """Move chunk ``c``'s entries from ``arr[chunk_base[c]:]`` to their rows'
    place ``arr[row_start[chunk_rows[c]]:]``, chunks in order (serial: a
    chunk moves to lower addresses, over the region of the one before it,
    which has moved already; requires that every chunk fitted its region)."""
    for c in range(chunk_base.shape[0] - 1):
        lo = row_start[chunk_rows[c]]
        hi = row_start[chunk_rows[c + 1]]
        src = chunk_base[c]
        if src != lo:
            for k in range(hi - lo):
                arr[lo + k] = arr[src + k]


@njit(parallel=True, cache=True)
def fill_neighbors(
    pos, L, dim, le_offset, nc, reach, cell_start, cell_particles, rc2, rin2,
    chunk_rows, start, off, fstart, far, compact, skin_off, skin_far,
):  # fmt: skip
    """Write the neighbours j > i of i into ``off[start[i]:start[i+1]]`` (and
    the far ones into ``far[fstart[i]:fstart[i+1]]``, module docstring),
    parallel over the chunks of ``scan_into_chunks``."""
    for c in prange(chunk_rows.shape[0] - 1):
        for i in range(chunk_rows[c], chunk_rows[c + 1]):
            _scan(
                i, pos, L, dim, le_offset, nc, reach, cell_start, cell_particles,
                rc2, rin2, off, far, start[i], fstart[i], start[i + 1],
                fstart[i + 1], compact, skin_off[c], skin_far[c],
            )  # fmt: skip


@njit(inline="always", cache=True)
def _scan(
    i, pos, L, dim, le_offset, nc, reach, cell_start, cell_particles, rc2, rin2,
    off, far, offset, far_offset, limit, far_limit, compact, skin_off, skin_far,
):  # fmt: skip
    """Row ``i``: the listed ``j > i`` written from ``off[offset]`` (far
    ones from ``far[far_offset]``), those within ``sqrt(rin2)`` first, then
    the rest (held in ``skin_off``, ``skin_far`` during the scan, which must
    hold a row's candidates), each group in scan order; entries at or past
    ``limit`` (``far_limit``) counted but not written. Returns
    ``(count, n_far)``."""
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    cx = min(np.int64(xi / L[0] * nc[0]), nc[0] - 1)
    cy = min(np.int64(yi / L[1] * nc[1]), nc[1] - 1)
    cz = 0
    if dim == 3:
        cz = min(np.int64(zi / L[2] * nc[2]), nc[2] - 1)
    ox, nx = stencil_range(nc[0], reach)
    oy, ny = stencil_range(nc[1], reach)
    oz, nz = stencil_range(nc[2], reach) if dim == 3 else (0, 1)
    # With a Lees-Edwards offset the x-neighbours of a cell across the y face
    # are shifted: scan the whole x row there (simple and rare).
    le = le_offset != 0.0
    n_in = 0  # entries within sqrt(rin2), and the far ones among them
    f_in = 0
    n_skin = 0  # the others, held in skin_off / skin_far
    f_skin = 0
    for a in range(nz):
        zc = (cz + oz + a) % nc[2]
        for b in range(ny):
            yraw = cy + oy + b
            yc = yraw % nc[1]
            crosses = le and (yraw < 0 or yraw >= nc[1])
            xs = nx
            x0 = ox
            if crosses:
                xs = nc[0]
                x0 = 0
            for c in range(xs):
                xc = (cx + x0 + c) % nc[0] if not crosses else c
                cell = (zc * nc[1] + yc) * nc[0] + xc
                for s in range(cell_start[cell], cell_start[cell + 1]):
                    j = cell_particles[s]
                    if j <= i:  # half list: the pair is listed at its lower index
                        continue
                    xj, yj, zj = pos[j, 0], pos[j, 1], pos[j, 2]
                    dx, dy, dz, cr = minimum_image(
                        xi, yi, zi, xj, yj, zj, L, dim, le_offset
                    )
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 >= rc2:
                        continue
                    o = j - i
                    is_far = compact and o > MAX_OFFSET
                    v = j if not compact else (0 if is_far else o)
                    if r2 < rin2:
                        at = offset + n_in
                        if at < limit:
                            off[at] = v
                        if is_far:
                            if far_offset + f_in < far_limit:
                                far[far_offset + f_in] = j
                            f_in += 1
                        n_in += 1
                    else:
                        skin_off[n_skin] = v
                        n_skin += 1
                        if is_far:
                            skin_far[f_skin] = j
                            f_skin += 1
    _append(off, offset + n_in, limit, skin_off, n_skin)
    _append(far, far_offset + f_in, far_limit, skin_far, f_skin)
    return n_in + n_skin, f_in + f_skin


@njit(inline="always", cache=True)
def _append(dst, at, limit, src, n):
    """``dst[at:at + n] = src[:n]``, the entries at or past ``limit`` not
    written (a row's skin entries after its inside ones)."""
    for q in range(min(n, limit - at)):
        dst[at + q] = src[q]


@njit(cache=True)
def max_displacement_sq(pos, pos_ref, L, dim):
    """max_i |r_i - r_i^ref|^2 with periodic folding (serial, deterministic)."""
    best = 0.0
    for i in range(pos.shape[0]):
        s = 0.0
        for k in range(dim):
            d = pos[i, k] - pos_ref[i, k]
            if d > 0.5 * L[k]:
                d -= L[k]
            elif d < -0.5 * L[k]:
                d += L[k]
            s += d * d
        if s > best:
            best = s
    return best


class NeighborList:
    """Half Verlet list with a skin over a periodic (or Lees-Edwards) box.

    Args:
        L: (3,) box lengths. dim: 2 or 3. r_cut: interaction cutoff (the
            kernel support h). skin: extra list radius; the list is rebuilt
            when a particle has moved more than skin/2.
        n: number of particles. capacity: initial neighbour capacity per
            particle (grown automatically on overflow). sliding: a
            Lees-Edwards box (``neighbors.blocks.block_grid``).

    Attributes:
        start, off, fstart, far: the CSR list, ``off[start[i]:start[i+1]]``
            the ``j > i`` listed with ``i`` as offsets ``j - i``, 0 for one
            in ``far`` (module docstring); ``nbrs`` is ``(off, fstart,
            far)``, what the pair passes take beside ``start``, and ``idx``
            the decoded list (for tests and analysis).
        blocks: the ``ColouredBlocks`` of the build (for the pair passes).
    """

    def __init__(
        self,
        L: np.ndarray,
        dim: int,
        r_cut: float,
        skin: float,
        n: int,
        capacity: int = 64,
        sliding: bool = False,
    ) -> None:
        self.L = np.asarray(L, dtype=np.float64)
        self.dim = dim
        self.r_cut = float(r_cut)
        self.skin = float(skin)
        self.r_list = self.r_cut + self.skin
        # half-width cells for the list build: fewer candidates per particle
        self.cells = CellList(self.L, dim, self.r_list, n, reach=2)
        self.sort_cells = CellList(self.L, dim, self.r_list, n, reach=1)
        self.blocks = ColouredBlocks(self.L, dim, self.r_list, n, sliding)
        self.counts = np.zeros(n, dtype=np.int32)
        self.far_counts = np.zeros(n, dtype=np.int32)
        self.start = np.zeros(n + 1, dtype=np.int64)
        self.fstart = np.zeros(n + 1, dtype=np.int64)
        # 16-bit offsets in 3D (~220 entries a particle); 2D (~34) keeps
        # plain int32 j, where decoding would cost more than it saves
        self.compact = dim == 3
        self._off_dtype = np.uint16 if self.compact else np.int32
        self.off = np.zeros(max(1, n * capacity), dtype=self._off_dtype)
        self.far = np.zeros(16, dtype=np.int32)
        self.pos_ref = np.zeros((n, 3))
        # build chunks: groups of whole sort cells (fixed regions of space),
        # with their rows and entries at the last build
        n_chunks = min(BUILD_CHUNKS, self.sort_cells.n_cells)
        self._chunk_last_rows = np.zeros(n_chunks, dtype=np.int64)
        self._chunk_entries = np.zeros(n_chunks, dtype=np.int64)
        self._chunk_far = np.zeros(n_chunks, dtype=np.int64)
        self.n_builds = 0
        self.n_reallocations = 0
        self.n_second_passes = 0

    def needs_rebuild(self, pos: np.ndarray, extra: float = 0.0) -> bool:
        """True when some particle moved more than skin/2 since the build.

        ``extra`` is a further displacement to count (e.g. the Lees-Edwards
        image drift): rebuild when ``2 max|dr| + extra > skin``.
        """
        if self.n_builds == 0:
            return True
        d2 = max_displacement_sq(pos, self.pos_ref, self.L, self.dim)
        return 2.0 * np.sqrt(d2) + extra > self.skin

    def cell_order(self, pos: np.ndarray) -> np.ndarray:
        """Permutation that sorts particles by cell of the list radius (for
        memory locality; a block's rows then run through its cells in order)."""
        self.sort_cells.build(pos)
        return self.sort_cells.cell_particles.copy()

    def build(self, pos: np.ndarray, le_offset: float = 0.0) -> None:
        """Rebuild the list for positions ``pos`` (N,3).

        One pass over the rows in chunks (``scan_into_chunks``), each writing
        into a region of the list sized from its entries at the previous
        build (``CHUNK_HEADROOM`` more), then the chunks moved together
        (``compact_chunks``). A chunk that outgrew its region (the first
        build, a density change) sends the build to a second pass that writes
        every row at its counted place (``fill_neighbors``). Either way the
        list is the same, entry for entry.
        """
        n = pos.shape[0]
        if self.counts.shape[0] != n:
            self.counts = np.zeros(n, dtype=np.int32)
            self.far_counts = np.zeros(n, dtype=np.int32)
            self.start = np.zeros(n + 1, dtype=np.int64)
            self.fstart = np.zeros(n + 1, dtype=np.int64)
        self.cells.build(pos)
        c = self.cells
        rc2 = self.r_list * self.r_list
        chunk_rows, chunk_base, far_base = self._chunk_regions(pos)
        self._grow("off", int(chunk_base[-1]))
        self._grow("far", int(far_base[-1]))
        args = (pos, self.L, self.dim, le_offset, c.nc, c.reach, c.cell_start)
        args += (c.cell_particles, rc2, self.r_cut * self.r_cut)
        skin_off, skin_far = self._skin_scratch(
            chunk_rows.shape[0] - 1, le_offset != 0.0
        )
        n_full = scan_into_chunks(
            *args,
            chunk_rows,
            chunk_base,
            far_base,
            self.off,
            self.far,
            self.counts,
            self.far_counts,
            self.compact,
            skin_off,
            skin_far,
        )
        self.start[0] = 0
        np.cumsum(self.counts, out=self.start[1:])
        self.fstart[0] = 0
        np.cumsum(self.far_counts, out=self.fstart[1:])
        if n_full == 0:
            compact_chunks(self.off, chunk_base, self.start, chunk_rows)
            compact_chunks(self.far, far_base, self.fstart, chunk_rows)
        else:
            # a chunk outgrew its region: write every row at its place
            total, n_far = int(self.start[-1]), int(self.fstart[-1])
            if total > self.off.shape[0]:
                self._grow("off", int(total * 1.05) + 16)
            if n_far > self.far.shape[0]:
                self._grow("far", int(n_far * 1.05) + 16)
            fill_neighbors(
                *args, chunk_rows, self.start, self.off, self.fstart, self.far,
                self.compact, skin_off, skin_far,
            )  # fmt: skip
            self.n_second_passes += 1
        self._chunk_last_rows = np.diff(chunk_rows)
        self._chunk_entries = np.diff(self.start[chunk_rows])
        self._chunk_far = np.diff(self.fstart[chunk_rows])
        self.blocks.build(pos, self.start)
        self.pos_ref = pos.copy()
        self.n_builds += 1

    def _chunk_regions(
        self, pos: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows and list regions of the build chunks: ``(chunk_rows,
        chunk_base, far_base)``, each (n_chunks + 1,).

        A chunk is a group of whole cells of the cell order (``cell_order``),
        so that a sorted state gives it the same region of space at every
        build: its rows are that region's particles, and its expected entries
        are its last build's, scaled by its rows (none at the first build),
        ``CHUNK_HEADROOM`` more. Unsorted rows give the same
        list, only worse estimates (more second passes).
        """
        sc = self.sort_cells
        sc.build(pos)
        n_chunks = self._chunk_entries.shape[0]
        bounds = np.arange(n_chunks + 1) * sc.n_cells // n_chunks
        chunk_rows = sc.cell_start[bounds].astype(np.int64)
        rows = np.diff(chunk_rows)
        last = self._chunk_last_rows
        if self.n_builds == 0 or last.shape != rows.shape:
            # nothing to go by: the second pass writes the rows in place (the
            # list's pages stay those of its entries, not of guessed regions)
            expected = np.zeros(rows.shape)
            expected_far = np.zeros(rows.shape)
        else:
            # a chunk empty at the last build expects the mean row
            mean_row = self._chunk_entries.sum() / max(1, last.sum())
            scale = rows / np.maximum(last, 1)
            expected = np.where(last > 0, self._chunk_entries * scale, rows * mean_row)
            expected_far = self._chunk_far * scale
        return (
            chunk_rows,
            _regions(expected, CHUNK_HEADROOM, 64),
            _regions(expected_far, CHUNK_HEADROOM, 16),
        )

    def _skin_scratch(
        self, n_chunks: int, sliding: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each build chunk's buffers for a row's skin entries during its
        scan: ``(n_chunks, m)`` of the list's dtype and of int32, with ``m``
        the most candidates a row can have (the stencil's cells, a whole x
        row of cells across a sliding face, times the fullest cell's
        particles), so that a row never overflows them."""
        c = self.cells
        per_axis = [
            stencil_range.py_func(int(c.nc[k]), c.reach)[1] for k in range(self.dim)
        ]
        if sliding:  # rows across a sliding face scan their whole x row
            per_axis[0] = int(c.nc[0])
        most = int(np.diff(c.cell_start).max())
        m = max(1, min(most * math.prod(per_axis), self.counts.shape[0]))
        return (
            np.empty((n_chunks, m), dtype=self._off_dtype),
            np.empty((n_chunks, m), dtype=np.int32),
        )

    def _grow(self, name: str, size: int) -> None:
        """Give the array attribute ``name`` at least ``size`` entries: a new
        zeroed one when it is shorter, the old one freed first so that the
        two never coexist (``n_reallocations`` counts those of ``off``)."""
        arr = getattr(self, name)
        if size > arr.shape[0]:
            dtype = arr.dtype
            setattr(self, name, np.zeros(0, dtype=dtype))
            del arr
            setattr(self, name, np.zeros(size, dtype=dtype))
            if name == "off":
                self.n_reallocations += 1

    @property
    def nbrs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(off, fstart, far)``: the list as the pair passes take it (beside
        ``start``; read with ``listed_neighbour``)."""
        return self.off, self.fstart, self.far

    @property
    def idx(self) -> np.ndarray:
        """The listed ``j`` of every row in list order, decoded (int64,
        ``idx[start[i]:start[i+1]]`` row ``i``'s; a copy, for tests and
        analysis)."""
        total = int(self.start[-1])
        if not self.compact:
            return self.off[:total].astype(np.int64)
        rows = np.repeat(np.arange(self.counts.shape[0], dtype=np.int64), self.counts)
        o = self.off[:total].astype(np.int64)
        j = rows + o
        j[o == 0] = self.far[: int(self.fstart[-1])]
        return j

    def pairs(self) -> np.ndarray:
        """All listed (i, j) (i < j), sorted; for tests and analysis."""
        i = np.repeat(np.arange(self.counts.shape[0]), self.counts)
        j = self.idx
        p = np.stack([i, j], axis=1)
        return p[np.lexsort((p[:, 1], p[:, 0]))]

    @property
    def block_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(colour_start, colour_blocks, block_start, block_particles)`` of
        the build, in the order the pair passes take them."""
        b = self.blocks
        return b.colour_start, b.colour_blocks, b.block_start, b.block_particles

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the list and its cell list."""
        return int(
            self.off.nbytes
            + self.far.nbytes
            + self.start.nbytes
            + self.fstart.nbytes
            + self.counts.nbytes
            + self.far_counts.nbytes
            + self.pos_ref.nbytes
            + self.cells.cell_of.nbytes
            + self.cells.cell_particles.nbytes
            + self.cells.cell_start.nbytes
            + self.sort_cells.cell_of.nbytes
            + self.sort_cells.cell_particles.nbytes
            + self.blocks.memory_bytes
        )


def _regions(entries: np.ndarray, headroom: float, spare: int) -> np.ndarray:
    """Region bounds (n_chunks + 1,) for chunks expected to hold ``entries``:
    each ``headroom`` larger plus ``spare``."""
    size = np.ceil(entries * (1.0 + headroom)).astype(np.int64) + spare
    base = np.zeros(entries.shape[0] + 1, dtype=np.int64)
    np.cumsum(size, out=base[1:])
    return base
