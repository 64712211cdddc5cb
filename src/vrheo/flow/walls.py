"""Rigid and moving walls of frozen SDPD particles (docs/theory.md section 8).

A wall is a region of space filled with particles taken from an equilibrated
fluid and then frozen (the seed paper equilibrates, then freezes the particles
inside the wall region), so the wall has the fluid's random structure and no
layering. Frozen particles enter the density sums and the pair forces of the
fluid with their prescribed velocity (zero for a rigid wall, ``U`` for a
moving one), are never integrated, and translate rigidly with that velocity
(a wall moving parallel to itself along a periodic axis stays in place as a
region).

Regions are geometric predicates on positions, re-evaluated whenever asked:
``HalfSpace``, ``Slab`` (periodic aware), ``BoxRegion`` (a corner or an
obstacle), ``MaskRegion`` (any user callable). They work in 2D and 3D.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError

if TYPE_CHECKING:
    from ..operations import SimulationView


class Region:
    """A region of the box: ``contains(pos, L)`` -> (N,) bool; ``depth`` >= 0 inside."""

    def contains(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Boolean mask of the positions inside the region."""
        return self.depth(pos, L) > 0.0

    def depth(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Distance inside the region (> 0 inside, 0 outside)."""
        raise NotImplementedError

    def mirror(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Positions reflected out of the region through its nearest face
        (regions a wall bounce-back can use)."""
        raise NotImplementedError


def _periodic_interval_depth(x: np.ndarray, lo: float, hi: float, Lk: float):
    """Depth of x inside the periodic interval [lo, hi) (hi may exceed Lk)."""
    width = hi - lo
    s = np.mod(x - lo, Lk)  # position within the period, from lo
    inside = s < width
    return np.where(inside, np.minimum(s, width - s), 0.0)


@dataclass(frozen=True)
class Slab(Region):
    """``lo <= x_axis < hi`` (periodic: ``hi`` may exceed the box, wrapping round)."""

    axis: int
    lo: float
    hi: float

    def __post_init__(self) -> None:
        if self.axis not in (0, 1, 2):
            raise ConfigError("wall.axis", self.axis, "0, 1 or 2")
        if not self.hi > self.lo:
            raise ConfigError("wall.hi", self.hi, f"a value > lo = {self.lo}")

    def depth(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Distance to the nearest slab face, inside the slab."""
        return _periodic_interval_depth(
            pos[:, self.axis], self.lo, self.hi, L[self.axis]
        )

    def mirror(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Positions (inside) mirrored across the nearest slab face."""
        out = pos.copy()
        Lk = L[self.axis]
        width = self.hi - self.lo
        s = np.mod(pos[:, self.axis] - self.lo, Lk)
        x = np.where(s < 0.5 * width, self.lo - s, self.hi + (width - s))
        out[:, self.axis] = np.mod(x, Lk)
        return out


@dataclass(frozen=True)
class HalfSpace(Region):
    """``x_axis < position`` (``side="below"``) or ``>= position`` (``"above"``).

    In a periodic box a half-space is the slab between the face and the box
    edge: ``[0, position)`` or ``[position, L)``.
    """

    axis: int
    position: float
    side: str = "below"

    def __post_init__(self) -> None:
        if self.side not in ("below", "above"):
            raise ConfigError("wall.side", self.side, "'below' or 'above'")

    def depth(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Distance inside the half-space (measured to its face only)."""
        x = pos[:, self.axis]
        d = self.position - x if self.side == "below" else x - self.position
        return np.where(d > 0, d, 0.0)

    def mirror(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Positions (inside) mirrored across the face."""
        out = pos.copy()
        out[:, self.axis] = np.mod(
            2.0 * self.position - pos[:, self.axis], L[self.axis]
        )
        return out


@dataclass(frozen=True)
class BoxRegion(Region):
    """Axis-aligned box ``lo <= x < hi`` (a square corner, an obstacle)."""

    lo: Sequence[float]
    hi: Sequence[float]

    def depth(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Distance to the nearest face, inside the box."""
        dim = len(self.lo)
        d = np.full(pos.shape[0], np.inf)
        for k in range(dim):
            lo, hi = float(self.lo[k]), float(self.hi[k])
            if not hi > lo:
                raise ConfigError(f"wall.hi[{k}]", hi, f"a value > lo = {lo}")
            x = pos[:, k]
            dk = np.minimum(x - lo, hi - x)
            d = np.minimum(d, dk)
        return np.where(d > 0, d, 0.0)

    def mirror(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Positions (inside) mirrored across the nearest face of the box."""
        dim = len(self.lo)
        lo = np.asarray(self.lo, dtype=np.float64)
        hi = np.asarray(self.hi, dtype=np.float64)
        x = pos[:, :dim]
        gaps = np.concatenate([x - lo, hi - x], axis=1)  # (N, 2 dim)
        face = np.argmin(gaps, axis=1)
        out = pos.copy()
        rows = np.arange(pos.shape[0])
        k = face % dim
        low = face < dim
        target = np.where(low, lo[k], hi[k])
        out[rows, k] = np.mod(2.0 * target - x[rows, k], L[k])
        return out


@dataclass(frozen=True)
class MaskRegion(Region):
    """Any user region: ``fn(pos) -> (N,) bool`` (depth 1 inside, 0 outside)."""

    fn: Callable[[np.ndarray], np.ndarray]

    def depth(self, pos: np.ndarray, L: np.ndarray) -> np.ndarray:
        """1 inside, 0 outside (a mask carries no distance)."""
        m = np.asarray(self.fn(pos), dtype=bool)
        if m.shape != (pos.shape[0],):
            raise ConfigError(
                "wall.mask", m.shape, f"a boolean array of shape ({pos.shape[0]},)"
            )
        return m.astype(np.float64)


@dataclass
class Wall:
    """A wall: a region and the velocity of its particles [length/time]."""

    region: Region
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    name: str = "wall"
    tags: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def velocity3(self) -> np.ndarray:
        """Velocity as a (3,) array."""
        v = np.zeros(3)
        v[: len(self.velocity)] = self.velocity
        return v


def freeze_walls(
    sim: SimulationView, walls: Sequence[Wall], equilibrate_steps: int = 0
) -> int:
    """Equilibrate the fluid, then freeze the particles inside each wall.

    The frozen particles get the wall's velocity and stop being integrated.
    Each wall keeps the tags of its particles. Returns the number frozen.

    Args:
        sim: the simulation (a periodic box filled with fluid).
        walls: the walls, in order (a particle is taken by the first wall
            whose region contains it).
        equilibrate_steps: steps of free fluid run first (the seed paper: 1e4).
    """
    if equilibrate_steps:
        sim.run(int(equilibrate_steps))
    st = sim.state
    taken = st.frozen.astype(bool)
    total = 0
    for w in walls:
        inside = w.region.contains(st.pos, sim.L) & ~taken
        if not inside.any():
            raise ConfigError(
                f"{w.name}.region", w.region, "a region containing particles"
            )
        st.frozen[inside] = 1
        st.vel[inside] = w.velocity3
        st.vel_pred[inside] = w.velocity3
        w.tags = np.sort(st.tag[inside])
        taken |= inside
        total += int(inside.sum())
    # the fluid's momentum relative to the walls starts at zero
    mob = st.frozen == 0
    st.vel[mob] -= (st.mass[mob, None] * st.vel[mob]).sum(0) / st.mass[mob].sum()
    sim.invalidate_forces()
    return total


class WallReflection:
    """Post-step operation: bounce-back of fluid particles that entered a wall.

    The frozen particles of a wall keep the fluid's random structure, so a
    thermal particle can squeeze between them (at pb = 0 the pressure barrier
    is weak). Every ``period`` steps (default every step) a mobile particle
    found inside a wall region is mirrored across the nearest face and its
    velocity is bounced back relative to the wall, ``v <- 2 U_wall - v``
    (no-slip on average; Revenga, Zuniga & Espanol 1998). Needs regions with a
    ``mirror`` method (``Slab``, ``HalfSpace``, ``BoxRegion``).
    ``n_reflections`` counts them.
    """

    #: completes the step: samplers see the state the walls allow
    category = "constraint"

    def __init__(self, walls: Sequence[Wall], period: int = 1) -> None:
        self.walls = list(walls)
        for w in self.walls:
            if not hasattr(w.region, "mirror"):
                raise ConfigError(
                    f"{w.name}.region",
                    type(w.region).__name__,
                    "a Slab, HalfSpace or BoxRegion for reflecting walls",
                )
        self.period = int(period)
        self.n_reflections = 0

    def __call__(self, sim: SimulationView) -> None:
        """Reflect the particles inside a wall."""
        st = sim.state
        for w in self.walls:
            inside = w.region.contains(st.pos, sim.L) & (st.frozen == 0)
            if not inside.any():
                continue
            idx = np.nonzero(inside)[0]
            st.pos[idx] = w.region.mirror(st.pos[idx], sim.L)
            st.vel[idx] = 2.0 * w.velocity3 - st.vel[idx]
            self.n_reflections += idx.size


class WallPenetrationCheck:
    """Post-step operation: fluid particles found inside a wall region.

    Every ``period`` steps, counts mobile particles deeper than ``tolerance``
    inside any wall region (the wall surface is a random arrangement of frozen
    particles, so the geometric face is only defined to about dx/2).
    ``max_depth`` and ``n_penetrations`` (particle-samples) accumulate; with
    ``raise_on_penetration`` the run stops with a message.
    """

    category = "sampler"

    def __init__(
        self,
        walls: Sequence[Wall],
        period: int = 10,
        tolerance: float = 0.0,
        raise_on_penetration: bool = False,
    ) -> None:
        self.walls = list(walls)
        self.period = int(period)
        self.tolerance = float(tolerance)
        self.raise_on_penetration = raise_on_penetration
        self.max_depth = 0.0
        self.n_penetrations = 0
        self.n_checks = 0

    def __call__(self, sim: SimulationView) -> None:
        """Check the current positions."""
        st = sim.state
        mob = st.frozen == 0
        pos = st.pos[mob]
        for w in self.walls:
            depth = w.region.depth(pos, sim.L)
            deep = depth > self.tolerance
            self.max_depth = max(self.max_depth, float(depth.max(initial=0.0)))
            if deep.any():
                self.n_penetrations += int(deep.sum())
                if self.raise_on_penetration:
                    from ..errors import SimulationUnstable

                    raise SimulationUnstable(
                        f"step {st.step}: {int(deep.sum())} fluid particle(s) "
                        f"penetrated {w.name} (depth up to {depth.max():.3g}); "
                        "raise pb or c, or lower the wall speed"
                    )
        self.n_checks += 1


def slip_length(
    y: np.ndarray, v: np.ndarray, wall_y: float, wall_v: float, fit_range=None
) -> tuple[float, float]:
    """Slip length from a linear fit of a near-wall profile ``v(y)``.

    The fitted line ``v = a + b y`` reaches the wall velocity at
    ``y_s = (wall_v - a)/b``; the slip length is ``|y_s - wall_y|`` measured
    into the wall side (positive when the fluid slips). Returns
    ``(slip_length, slip_velocity)`` where the slip velocity is the fitted
    fluid velocity at the wall face minus the wall velocity.
    """
    y = np.asarray(y)
    v = np.asarray(v)
    if fit_range is not None:
        keep = (y >= fit_range[0]) & (y <= fit_range[1])
        y, v = y[keep], v[keep]
    b, a = np.polyfit(y, v, 1)
    v_face = a + b * wall_y
    y_s = (wall_v - a) / b
    # the wall lies on the side of wall_y away from the fluid samples
    side = -1.0 if np.mean(y) > wall_y else 1.0
    return float((wall_y - y_s) * -side), float(v_face - wall_v)


class BodyForce:
    """Uniform body acceleration ``g`` on every mobile particle (force operation).

    ``f_i += m_i g``; drives Poiseuille flow in a walled channel. ``g`` is a
    (D,) or (3,) acceleration [length/time^2].
    """

    def __init__(self, g: Sequence[float]) -> None:
        gv = np.zeros(3)
        gv[: len(g)] = g
        if not np.all(np.isfinite(gv)):
            raise ConfigError("body_force.g", tuple(g), "a finite acceleration")
        self.g = gv

    def add_forces(self, sim: SimulationView) -> None:
        """Add ``m g`` to the force of every mobile particle."""
        st = sim.state
        mob = st.frozen == 0
        st.force[mob] += st.mass[mob, None] * self.g


def channel_walls(
    box_lengths: Sequence[float],
    wall_thickness: float,
    axis: int = 1,
    top_velocity: Sequence[float] = (0.0, 0.0, 0.0),
    bottom_velocity: Sequence[float] = (0.0, 0.0, 0.0),
) -> tuple[Wall, Wall]:
    """Two slab walls bounding a channel along ``axis`` (Couette/Poiseuille).

    The bottom wall fills ``[0, w)`` and the top wall ``[L - w, L)``; the
    channel is ``[w, L - w)``, of width ``L - 2w``. Use ``w >= h`` so every
    fluid particle has full kernel support.
    """
    L = float(box_lengths[axis])
    w = float(wall_thickness)
    if not 0 < w < 0.5 * L:
        raise ConfigError("wall_thickness", w, f"0 < w < L/2 = {0.5 * L:g}")
    bottom = Wall(Slab(axis, 0.0, w), tuple(bottom_velocity), "bottom_wall")
    top = Wall(Slab(axis, L - w, L), tuple(top_velocity), "top_wall")
    return bottom, top


def couette_startup_profile(
    y: np.ndarray, t: float, U: float, H: float, nu: float, n_terms: int = 200
) -> np.ndarray:
    """Start-up of plane Couette flow (docs/theory.md section 10).

    Wall at ``y = 0`` at rest, wall at ``y = H`` moving with ``U`` from t = 0:
    ``v = U y/H - (2U/pi) sum_n (-1)^(n+1)/n sin(n pi y/H) exp(-n^2 pi^2 nu t/H^2)``.
    """
    y = np.asarray(y, dtype=np.float64)
    n = np.arange(1, n_terms + 1, dtype=np.float64)
    decay = np.exp(-(n**2) * np.pi**2 * nu * t / H**2)
    # terms below 1e-17 of the first change nothing in double precision
    keep = decay >= 1e-17 * decay[0]
    n, decay = n[keep], decay[keep]
    amp = 2.0 * U / np.pi * np.where(n % 2 == 1, 1.0, -1.0) / n * decay
    series = np.sin(np.pi * np.multiply.outer(y, n) / H) @ amp
    return U * y / H - series
