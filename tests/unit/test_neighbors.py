"""Cell list and Verlet list against the O(N^2) brute force."""

import numpy as np
import pytest

from vrheo.neighbors.brute_force import brute_force_pairs
from vrheo.neighbors.cell_list import CellList
from vrheo.neighbors.verlet import NeighborList


def random_positions(rng, L, dim, n):
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.uniform(0, 1, (n, dim)) * L[:dim]
    return pos


CASES = [
    # dim, box edges, cutoff: boxes 1..3 list-cells wide included
    (2, (5.0, 4.0, 1.0), 0.8),
    (2, (2.0, 2.5, 1.0), 0.8),  # 2-3 cells wide at reach 1
    (2, (1.7, 5.3, 1.0), 0.8),
    (3, (3.3, 2.6, 2.1), 0.8),
    (3, (1.7, 1.9, 2.5), 0.8),
]


@pytest.mark.parametrize(("dim", "edges", "rc"), CASES)
@pytest.mark.parametrize("skin", [0.0, 0.1])
def test_verlet_list_equals_brute_force(rng, dim, edges, rc, skin):
    L = np.array(edges)
    n = 300 if dim == 2 else 400
    pos = random_positions(rng, L, dim, n)
    nl = NeighborList(L, dim, rc, skin, n, capacity=4)  # forces a reallocation
    nl.build(pos)
    ref = brute_force_pairs(pos, L, dim, rc + skin)
    np.testing.assert_array_equal(nl.pairs(), ref)
    assert nl.n_reallocations >= 1
    # a half list: every pair once, at its lower index
    i = np.repeat(np.arange(n), nl.counts)
    assert np.all(nl.idx[: nl.start[-1]] > i)


@pytest.mark.parametrize("offset", [0.37, 1.9, 4.6])
def test_lees_edwards_list_equals_brute_force(rng, offset):
    L = np.array([5.0, 4.0, 1.0])
    pos = random_positions(rng, L, 2, 300)
    nl = NeighborList(L, 2, 0.8, 0.1, 300)
    nl.build(pos, le_offset=offset)
    ref = brute_force_pairs(pos, L, 2, 0.9, le_offset=offset)
    np.testing.assert_array_equal(nl.pairs(), ref)


def test_cell_list_counting_sort(rng):
    L = np.array([4.0, 3.0, 2.0])
    pos = random_positions(rng, L, 3, 500)
    cl = CellList(L, 3, 0.8, 500)
    cl.build(pos)
    assert cl.cell_start[-1] == 500
    assert sorted(cl.cell_particles.tolist()) == list(range(500))
    # every particle lies in the cell it is listed under; stable order
    for c in range(cl.n_cells):
        members = cl.cell_particles[cl.cell_start[c] : cl.cell_start[c + 1]]
        assert np.all(cl.cell_of[members] == c)
        assert np.all(np.diff(members) > 0)


def test_rebuild_criterion(rng):
    L = np.array([4.0, 4.0, 1.0])
    pos = random_positions(rng, L, 2, 100)
    nl = NeighborList(L, 2, 0.8, 0.2, 100)
    assert nl.needs_rebuild(pos)
    nl.build(pos)
    moved = pos.copy()
    moved[5, 0] += 0.09
    assert not nl.needs_rebuild(moved)
    moved[5, 0] += 0.02
    assert nl.needs_rebuild(moved)


@pytest.mark.parametrize("cell_sorted", [False, True])
def test_list_beyond_16_bit_offsets_equals_a_kd_tree(rng, cell_sorted):
    """100 000 particles in 3D (16-bit lists): pairs whose ``j - i``
    exceeds ``MAX_OFFSET`` go to the int32 ``far`` list (escape 0 in
    ``off``). The decoded list, and the sequence a compiled pass reads with
    ``listed_neighbour``, hold exactly the pairs of a periodic k-d tree.
    Random order puts most pairs far; in cell order (as a simulation keeps
    its particles) only the pairs across the z faces are. A 2D list holds
    ``j`` itself."""
    from numba import njit
    from scipy.spatial import cKDTree

    from vrheo.neighbors.verlet import MAX_OFFSET, listed_neighbour

    @njit
    def read_rows(start, off, fstart, far, out):
        for i in range(start.shape[0] - 1):
            f = fstart[i]
            for k in range(start[i], start[i + 1]):
                j, f = listed_neighbour(i, k, off, far, f)
                out[k] = j

    L = np.array([30.0, 30.0, 30.0])
    n = 100_000
    pos = random_positions(rng, L, 3, n)
    nl = NeighborList(L, 3, 0.5, 0.1, n)
    if cell_sorted:
        pos = pos[nl.cell_order(pos)]
    nl.build(pos)
    n_far = int(nl.fstart[-1])
    assert n_far > 0 and nl.off.dtype == np.uint16
    assert n_far < (0.05 if cell_sorted else 0.9) * nl.start[-1]
    tree = cKDTree(pos, boxsize=L)
    ref = tree.query_pairs(0.6, output_type="ndarray")
    ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
    np.testing.assert_array_equal(nl.pairs(), ref)
    seen = np.zeros(int(nl.start[-1]), dtype=np.int64)
    read_rows(nl.start, *nl.nbrs, seen)
    np.testing.assert_array_equal(seen, nl.idx)
    rows = np.repeat(np.arange(n), nl.counts)
    assert np.all((seen - rows > MAX_OFFSET) == (nl.off[: nl.start[-1]] == 0))
    flat = NeighborList(L, 2, 0.5, 0.1, n)
    flat.build(pos)
    assert flat.off.dtype == np.int32 and flat.fstart[-1] == 0
    seen2 = np.zeros(int(flat.start[-1]), dtype=np.int64)
    read_rows(flat.start, *flat.nbrs, seen2)
    np.testing.assert_array_equal(seen2, flat.off[: flat.start[-1]])


