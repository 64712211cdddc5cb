"""IK stress in bins: segment fractions, bin/whole/global identities, forces."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

import vrheo as vr
from tests.conftest import make_fluid_sim
from vrheo.measure.stress import (
    N_PARTS,
    PART_BONDED,
    PART_KINETIC,
    PART_RANDOM,
    BinGrid,
    StressSampler,
    bin_extra_pair_virial,
    global_virial_stress,
    ik_stress,
    ik_stress_sums,
    region_fraction,
    total_stress,
)
from vrheo.physics.sdpd_pair import (
    pair_force_parts,
    pair_row,
    pair_separation,
    sdpd_pair,
)
from vrheo.simulation.lees_edwards import LeesEdwardsSimulation


@njit
def pair_force_sums(
    pos, vel_pred, d, P, inv_d, inv_sqrt_d, tag, frozen, start, idx, L, dim,
    le_offset, le_dv, pp, force,
):  # fmt: skip
    """Per-particle sums of the stress passes' pair forces (serial).

    Each unordered pair (i < j) adds ``f_ij`` (the stress passes' three parts,
    ``pair_force_parts``) to ``force[i]`` and ``-f_ij`` to ``force[j]``;
    frozen particles get no force (as in the integrator), so ``force`` equals
    ``state.force`` of the integrator to round-off when no body force acts.
    """
    force[:, :] = 0.0
    for i in range(pos.shape[0]):
        row = pair_row(i, pos, vel_pred, d, P, inv_d, inv_sqrt_d, tag)
        for kk in range(start[i], start[i + 1]):
            j = idx[kk]
            if j <= i or (frozen[i] != 0 and frozen[j] != 0):
                continue
            dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
            if r2 >= pp.h2:
                continue
            q = sdpd_pair(
                row, j, dx, dy, dz, cr, r2, vel_pred, d, P, inv_d, inv_sqrt_d,
                tag, dim, le_dv, pp,
            )  # fmt: skip
            f = pair_force_parts(q, dx, dy, dz, pp.a)
            ft = (f[0] + f[3] + f[6], f[1] + f[4] + f[7], f[2] + f[5] + f[8])
            for al in range(3):
                if frozen[i] == 0:
                    force[i, al] += ft[al]
                if frozen[j] == 0:
                    force[j, al] -= ft[al]


def _random_segments(rng, L, dim, n, max_len):
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.uniform(0, 1, (n, dim)) * L[:dim]
    r = np.zeros((n, 3))
    r[:, :dim] = rng.uniform(-max_len, max_len, (n, dim))
    return pos, r


def _pair_of(pos, r, L, dim, offset):
    """Two particles: ``pos`` and the segment's far end ``pos - r`` folded
    into the box the Lees-Edwards way, so that minimum_image gives ``r``."""
    p2 = np.zeros((2, 3))
    p2[0] = pos
    far = pos - r
    cy = np.floor(far[1] / L[1])
    far[1] -= cy * L[1]
    far[0] -= cy * offset
    far[:dim] -= L[:dim] * np.floor(far[:dim] / L[:dim])
    p2[1] = far
    return p2


@pytest.mark.parametrize(
    ("dim", "axis", "offset"),
    [(2, 0, 0.0), (2, 1, 0.0), (2, 1, 1.37), (3, 0, 0.0), (3, 1, 0.55), (3, 2, 0.0)],
)
def test_slab_deposit_equals_the_fraction_of_each_slab(rng, dim, axis, offset):
    """A grid of slabs (several bins along one axis) takes the 1D overlap
    fast path: each slab's share of every segment equals ``region_fraction``
    of that slab, segments crossing the box faces and the region's sides
    included."""
    L = np.array((4.0, 3.2, 2.6))
    lo = np.array((0.9, 0.7, 0.5))
    hi = np.array((3.3, 2.6, 2.1))
    nb = [1, 1, 1]
    nb[axis] = 7
    grid = BinGrid(L, dim, (lo[:dim], hi[:dim]), nb[:dim])
    n = 300
    pos, r = _random_segments(rng, L, dim, n, 0.8)
    f = np.zeros((1, 3))
    f[0, 0] = 1.0  # out[a, part, 0, b] = ell^a r_b
    for k in range(n):
        p2 = _pair_of(pos[k], r[k], L, dim, offset)
        out = np.zeros((grid.n_bins, N_PARTS, 3, 3))
        bin_extra_pair_virial(
            p2, np.array([0]), np.array([1]), f, L, dim, offset, grid.lo,
            grid.width, grid.nb, False, PART_BONDED, out,
        )  # fmt: skip
        for a in range(grid.n_bins):
            s_lo = grid.lo.copy()
            s_lo[axis] += a * grid.width[axis]
            ell = region_fraction(
                *p2[0], *r[k], L, dim, offset, s_lo, s_lo + grid.width
            )  # fmt: skip
            np.testing.assert_allclose(
                out[a, PART_BONDED, 0, :dim], ell * r[k, :dim], rtol=0, atol=1e-12
            )


@pytest.mark.parametrize(
    ("dim", "edges", "bins", "offset"),
    [
        (2, (4.0, 3.2, 1.0), (3, 5), 0.0),
        (2, (4.0, 3.2, 1.0), (4, 3), 1.37),  # Lees-Edwards images
        (3, (2.4, 2.0, 1.8), (2, 3, 2), 0.0),
        (3, (2.4, 2.0, 1.8), (3, 2, 2), 0.55),
    ],
)
def test_segment_fractions_sum_to_one_over_tiling_bins(rng, dim, edges, bins, offset):
    L = np.array(edges)
    grid = BinGrid(L, dim, None, bins)
    pos, r = _random_segments(rng, L, dim, 400, 0.8)
    # unit force along x: out[a, part, 0, b] = ell^a r_b  ->  sum_a = r_b
    f = np.zeros((400, 3))
    f[:, 0] = 1.0
    # put each segment's far end as a particle so that minimum_image gives r
    tot = np.zeros((grid.n_bins, N_PARTS, 3, 3))
    for k in range(400):
        p2 = _pair_of(pos[k], r[k], L, dim, offset)
        bin_extra_pair_virial(
            p2,
            np.array([0]),
            np.array([1]),
            f[k : k + 1],
            L,
            dim,
            offset,
            grid.lo,
            grid.width,
            grid.nb,
            False,
            PART_BONDED,
            tot,
        )
        ell = [
            region_fraction(
                p2[0, 0],
                p2[0, 1],
                p2[0, 2],
                r[k, 0],
                r[k, 1],
                r[k, 2],
                L,
                dim,
                offset,
                grid.lo + grid.width * np.array(ix),
                grid.lo + grid.width * (np.array(ix) + 1),
            )
            for ix in np.ndindex(*grid.nb[::-1])
            for ix in [ix[::-1]]
        ]
        assert sum(ell) == pytest.approx(1.0, abs=1e-12)
        assert min(ell) >= 0.0
    np.testing.assert_allclose(
        tot[:, PART_BONDED, 0, :dim].sum(axis=0), r[:, :dim].sum(axis=0), atol=1e-10
    )


def test_region_fraction_of_straight_segment():
    L = np.array([4.0, 4.0, 1.0])
    lo = np.array([1.0, 0.0, 0.0])
    hi = np.array([2.0, 4.0, 1.0])
    # segment from x=0.5 to x=2.5 at y=1: half of it lies in [1, 2)
    ell = region_fraction(0.5, 1.0, 0.0, -2.0, 0.0, 0.0, L, 2, 0.0, lo, hi)
    assert ell == pytest.approx(0.5)
    # crossing the periodic x face: from x=3.8 to x=4.6 == 0.6 (outside)
    ell = region_fraction(3.8, 1.0, 0.0, -0.8, 0.0, 0.0, L, 2, 0.0, lo, hi)
    assert ell == 0.0
    lo2 = np.array([0.0, 0.0, 0.0])
    hi2 = np.array([0.3, 4.0, 1.0])
    ell = region_fraction(3.8, 1.0, 0.0, -0.8, 0.0, 0.0, L, 2, 0.0, lo2, hi2)
    assert ell == pytest.approx(0.3 / 0.8)


@pytest.fixture(scope="module")
def sheared_sim():
    """A small jittered 2D fluid in Lees-Edwards shear after a few steps."""
    box = vr.Box((3.2, 4.0))
    pos = vr.lattice_positions(box, 0.2)
    from vrheo.geometry.lattice import jitter

    pos = jitter(pos, box, 0.05, 7)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, 2, 1.0, m, 3), mass=m)
    sim = LeesEdwardsSimulation(st, vr.SDPDFluid(2, 0.8), gamma_dot=2.0, seed=5)
    sim.run(60)
    assert sim.le_offset != 0.0
    return sim


@pytest.fixture(scope="module")
def sim3d():
    sim = make_fluid_sim(dim=3, edge=2.0, seed=4, dt=None, jitter=0.04)
    sim.run(10)
    return sim


@pytest.mark.parametrize("which", ["sheared", "3d"])
def test_bins_average_equals_whole_region(which, sheared_sim, sim3d):
    sim = sheared_sim if which == "sheared" else sim3d
    dim = sim.state.dim
    stream = getattr(sim, "streaming_velocity", None)
    L = sim.L
    lo = 0.15 * L[:dim]
    hi = 0.85 * L[:dim]
    bins = (3, 4) if dim == 2 else (2, 3, 2)
    whole = ik_stress(sim, (lo, hi), 1, stream)
    split = ik_stress(sim, (lo, hi), bins, stream)
    np.testing.assert_allclose(split.mean(axis=0), whole[0], rtol=0, atol=1e-11)
    # and the same for the whole box tiled by bins against the global virial
    glob = global_virial_stress(sim, stream)
    tiled = ik_stress(sim, None, bins, stream)
    np.testing.assert_allclose(tiled.mean(axis=0), glob, rtol=0, atol=1e-11)
    assert np.abs(glob[1:4]).max() > 1.0  # the test is not vacuous


@pytest.mark.parametrize("which", ["sheared", "3d"])
def test_whole_box_single_bin_equals_global_virial(which, sheared_sim, sim3d):
    sim = sheared_sim if which == "sheared" else sim3d
    stream = getattr(sim, "streaming_velocity", None)
    glob = global_virial_stress(sim, stream)
    grid = BinGrid(sim.L, sim.state.dim)
    fast = -ik_stress_sums(sim, grid, stream)[0] / grid.volume
    clip = -ik_stress_sums(sim, grid, stream, force_clipping=True)[0] / grid.volume
    np.testing.assert_allclose(fast, glob, rtol=0, atol=1e-11)
    np.testing.assert_allclose(clip, glob, rtol=0, atol=1e-11)


def _case_sim(case: str):
    """Small systems covering every branch of the pair force: periodic 2D,
    Lees-Edwards, a > 0 (3D) and a frozen slab."""
    if case == "lees_edwards":
        box = vr.Box((3.2, 3.2))
        pos = vr.lattice_positions(box, 0.2)
        n = pos.shape[0]
        m = box.volume / n
        st = vr.State(box, pos, vr.maxwell_boltzmann(n, 2, 1.0, m, 1), mass=m)
        return LeesEdwardsSimulation(st, vr.SDPDFluid(2, 0.8), 3.0, seed=2)
    if case == "a_term":
        # zeta below (D+2)/D eta: a > 0 exercises sdpd_pair_perp
        sim = make_fluid_sim(dim=3, edge=2.0, seed=2, dt=None, zeta=1.0)
        assert sim.fluid.a > 0
        return sim
    if case == "large":  # regions with rows deep inside (no clipping)
        return make_fluid_sim(dim=2, edge=6.4, seed=2, dt=None, jitter=0.05)
    sim = make_fluid_sim(dim=2, edge=3.2, seed=2, dt=None, jitter=0.05)
    if case == "frozen":
        sim.state.frozen[:] = (sim.state.pos[:, 1] < 0.5).astype(np.uint8)
    return sim


@pytest.mark.parametrize("case", ["periodic", "lees_edwards", "a_term", "frozen"])
def test_stress_pair_forces_equal_integrator_forces(case):
    sim = _case_sim(case)
    sim.run(25)
    st, nl = sim.state, sim.nlist
    f = np.zeros((st.n, 3))
    pair_force_sums(
        st.pos,
        st.vel_pred,
        st.d,
        st.P,
        st.inv_d,
        st.inv_sqrt_d,
        st.tag,
        st.frozen,
        nl.start,
        nl.idx,
        sim.L,
        st.dim,
        sim.le_offset,
        sim.le_dv,
        sim.pair_params(),
        f,
    )
    scale = np.abs(st.force).max()
    assert scale > 10.0
    np.testing.assert_allclose(f, st.force, rtol=0, atol=1e-12 * scale)


def test_bonded_hook_matches_global(sheared_sim):
    sim = sheared_sim
    st = sim.state
    rng = np.random.default_rng(3)
    i = rng.integers(0, st.n, 30)
    j = (i + 1 + rng.integers(0, st.n - 1, 30)) % st.n
    f = rng.normal(size=(30, 3))
    f[:, 2] = 0.0

    def bonded(_sim):
        return i, j, f

    glob = global_virial_stress(sim, None, bonded)
    tiled = ik_stress(sim, None, (4, 4), None, bonded)
    np.testing.assert_allclose(tiled.mean(axis=0), glob, atol=1e-12)
    assert np.abs(glob[PART_BONDED]).max() > 0


def test_sampler_series_and_mean_consistent(sheared_sim):
    sim = sheared_sim
    lo, hi = (0.4, 0.4), (2.8, 3.6)
    samp = StressSampler(
        (lo, hi), bins=(2, 3), period=2, streaming=sim.streaming_velocity
    )
    sim.add(samp)
    sim.run(10)
    sim.remove(samp)
    assert samp.n_samples == 5
    assert samp.series.shape == (5, N_PARTS, 3, 3)
    np.testing.assert_allclose(
        samp.mean.mean(axis=0), samp.series.mean(axis=0), atol=1e-11
    )
    tot = samp.total_series(include_random=False)
    np.testing.assert_allclose(tot, total_stress(samp.series) - samp.series[:, 3])


def test_kinetic_part_at_equilibrium_is_minus_n_kT():
    """Kinetic part = -n kT_kin I: isotropic, off-diagonal 0 within error.

    kT_kin is the measured kinetic temperature of the same samples
    (``measure.thermo``); its distance from the input kT is an integrator
    (time-step) property checked in tests/physics/test_rheometry.py.
    """
    from vrheo.measure.statistics import mean_with_error
    from vrheo.measure.thermo import kinetic_temperature

    sim = make_fluid_sim(dim=2, edge=3.2, seed=11, dt=None, jitter=0.05)
    sim.run(300)
    samp = StressSampler(period=5)
    kts = []

    class RecordT:
        period = 5

        def __call__(self, s):
            kts.append(kinetic_temperature(s.state.vel, s.state.mass, 2))

    sim.add(samp)
    sim.add(RecordT())
    sim.run(1500)
    n = sim.state.n / sim.state.box.volume
    kin = samp.series[:, PART_KINETIC]
    # sample by sample: trace of the kinetic part = -D n kT_kin
    np.testing.assert_allclose(
        -np.trace(kin, axis1=1, axis2=2) / (2 * n), np.array(kts), rtol=1e-12
    )
    xx = mean_with_error(kin[:, 0, 0] / -n)
    yy = mean_with_error(kin[:, 1, 1] / -n)
    xy = mean_with_error(kin[:, 0, 1] / n)
    assert abs(xx.mean - yy.mean) < 3 * np.hypot(xx.sem, yy.sem)
    assert abs(xy.mean) < 3 * xy.sem
    assert abs(xx.mean - np.mean(kts)) < 3 * xx.sem
    assert np.all(kin[:, 2, :] == 0) and np.all(kin[:, :, 2] == 0)


@pytest.mark.parametrize("which", ["sheared", "3d"])
def test_one_bin_regions_tiling_the_box_sum_to_global(which, sheared_sim, sim3d):
    # each region uses the single-bin kernel (with its row skipping); the
    # regions tile the box, so their volume-weighted sum is the global stress
    sim = sheared_sim if which == "sheared" else sim3d
    dim = sim.state.dim
    stream = getattr(sim, "streaming_velocity", None)
    L = sim.L[:dim]
    cuts = [np.array([0.0, 0.3, 0.55, 1.0]) * L[k] for k in range(dim)]
    total = np.zeros((N_PARTS, 3, 3))
    for idx in np.ndindex(*(3,) * dim):
        lo = np.array([cuts[k][idx[k]] for k in range(dim)])
        hi = np.array([cuts[k][idx[k] + 1] for k in range(dim)])
        vol = np.prod(hi - lo)
        total += ik_stress(sim, (lo, hi), 1, stream)[0] * vol
    glob = global_virial_stress(sim, stream)
    np.testing.assert_allclose(total / np.prod(L), glob, rtol=0, atol=1e-11)


@pytest.mark.parametrize("which", ["sheared", "3d"])
@pytest.mark.parametrize("bins", [1, 2])
def test_without_random_virial_other_parts_are_bitwise_unchanged(
    which, bins, sheared_sim, sim3d
):
    """random=False: the random part is exactly 0, the other parts identical."""
    sim = sheared_sim if which == "sheared" else sim3d
    stream = getattr(sim, "streaming_velocity", None)
    lo = 0.2 * sim.L[: sim.state.dim]
    hi = 0.9 * sim.L[: sim.state.dim]
    grid = BinGrid(sim.L, sim.state.dim, (lo, hi), bins)
    full = ik_stress_sums(sim, grid, stream)
    fast = ik_stress_sums(sim, grid, stream, random=False)
    assert np.abs(full[:, PART_RANDOM]).max() > 0.0
    assert np.all(fast[:, PART_RANDOM] == 0.0)
    keep = [p for p in range(N_PARTS) if p != PART_RANDOM]
    assert np.array_equal(fast[:, keep], full[:, keep])
    s = StressSampler((lo, hi), bins, streaming=stream, random_virial=False)
    s(sim)
    np.testing.assert_array_equal(
        s.total_series()[0], total_stress(-fast.sum(axis=0) / grid.volume)
    )


@pytest.mark.parametrize("case", ["periodic", "lees_edwards", "a_term", "frozen"])
def test_fused_whole_box_virial_equals_separate_pass(case):
    """The virial summed in the force pass = the stress module's own pass."""
    sim = _case_sim(case)
    stream = getattr(sim, "streaming_velocity", None)
    fused = StressSampler(None, period=3, streaming=stream, start=4)
    apart = StressSampler(None, period=3, streaming=stream, start=4, fused_virial=False)
    sim.add(fused)
    sim.add(apart)
    sim.run(18)
    assert fused.steps == apart.steps == [6, 9, 12, 15, 18]
    assert sim.pair_virial_step == 18  # the fused path was taken
    a, b = fused.series, apart.series
    scale = np.abs(b).max()
    assert np.abs(b[:, 1:4]).max() > 1.0
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale)
    # steps no sampler wants: no virial summed
    sim.run(1)
    assert sim.pair_virial_step == -1


