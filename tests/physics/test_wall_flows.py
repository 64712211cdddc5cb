"""Walls combined with the arbitrary-flow boundary condition (paper Fig. 10).

The target field is imposed in Omega_bc on the free faces only: wall particles
are frozen and the imposition touches mobile particles only, so where a wall
fills the shell nothing is imposed. Cases (2D, paper fluid, core 6h, shell 2h,
buffer 2h, planar extension eps_dot = 1):

* stagnation flow against a wall: a wall fills the box below the core's bottom
  face; v_bar = eps_dot (x - x_c, -(y - y_w)) has its stagnation point on the
  wall surface;
* flow past a square corner: a wall fills the lower-left quadrant below and
  left of the core centre; the stagnation point sits on the corner;
* open face (permeable membrane, seed Fig. 10c): the same stagnation field
  with no wall, i.e. v_bar = 0 on a face that particles cross by diffusion.

CI runs a few thousand steps; the 1e5-step stability runs are the slow
variant.
"""

import numpy as np
import pytest

import vrheo as vr
from vrheo.flow.domain import FlowDomain
from vrheo.flow.fields import LinearFlow
from vrheo.flow.imposition import VelocityImposition
from vrheo.flow.walls import (
    BoxRegion,
    Slab,
    Wall,
    WallPenetrationCheck,
    WallReflection,
    freeze_walls,
)

from .checks import seed as run_seed

H = 0.8


class DensityMap:
    """Time-averaged 2D binned fluid density over a rectangle (post-step)."""

    def __init__(self, lo, hi, nbins, period=20):
        self.lo, self.hi, self.nbins, self.period = lo, hi, nbins, period
        self.count = np.zeros(nbins)
        self.samples = 0

    def __call__(self, sim):
        st = sim.state
        mob = st.frozen == 0
        c, _, _ = np.histogram2d(
            st.pos[mob, 0],
            st.pos[mob, 1],
            bins=self.nbins,
            range=[[self.lo[0], self.hi[0]], [self.lo[1], self.hi[1]]],
        )
        self.count += c
        self.samples += 1


def wall_flow(case, steps, seed=1):
    dom = FlowDomain(l=6 * H, l_bc=2 * H, l_0=2 * H, dx=0.2, dim=2)
    fluid = vr.SDPDFluid(dim=2, h=H, eta=3.0, c=80.0, kT=1.0)
    eps = 1.0
    y_w = dom.core_lo[1]
    xc = dom.center.copy()
    walls = []
    if case == "wall":
        # a plate of thickness 1.5 h whose top face is the core's bottom face:
        # the field pushes fluid onto both faces (below the plate v_bar points
        # up), so the periodic image under the plate is not drained (a
        # half-space wall would cavitate there)
        xc[1] = y_w
        walls = [Wall(Slab(1, y_w - 1.5 * H, y_w), name="wall")]
    elif case == "corner":
        xc[0], xc[1] = dom.center[0], dom.center[1]
        walls = [Wall(BoxRegion((0.0, 0.0), (xc[0], xc[1])), name="corner")]
    else:  # open face: the same stagnation field, no wall
        xc[1] = y_w
    field = LinearFlow(np.array([[eps, 0.0], [0.0, -eps]]), x_c=xc[:2])
    seed = run_seed(seed)
    st = dom.build(fluid, seed=seed)
    sim = vr.Simulation(st, fluid, dt=None, seed=seed, v_flow=eps * dom.lengths.max())
    if walls:
        freeze_walls(sim, walls, equilibrate_steps=300)
        sim.add(WallReflection(walls))
    pen = WallPenetrationCheck(walls, period=10) if walls else None
    if pen:
        sim.add(pen)
    sim.add(VelocityImposition(field, dom, period=10))
    # density over the fluid part of the core, more than h from the walls
    lo = dom.core_lo[:2].copy()
    hi = dom.core_hi[:2].copy()
    if case == "wall":
        lo[1] += H
    dmap = DensityMap(lo, hi, (4, 2) if case == "wall" else (4, 4), period=20)
    sim.run(steps // 3)
    sim.add(dmap)
    sim.run(steps - steps // 3)
    return sim, dmap, pen, field, dom


def density_fluctuation(dmap, mask=None):
    c = dmap.count / dmap.samples
    if mask is not None:
        c = c[mask]
    c = c[c > 0]
    return float(np.abs(c / c.mean() - 1).max())


def check_stable(case, steps):
    """Run `case` for `steps` and check density fluctuations and penetration."""
    sim, dmap, pen, field, dom = wall_flow(case, steps)
    mask = None
    if case == "corner":
        # leave out the bins inside the corner wall and within h of it
        xs = np.linspace(dmap.lo[0], dmap.hi[0], 5)
        ys = np.linspace(dmap.lo[1], dmap.hi[1], 5)
        xc, yc = dom.center[0], dom.center[1]
        X, Y = np.meshgrid(
            0.5 * (xs[1:] + xs[:-1]), 0.5 * (ys[1:] + ys[:-1]), indexing="ij"
        )
        mask = ~((xc + H > X) & (yc + H > Y))
    fluct = density_fluctuation(dmap, mask)
    rho = sim.state.mass * sim.state.d
    mob = sim.state.frozen == 0
    print(
        f"{case}: {sim.step} steps, max |rho_bin/mean - 1| = {fluct:.3f}, "
        f"particle density range [{rho[mob].min():.3f}, {rho[mob].max():.3f}]"
        + (f", penetrations {pen.n_penetrations}" if pen else "")
    )
    assert fluct < 0.05
    if pen:
        assert pen.n_penetrations == 0


@pytest.mark.validation
@pytest.mark.parametrize("case", ["wall", "corner", "open"])
def test_wall_flows_run_stably(case):
    check_stable(case, 3000)


@pytest.mark.validation
@pytest.mark.slow
@pytest.mark.parametrize("case", ["wall", "corner", "open"])
def test_wall_flows_stable_for_1e5_steps(case):
    check_stable(case, 100_000)
