"""Coloured blocks of the half-list pair passes: race-free and thread-count
independent by construction."""

import numba
import numpy as np
import pytest

import vrheo as vr
from vrheo.neighbors.blocks import block_grid
from vrheo.neighbors.verlet import NeighborList


def random_positions(rng, L, dim, n):
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.uniform(0, 1, (n, dim)) * L[:dim]
    return pos


def test_block_grid_cuts_axes_until_a_colour_has_four_blocks():
    # stripes where the x axis alone gives 4 blocks a colour
    assert block_grid(np.array([20.0, 20.0, 20.0]), 3, 0.92).tolist() == [21, 1, 1]
    # x gives 2 a colour, y too short to add any, z adds 3: 6 a colour
    assert block_grid(np.array([6.2, 2.0, 9.0]), 3, 0.92).tolist() == [6, 1, 9]
    assert block_grid(np.array([6.2, 2.0, 9.0]), 2, 0.92).tolist() == [6, 1, 1]
    # under 6 list radii on every axis: one block
    assert block_grid(np.array([4.0, 4.0, 1.0]), 2, 0.92).tolist() == [1, 1, 1]


@pytest.mark.parametrize(
    ("dim", "edges", "offset"),
    [
        (2, (8.0, 7.0, 1.0), 0.0),
        (2, (8.0, 7.0, 1.0), 2.37),  # a Lees-Edwards image offset
        (3, (6.0, 3.0, 5.8), 0.0),
        (3, (6.0, 5.8, 3.0), 1.1),
    ],
)
def test_blocks_of_one_colour_touch_disjoint_particles(rng, dim, edges, offset):
    """What a block's rows write (its particles and their listed partners)
    never meets what another block of the same colour writes."""
    L = np.array(edges)
    n = 2000 if dim == 2 else 3000
    nl = NeighborList(L, dim, 0.8, 0.12, n)
    nl.build(random_positions(rng, L, dim, n), le_offset=offset)
    cs, cb, bs, bp = nl.block_arrays
    n_multi = 0
    for c in range(len(cs) - 1):
        blocks = cb[cs[c] : cs[c + 1]]
        n_multi += len(blocks) > 1
        seen = np.zeros(n, dtype=np.int64) - 1
        for b in blocks:
            rows = bp[bs[b] : bs[b + 1]]
            touched = set(rows.tolist())
            for i in rows:
                touched.update(nl.idx[nl.start[i] : nl.start[i + 1]].tolist())
            t = np.fromiter(touched, dtype=np.int64)
            assert np.all(seen[t] < 0), f"colour {c}: blocks {b} and {seen[t].max()}"
            seen[t] = b
    assert n_multi > 0  # the case has colours with several blocks
    # every particle is in exactly one block
    assert sorted(bp.tolist()) == list(range(n))


def _forces(threads, edges, dim):
    numba.set_num_threads(threads)
    box = vr.Box(edges[:dim])
    pos = vr.lattice_positions(box, 0.2)
    pos = vr.geometry.lattice.jitter(pos, box, 0.03, 5)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, dim, 1.0, m, 5), mass=m)
    fluid = vr.SDPDFluid(dim=dim, h=0.8, eta=3.0, c=80.0, kT=1.0)
    sim = vr.Simulation(st, fluid, dt=2e-4, seed=5)
    sim.run(3)
    return sim.state.by_tag("vel").copy(), sim.state.by_tag("force").copy()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
@pytest.mark.parametrize(("dim", "edges"), [(2, (8.0, 6.0)), (3, (6.0, 3.0, 3.0))])
def test_pair_passes_are_bitwise_identical_on_one_and_two_threads(dim, edges):
    before = numba.get_num_threads()
    try:
        v1, f1 = _forces(1, edges, dim)
        v2, f2 = _forces(2, edges, dim)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(v1, v2) and np.array_equal(f1, f2)