def _same_list(a, b):
    """Two builds hold the same list, entry for entry, in the same order."""
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.fstart, b.fstart)
    np.testing.assert_array_equal(a.off[: a.start[-1]], b.off[: b.start[-1]])
    np.testing.assert_array_equal(a.far[: a.fstart[-1]], b.far[: b.fstart[-1]])


@pytest.mark.parametrize(
    ("dim", "edges", "n", "offset"),
    [
        (2, (9.0, 7.0, 1.0), 3000, 0.0),
        (2, (9.0, 7.0, 1.0), 3000, 2.3),  # Lees-Edwards
        (3, (26.0, 26.0, 26.0), 70_000, 0.0),  # 16-bit list with far entries
    ],
)
def test_one_pass_build_equals_the_two_pass_build(rng, dim, edges, n, offset):
    """A rebuild writes each chunk of rows into a region sized from the last
    build and moves the chunks together (one pass over the pairs); the first
    build, or one where a chunk outgrew its region, counts and then writes
    (two passes). Both give the same list, entry for entry."""
    L = np.array(edges)
    rc = 0.8 if dim == 2 else 0.5
    pos0 = random_positions(rng, L, dim, n)
    nl = NeighborList(L, dim, rc, 0.1, n)
    pos0 = pos0[nl.cell_order(pos0)]
    nl.build(pos0, le_offset=offset)
    assert nl.n_second_passes == 1  # the first build has no sizes to go by
    pos1 = pos0 + rng.uniform(-0.05, 0.05, pos0.shape) * (np.arange(3) < dim)
    pos1 %= L
    nl.build(pos1, le_offset=offset)
    assert nl.n_second_passes == 1  # the same density: one pass
    fresh = NeighborList(L, dim, rc, 0.1, n)
    fresh.build(pos1, le_offset=offset)
    _same_list(nl, fresh)
    if dim == 3:
        assert nl.fstart[-1] > 0
    # crowd a quarter of the particles into a corner: their chunks outgrow
    # their regions and the build takes the second pass
    pos2 = pos1.copy()
    crowd = slice(0, n // 4)
    pos2[crowd, :dim] = pos2[crowd, :dim] * 0.5
    nl.build(pos2, le_offset=offset)
    assert nl.n_second_passes == 2
    fresh = NeighborList(L, dim, rc, 0.1, n)
    fresh.build(pos2, le_offset=offset)
    _same_list(nl, fresh)
    if dim == 2:
        ref = brute_force_pairs(pos2, L, dim, rc + 0.1, le_offset=offset)
        np.testing.assert_array_equal(nl.pairs(), ref)


@pytest.mark.parametrize(
    ("dim", "edges", "n", "offset"),
    [
        (2, (4.0, 3.0, 1.0), 400, 0.0),
        (2, (4.0, 3.0, 1.0), 400, 1.3),  # Lees-Edwards: whole x rows scanned
        (3, (4.0, 3.0, 2.5), 600, 0.0),
        (3, (26.0, 26.0, 26.0), 70_000, 0.0),  # 16-bit list with far entries
    ],
)
def test_rows_list_the_pairs_within_r_cut_first(rng, dim, edges, n, offset):
    """Each row holds the pairs within r_cut at build time first, then the
    skin's, each group in the order of a plain scan (the pair passes' skip
    branch is then predictable): the list is the stable partition of the
    list that a build with the whole radius as its cutoff gives."""
    L = np.array(edges)
    rc, skin = (0.8, 0.3) if n < 10_000 else (0.5, 0.1)
    pos = random_positions(rng, L, dim, n)
    nl = NeighborList(L, dim, rc, skin, n)
    pos = pos[nl.cell_order(pos)]
    nl.build(pos, le_offset=offset)
    plain = NeighborList(L, dim, rc + skin, 0.0, n)
    plain.build(pos, le_offset=offset)
    np.testing.assert_array_equal(nl.start, plain.start)
    j, rows = plain.idx, np.repeat(np.arange(n), plain.counts)
    d = pos[rows] - pos[j]
    if offset:
        d[:, 0] -= np.round(d[:, 1] / L[1]) * offset
    d -= L * np.round(d / L)
    inside = (d[:, :dim] ** 2).sum(axis=1) < rc**2
    assert 0.05 < 1.0 - inside.mean() < 0.8
    # stable partition of each row: sort by (row, outside), keeping the order
    want = j[np.lexsort((~inside, rows))]
    np.testing.assert_array_equal(nl.idx, want)
    if n > 10_000:
        assert nl.fstart[-1] > 0
