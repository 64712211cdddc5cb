"""Coloured blocks of the half-list pair passes: race-free and thread-count
independent by construction."""

import numba
import numpy as np
import pytest

import vrheo as vr
from vrheo.neighbors.blocks import PRIVATE_CHUNKS, block_grid
from vrheo.neighbors.verlet import NeighborList


def random_positions(rng, L, dim, n):
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.uniform(0, 1, (n, dim)) * L[:dim]
    return pos


def test_block_grid_cuts_the_longest_axis_into_stripes_or_nothing():
    # stripes along the longest axis where it gives 4 stripes a colour
    assert block_grid(np.array([20.0, 20.0, 20.0]), 3, 0.92).tolist() == [21, 1, 1]
    assert block_grid(np.array([7.0, 14.0, 5.0]), 3, 0.92).tolist() == [1, 15, 1]
    assert block_grid(np.array([7.0, 14.0, 5.0]), 2, 0.92).tolist() == [1, 15, 1]
    # shorter than 12 list radii on every axis: one block (private chunks)
    assert block_grid(np.array([6.2, 2.0, 9.0]), 3, 0.92).tolist() == [1, 1, 1]
    assert block_grid(np.array([4.0, 4.0, 1.0]), 2, 0.92).tolist() == [1, 1, 1]
    # Lees-Edwards: never along x (the image across the y faces slides along x)
    sliding = np.array([20.0, 13.0, 14.0])
    assert block_grid(sliding, 3, 0.92, sliding=True).tolist() == [1, 1, 15]
    assert block_grid(sliding, 2, 0.92, sliding=True).tolist() == [1, 12, 1]
    assert block_grid(np.array([20.0, 5.0, 1.0]), 2, 0.92, True).tolist() == [1, 1, 1]


@pytest.mark.parametrize(
    ("dim", "edges", "offset"),
    [
        (2, (12.0, 7.0, 1.0), 0.0),
        (2, (12.0, 13.0, 1.0), 2.37),  # a Lees-Edwards image offset
        (2, (7.0, 12.0, 1.0), 2.37),  # stripes across the sliding faces
        (3, (6.0, 3.0, 12.0), 0.0),
        (3, (12.0, 5.8, 3.0), 0.0),
        (3, (6.0, 3.0, 12.0), 1.1),
        (3, (5.0, 12.0, 3.0), 1.1),
    ],
)
def test_blocks_of_one_colour_touch_disjoint_particles(rng, dim, edges, offset):
    """What a block's rows write (its particles and their listed partners)
    never meets what another block of the same colour writes."""
    L = np.array(edges)
    n = 2000 if dim == 2 else 3000
    nl = NeighborList(L, dim, 0.8, 0.12, n, sliding=offset != 0.0)
    nl.build(random_positions(rng, L, dim, n), le_offset=offset)
    assert not nl.blocks.private  # stripes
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


def _forces(threads, edges, dim, gamma_dot=0.0):
    numba.set_num_threads(threads)
    box = vr.Box(edges[:dim])
    pos = vr.lattice_positions(box, 0.2)
    pos = vr.geometry.lattice.jitter(pos, box, 0.03, 5)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, dim, 1.0, m, 5), mass=m)
    fluid = vr.SDPDFluid(dim=dim, h=0.8, eta=3.0, c=80.0, kT=1.0)
    if gamma_dot:
        sim = vr.LeesEdwardsSimulation(st, fluid, gamma_dot, dt=2e-4, seed=5)
    else:
        sim = vr.Simulation(st, fluid, dt=2e-4, seed=5)
    sim.run(3)
    return sim.state.by_tag("vel").copy(), sim.state.by_tag("force").copy()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
@pytest.mark.parametrize(("dim", "edges"), [(2, (12.0, 6.0)), (3, (12.0, 3.0, 3.0))])
def test_pair_passes_are_bitwise_identical_on_one_and_two_threads(dim, edges):
    before = numba.get_num_threads()
    try:
        v1, f1 = _forces(1, edges, dim)
        v2, f2 = _forces(2, edges, dim)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(v1, v2) and np.array_equal(f1, f2)


def _small_sim(dim, edge, seed=5):
    box = vr.Box((edge,) * dim)
    pos = vr.geometry.lattice.jitter(vr.lattice_positions(box, 0.2), box, 0.03, seed)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, dim, 1.0, m, seed), mass=m)
    fluid = vr.SDPDFluid(dim=dim, h=0.8, eta=3.0, c=80.0, kT=1.0)
    return vr.Simulation(st, fluid, dt=2e-4, seed=seed)


@pytest.mark.parametrize(("dim", "edge"), [(2, 4.0), (3, 2.4)])
def test_one_block_box_runs_private_chunks_that_match_the_serial_pass(dim, edge):
    """A box under 6 list radii runs PRIVATE_CHUNKS row chunks with private
    buffers; densities and forces equal the one-block serial pass to
    round-off (only the order of the sums differs)."""
    sim = _small_sim(dim, edge)
    sim.run(2)
    nl, st = sim.nlist, sim.state
    blk = nl.blocks
    assert blk.private and blk.scatter_f.shape == (PRIVATE_CHUNKS, st.n, 3)
    assert sorted(blk.block_particles.tolist()) == list(range(st.n))
    rows = np.diff(nl.start)
    per_chunk = [
        rows[blk.block_start[b] : blk.block_start[b + 1]].sum() for b in range(8)
    ]
    assert max(per_chunk) < 1.2 * nl.start[-1] / PRIVATE_CHUNKS  # balanced
    sim.compute_forces()
    d_chunks, f_chunks = st.d.copy(), st.force.copy()
    # the same passes as one serial block: private buffers switched off
    serial = (
        np.array([0, 1]),
        np.array([0]),
        np.array([0, st.n]),
        np.arange(st.n, dtype=np.int32),
    )
    blk.colour_start, blk.colour_blocks, blk.block_start, blk.block_particles = serial
    blk.scatter_d, blk.scatter_f = np.zeros((0, 1)), np.zeros((0, 1, 3))
    sim.compute_forces()
    scale = np.abs(f_chunks).max()
    assert np.abs(st.force - f_chunks).max() < 1e-12 * scale
    assert np.allclose(st.d, d_chunks, rtol=1e-13, atol=0)
    assert not np.array_equal(st.force, f_chunks) or st.n < PRIVATE_CHUNKS


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_private_chunks_are_bitwise_identical_on_one_and_two_threads():
    before = numba.get_num_threads()
    try:
        v1, f1 = _forces(1, (4.0, 4.0), 2)
        v2, f2 = _forces(2, (4.0, 4.0), 2)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(v1, v2) and np.array_equal(f1, f2)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_sheared_box_is_striped_across_y_and_bitwise_on_one_and_two_threads():
    """A Lees-Edwards box long in x is striped along y, never x (the image
    across the y faces slides along x), and runs bitwise on 1 and 2 threads."""
    before = numba.get_num_threads()
    try:
        v1, f1 = _forces(1, (16.0, 13.0), 2, gamma_dot=20.0)
        v2, f2 = _forces(2, (16.0, 13.0), 2, gamma_dot=20.0)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(v1, v2) and np.array_equal(f1, f2)
    box = vr.Box((16.0, 13.0))
    st = vr.State(box, vr.lattice_positions(box, 0.4), mass=0.16)
    fluid = vr.SDPDFluid(dim=2, h=0.8, eta=3.0, c=80.0, kT=1.0)
    nb = vr.LeesEdwardsSimulation(st, fluid, 20.0, dt=2e-4).nlist.blocks.nb
    assert nb[0] == 1 and nb[1] >= 12