@pytest.mark.parametrize("case", ["periodic", "lees_edwards", "a_term", "frozen"])
def test_total_only_fused_virial_equals_separate_pass(case):
    """Green-Kubo alone asks for the total virial and its random part only
    ((n_blocks, 18), from the pair force in registers): its whole-box stress
    and random stress equal the stress module's own pass, and a sampler that
    needs the parts still gets them."""
    from vrheo.measure.green_kubo import GreenKuboSampler

    sim = _case_sim(case)
    stream = getattr(sim, "streaming_velocity", None)
    gk = GreenKuboSampler(40, start=2, max_lag=8, blocks=2)
    sim.add(gk)
    sim.run(5)
    n_blocks = sim.nlist.block_arrays[2].shape[0] - 1
    assert sim.pair_virial_step == 5 and sim.pair_virial.shape == (n_blocks, 18)
    grid = BinGrid(sim.L, sim.state.dim, None, 1)

    def reference():
        sums = ik_stress_sums(sim, grid, None, fused=False)[0]
        return -sums.sum(axis=0) / grid.volume, -sums[PART_RANDOM] / grid.volume

    ref, ref_random = reference()
    scale = np.abs(ref).max()
    assert scale > 1.0 and np.abs(ref_random).max() > 1e-3 * scale
    np.testing.assert_allclose(gk._sigma, ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(gk._random, ref_random, rtol=0, atol=1e-12 * scale)
    # a whole-box stress sampler on the same step makes the pass sum by part
    sim.add(StressSampler(None, period=6, streaming=stream, start=6))
    sim.run(1)
    assert sim.pair_virial.shape == (n_blocks, 27)
    ref, ref_random = reference()
    np.testing.assert_allclose(gk._sigma, ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(gk._random, ref_random, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize(
    "case", ["periodic", "lees_edwards", "a_term", "frozen", "large"]
)
@pytest.mark.parametrize("where", ["inside", "at_faces"])
def test_fused_region_virial_equals_separate_pass(case, where):
    """A one-bin region sampler (the core) takes the virial the force pass
    summed with segment fractions: the same stress as the region's own pass,
    for a region inside the box and one reaching its faces (pairs across
    the faces, Lees-Edwards images); a second region on the same step is
    not served and makes its own pass."""
    sim = _case_sim(case)
    dim = sim.state.dim
    stream = getattr(sim, "streaming_velocity", None)
    L = sim.L[:dim]
    lo, hi = (0.3 * L, 0.8 * L) if where == "inside" else (0.0 * L, 0.45 * L)
    other = (0.5 * L, 0.9 * L)
    fused = StressSampler((lo, hi), period=3, streaming=stream, start=3)
    apart = StressSampler((lo, hi), period=3, streaming=stream, start=3,
                          fused_virial=False)  # fmt: skip
    second = StressSampler(other, period=3, streaming=stream, start=3)
    second_apart = StressSampler(other, period=3, streaming=stream, start=3,
                                 fused_virial=False)  # fmt: skip
    for s in (fused, apart, second, second_apart):
        sim.add(s)
    sim.run(9)
    assert sim.pair_virial_step == 9 and sim.pair_virial_mode == 3
    assert sim.pair_virial_grid is fused.grid
    for a, b in ((fused, apart), (second, second_apart)):
        assert a.steps == b.steps == [3, 6, 9]
        scale = np.abs(b.series).max()
        assert np.abs(b.series[:, 1:4]).max() > 1.0
        np.testing.assert_allclose(a.series, b.series, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize(
    "case", ["periodic", "lees_edwards", "a_term", "frozen", "large"]
)
@pytest.mark.parametrize("where", ["box", "inside", "at_faces"])
def test_fused_bins_equal_separate_pass(case, where):
    """A sampler of several bins (slabs over the core, a grid over the box)
    takes the bins the force pass deposited block by block: the same stress
    per bin as the binned pass of its own."""
    sim = _case_sim(case)
    dim = sim.state.dim
    stream = getattr(sim, "streaming_velocity", None)
    L = sim.L[:dim]
    region = {"box": None, "inside": (0.3 * L, 0.8 * L), "at_faces": (0 * L, 0.45 * L)}
    bins = (3, 2, 2)[:dim] if where == "box" else (1, 5, 1)[:dim]
    kw = {"period": 3, "streaming": stream, "start": 3}
    fused = StressSampler(region[where], bins, **kw)
    apart = StressSampler(region[where], bins, fused_virial=False, **kw)
    sim.add(fused)
    sim.add(apart)
    sim.run(9)
    assert sim.pair_virial_step == 9 and sim.pair_virial_mode == 4
    assert fused.steps == apart.steps == [3, 6, 9]
    scale = np.abs(apart.mean).max()
    assert np.abs(apart.mean[:, 1:4]).max() > 1.0
    np.testing.assert_allclose(fused.mean, apart.mean, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(fused.series, apart.series, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("case", ["periodic", "lees_edwards", "a_term", "frozen"])
def test_green_kubo_shares_a_slab_step_of_the_force_pass(case):
    """Green-Kubo (the whole box's total every step) and a slab sampler on
    the same step: one force pass sums the slabs and the total with its
    random part, each equal to its own separate pass, and the total bitwise
    equal to the total-only pass's (same rows, same order)."""
    from vrheo.measure.green_kubo import GreenKuboSampler

    sim = _case_sim(case)
    dim = sim.state.dim
    stream = getattr(sim, "streaming_velocity", None)
    gk = GreenKuboSampler(40, start=1, max_lag=8, blocks=2)
    kw = {"period": 3, "streaming": stream, "start": 3}
    slabs = StressSampler(None, (1, 4, 1)[:dim], **kw)
    apart = StressSampler(None, (1, 4, 1)[:dim], fused_virial=False, **kw)
    sim.add(gk)
    sim.add(slabs)
    sim.add(apart)
    sim.run(5)
    assert sim.pair_virial_mode == 2 and sim.pair_virial_whole_box
    sim.run(1)  # step 6: the slab step
    assert sim.pair_virial_mode == 4 and sim.pair_virial_whole_box
    grid = BinGrid(sim.L, dim, None, 1)
    sums = ik_stress_sums(sim, grid, None, fused=False)[0]
    ref = -sums.sum(axis=0) / grid.volume
    scale = np.abs(ref).max()
    np.testing.assert_allclose(gk._sigma, ref, rtol=0, atol=1e-12 * scale)
    ref_random = -sums[PART_RANDOM] / grid.volume
    np.testing.assert_allclose(gk._random, ref_random, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(slabs.mean, apart.mean, rtol=0, atol=1e-12 * scale)
    # the same system with Green-Kubo alone: the total of step 6 is bitwise
    # the grid pass's (same rows, same order)
    alone = _case_sim(case)
    gk_alone = GreenKuboSampler(40, start=1, max_lag=8, blocks=2)
    alone.add(gk_alone)
    alone.run(6)
    assert alone.pair_virial_mode == 2
    assert np.array_equal(alone.pair_virial, sim.pair_virial)
    assert np.array_equal(gk_alone._sigma, gk._sigma)
    assert np.array_equal(gk_alone._random, gk._random)
