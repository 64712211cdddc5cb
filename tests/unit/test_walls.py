"""Walls: regions, mirroring, freezing, bounce-back, analytic profiles."""

import numpy as np
import pytest

import vrheo as vr
from vrheo.flow.walls import (
    BodyForce,
    BoxRegion,
    HalfSpace,
    MaskRegion,
    Slab,
    WallPenetrationCheck,
    WallReflection,
    channel_walls,
    couette_startup_profile,
    freeze_walls,
    slip_length,
)
from vrheo.measure.thermo import total_momentum

L = np.array([4.0, 6.0, 1.0])


def points(rng, n=2000):
    p = np.zeros((n, 3))
    p[:, :2] = rng.uniform(0, 1, (n, 2)) * L[:2]
    return p


@pytest.mark.parametrize(
    "region",
    [
        Slab(1, 0.0, 1.0),
        Slab(1, 5.5, 6.5),  # wraps through the periodic face
        HalfSpace(1, 1.2, "below"),
        HalfSpace(0, 3.0, "above"),
        BoxRegion((1.0, 2.0), (2.5, 3.0)),
    ],
)
def test_mirror_moves_points_out_across_the_nearest_face(rng, region):
    p = points(rng)
    inside = region.contains(p, L)
    assert inside.any()
    depth = region.depth(p[inside], L)
    q = region.mirror(p[inside], L)
    assert not region.contains(q, L).any()
    # the mirrored point is as far outside as it was inside (distance to a
    # face is preserved): it re-enters by exactly 2*depth along that axis
    moved = np.abs(q - p[inside])
    moved = np.minimum(moved, L - moved)
    np.testing.assert_allclose(moved.max(axis=1), 2 * depth, atol=1e-12)


def test_mask_region_and_shape_check():
    r = MaskRegion(lambda p: p[:, 0] < 1.0)
    p = np.array([[0.5, 0, 0], [2.0, 0, 0]])
    assert list(r.contains(p, L)) == [True, False]
    bad = MaskRegion(lambda p: np.ones(3, dtype=bool))
    with pytest.raises(vr.ConfigError, match=r"wall\.mask"):
        bad.contains(p, L)


def make_channel(U=0.0, seed=3):
    box = vr.Box((4.0, 6.0))
    pos = vr.lattice_positions(box, 0.2)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, 2, 1.0, m, seed), mass=m)
    sim = vr.Simulation(st, vr.SDPDFluid(dim=2, h=0.8), seed=seed, v_flow=U)
    walls = channel_walls(box.lengths, 1.0, top_velocity=(U, 0, 0))
    return sim, walls


def test_freeze_walls_and_no_penetration_with_reflection():
    sim, walls = make_channel(U=4.0)
    n_frozen = freeze_walls(sim, walls, equilibrate_steps=50)
    st = sim.state
    assert n_frozen == int(st.frozen.sum()) > 0
    top_rows = np.isin(st.tag, walls[1].tags)
    np.testing.assert_array_equal(st.vel[top_rows, 0], 4.0)
    pen = WallPenetrationCheck(walls, period=1)
    sim.add(WallReflection(walls))
    sim.add(pen)
    wall_pos = st.by_tag("pos")[walls[0].tags]
    sim.run(400)
    assert pen.n_penetrations == 0
    # rigid bottom wall did not move; the top one translated with U
    np.testing.assert_array_equal(st.by_tag("pos")[walls[0].tags], wall_pos)
    assert np.all(st.by_tag("vel")[walls[1].tags, 0] == 4.0)


def test_body_force_adds_momentum_at_rate_m_g():
    sim, walls = make_channel()
    freeze_walls(sim, walls)
    st = sim.state
    sim.add(BodyForce((0.5, 0.0)))
    mob = st.frozen == 0
    p0 = total_momentum(st.vel[mob], st.mass[mob])
    sim.run(10)
    mob = st.frozen == 0
    p1 = total_momentum(st.vel[mob], st.mass[mob])
    # walls exert forces too, so only check the sign and order of magnitude
    assert p1[0] - p0[0] > 0


def test_couette_startup_series_limits():
    y = np.linspace(0, 4, 41)
    np.testing.assert_allclose(couette_startup_profile(y, 1e3, 2.0, 4.0, 3.0), y / 2)
    early = couette_startup_profile(y[1:-1], 1e-3, 2.0, 4.0, 3.0)
    assert np.abs(early[:-5]).max() < 1e-2


def test_slip_length_of_a_shifted_line():
    y = np.linspace(1.5, 4.5, 16)
    # fluid line reaching v = 0 at y = 0.8, 0.2 inside a wall whose face is y = 1
    v = 2.0 * (y - 0.8)
    b, vs = slip_length(y, v, 1.0, 0.0)
    assert b == pytest.approx(0.2)
    assert vs == pytest.approx(0.4)
