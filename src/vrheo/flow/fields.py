"""Target velocity fields ``v_bar(x)`` of the arbitrary-flow boundary condition.

docs/theory.md section 8. A field is an object with ``dim`` and
``__call__(x) -> v`` taking positions ``x`` as an ``(N, 3)`` (or ``(N, D)``)
float array [length] and returning ``(N, 3)`` velocities [length/time]
(third column zero in 2D), the layout of every ``State`` array.

Four kinds of field:

* :class:`LinearFlow`: ``v_bar(x) = v_c + L (x - x_c)`` with the velocity
  gradient ``L_ab = d v_bar_a / d x_b`` (the Bird et al. 1987 family, seed
  eq. 10 read as the gradient tensor). Presets :func:`simple_shear`,
  :func:`planar_extension`, :func:`uniaxial_extension` and :func:`mixed_flow`
  build exactly the ``L`` of docs/theory.md section 8::

      L_3D = [[eps,      gamma_x,            0             ],
              [gamma_y, -eps (1 + q) / 2,    0             ],
              [0,        0,                 -eps (1 - q) / 2]]
      L_2D = [[eps, gamma_x], [gamma_y, -eps]]          (q = 1 forced)

* :class:`NodalField`: velocities at the ``2^D`` corner nodes, bilinear (2D) or
  trilinear (3D) interpolation (seed eq. 9).
* :class:`GridField`: values on a regular grid (a continuum solver's output),
  multilinear interpolation.
* :class:`CallableField`: any Python callable.

:func:`check_divergence` estimates ``div v_bar`` by central differences and
warns (``warnings.warn``) when the field is not divergence-free within a
relative tolerance (the scheme targets incompressible flow, seed sec. III).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import ConfigError

if TYPE_CHECKING:
    from .domain import FlowDomain

#: default relative tolerance of the divergence check: |div v| / |grad v|
DIVERGENCE_TOL = 1e-3


def _as_positions(x: np.ndarray, dim: int) -> np.ndarray:
    """(N, 3) float64 C-contiguous copy/view of positions given as (N, D|3)."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] not in (dim, 3):
        raise ConfigError("positions", x.shape, f"an (N, {dim}) or (N, 3) array")
    if x.shape[1] == 3:
        return np.ascontiguousarray(x)
    out = np.zeros((x.shape[0], 3))
    out[:, :dim] = x
    return out


def _as_point(value: object, dim: int, key: str) -> np.ndarray:
    """A point/vector given with D or 3 entries as a (3,) array (z = 0 in 2D)."""
    arr = np.zeros(3)
    if value is None:
        return arr
    v = np.asarray(value, dtype=np.float64).ravel()
    if v.shape[0] not in (dim, 3) or not np.all(np.isfinite(v)):
        raise ConfigError(key, value, f"{dim} finite numbers")
    arr[:dim] = v[:dim]
    return arr


class VelocityField:
    """Base class: a target velocity field in ``dim`` dimensions.

    Subclasses implement :meth:`evaluate` on ``(N, 3)`` positions; ``__call__``
    validates the input and always returns an ``(N, 3)`` array.
    """

    dim: int

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Velocities ``v_bar(x)`` [length/time], (N, 3), z = 0 in 2D."""
        pos = _as_positions(x, self.dim)
        v = self.evaluate(pos)
        if self.dim == 2:
            v[:, 2] = 0.0
        return v

    def evaluate(self, pos: np.ndarray) -> np.ndarray:
        """(N, 3) velocities at (N, 3) positions; implemented by subclasses."""
        raise NotImplementedError

    def gradient_at(self, x: np.ndarray, step: float) -> np.ndarray:
        """Central-difference velocity gradient ``G_ab = dv_a/dx_b``, (N, 3, 3)."""
        pos = _as_positions(x, self.dim)
        G = np.zeros((pos.shape[0], 3, 3))
        for b in range(self.dim):
            e = np.zeros(3)
            e[b] = step
            G[:, :, b] = (self(pos + e) - self(pos - e)) / (2.0 * step)
        return G


class LinearFlow(VelocityField):
    """Homogeneous flow ``v_bar(x) = v_c + L (x - x_c)`` (docs/theory.md section 8).

    Args:
        L: velocity gradient ``L_ab = d v_bar_a / d x_b`` [1/time], a (D, D) or
            (3, 3) array; the dimension is ``dim`` or, if omitted, D = L's size.
        x_c: centre [length] (the stagnation point when ``v_c = 0``); D or 3
            numbers, default the origin.
        v_c: velocity at ``x_c`` [length/time], default 0.
        dim: 2 or 3 (needed only to embed a (3, 3) L in 2D).

    A non-zero trace (compressible flow) triggers a warning.
    """

    def __init__(
        self,
        L: np.ndarray,
        x_c: np.ndarray | None = None,
        v_c: np.ndarray | None = None,
        dim: int | None = None,
    ) -> None:
        Lin = np.asarray(L, dtype=np.float64)
        if Lin.ndim != 2 or Lin.shape[0] != Lin.shape[1] or Lin.shape[0] not in (2, 3):
            raise ConfigError("L", Lin.shape, "a (2, 2) or (3, 3) velocity gradient")
        if not np.all(np.isfinite(Lin)):
            raise ConfigError("L", Lin.tolist(), "finite entries")
        if dim is None:
            dim = Lin.shape[0]
        if dim not in (2, 3) or Lin.shape[0] < dim:
            raise ConfigError("dim", dim, f"2 or 3, at most the size of L {Lin.shape}")
        self.dim = int(dim)
        self.L = np.zeros((3, 3))
        self.L[:dim, :dim] = Lin[:dim, :dim]
        if (
            dim == 2
            and Lin.shape[0] == 3
            and np.any(Lin[2, :] != 0) | np.any(Lin[:, 2] != 0)
        ):
            raise ConfigError("L", Lin.tolist(), "zero third row and column in 2D")
        self.x_c = _as_point(x_c, self.dim, "x_c")
        self.v_c = _as_point(v_c, self.dim, "v_c")
        scale = float(np.linalg.norm(self.L))
        div = float(np.trace(self.L))
        if scale > 0 and abs(div) > DIVERGENCE_TOL * scale:
            warnings.warn(
                f"LinearFlow: tr L = {div:.4g} (|L| = {scale:.4g}): the imposed "
                "flow is not divergence-free",
                stacklevel=2,
            )

    def evaluate(self, pos: np.ndarray) -> np.ndarray:
        """``v_c + (x - x_c) L^T`` for (N, 3) positions."""
        return self.v_c[None, :] + (pos - self.x_c[None, :]) @ self.L.T

    def gradient_at(self, x: np.ndarray, step: float = 0.0) -> np.ndarray:
        """The constant gradient L at every point, (N, 3, 3)."""
        n = _as_positions(x, self.dim).shape[0]
        return np.broadcast_to(self.L, (n, 3, 3)).copy()

    @property
    def gradient(self) -> np.ndarray:
        """``L`` as a (D, D) array [1/time]."""
        return self.L[: self.dim, : self.dim].copy()

    def with_centre(self, x_c: np.ndarray) -> LinearFlow:
        """The same gradient and ``v_c`` about another centre ``x_c``."""
        return LinearFlow(self.gradient, x_c=x_c, v_c=self.v_c, dim=self.dim)

    def __repr__(self) -> str:
        return (
            f"LinearFlow(L={self.gradient.tolist()}, x_c={self.x_c[: self.dim]}, "
            f"v_c={self.v_c[: self.dim]})"
        )


def flow_gradient(
    eps_dot: float = 0.0,
    gamma_x: float = 0.0,
    gamma_y: float = 0.0,
    q: float | None = None,
    dim: int = 2,
) -> np.ndarray:
    """The (D, D) velocity gradient of the flow family of docs/theory.md section 8.

    ``L_3D = [[eps, gamma_x, 0], [gamma_y, -eps(1+q)/2, 0], [0, 0, -eps(1-q)/2]]``;
    in 2D ``L = [[eps, gamma_x], [gamma_y, -eps]]`` and ``q`` must be 1 (or None:
    ``tr L = 0``). In 3D ``q`` defaults to 1 (planar extension in x-y).
    """
    if dim not in (2, 3):
        raise ConfigError("dim", dim, "2 or 3")
    for key, val in (("eps_dot", eps_dot), ("gamma_x", gamma_x), ("gamma_y", gamma_y)):
        if not math.isfinite(val):
            raise ConfigError(key, val, "a finite rate")
    if dim == 2:
        if q is not None and q != 1:
            raise ConfigError("q", q, "q = 1 (or None) in 2D: tr L = 0 forces q = 1")
        return np.array([[eps_dot, gamma_x], [gamma_y, -eps_dot]], dtype=np.float64)
    q = 1.0 if q is None else float(q)
    if not math.isfinite(q):
        raise ConfigError("q", q, "a finite number")
    return np.array(
        [
            [eps_dot, gamma_x, 0.0],
            [gamma_y, -0.5 * eps_dot * (1.0 + q), 0.0],
            [0.0, 0.0, -0.5 * eps_dot * (1.0 - q)],
        ]
    )


def preset_gradient(
    preset: str,
    dim: int,
    gamma_dot: float = 0.0,
    epsilon_dot: float = 0.0,
    q: float = 1.0,
    gamma_dot_x: float = 0.0,
    gamma_dot_y: float = 0.0,
    L: object = None,
) -> np.ndarray:
    """The (D, D) imposed velocity gradient of an experiment's flow.

    The one place that maps a preset and its rates to ``L`` (docs/theory.md
    section 8): ``simple_shear`` has only ``L_xy = gamma_dot``; the extension
    presets and ``mixed`` are members of :func:`flow_gradient` (planar:
    ``q = 1``, uniaxial: ``q = 0``, in 2D always ``q = 1``; ``mixed`` adds
    ``L_xy = gamma_dot_x``, ``L_yx = gamma_dot_y``); an explicit ``L`` is
    returned as given; ``none`` is zero.
    """
    if L is not None:
        return np.asarray(L, dtype=np.float64)
    if preset == "simple_shear":
        out = np.zeros((dim, dim))
        out[0, 1] = gamma_dot
        return out
    if preset in ("planar_extension", "uniaxial_extension", "mixed"):
        qq = 1.0 if (dim == 2 or preset == "planar_extension") else q
        if preset == "uniaxial_extension":
            qq = 0.0
        mixed = preset == "mixed"
        return flow_gradient(
            epsilon_dot,
            gamma_dot_x if mixed else 0.0,
            gamma_dot_y if mixed else 0.0,
            qq if dim == 3 else None,
            dim,
        )
    return np.zeros((dim, dim))


def max_linear_speed(
    L: np.ndarray, box_lengths: np.ndarray, inner_lengths: np.ndarray, x_c
) -> float:
    """Largest ``|L (x - x_c)|`` over the corners of the imposed region.

    The imposed region (core and shell, edges ``inner_lengths``) is centred
    in the box of edges ``box_lengths``; a linear field is largest at one of
    its corners. This speed enters the time-step limits and Re, Ma, Pe.
    """
    L = np.asarray(L, dtype=np.float64)
    if not np.any(L):
        return 0.0
    D = L.shape[0]
    half = 0.5 * np.asarray(inner_lengths, dtype=np.float64)
    mid = 0.5 * np.asarray(box_lengths, dtype=np.float64)
    xc = np.asarray(x_c, dtype=np.float64)
    best = 0.0
    for corner in np.ndindex(*(2,) * D):
        x = mid + half * (2 * np.asarray(corner) - 1)
        best = max(best, float(np.linalg.norm(L @ (x - xc))))
    return best


def max_nodal_speed(values: np.ndarray, grow: float = 1.0) -> float:
    """Largest speed of gridded or nodal velocities ``(..., D)``, times ``grow``
    (nodal velocities given on the core are extrapolated over the shell)."""
    v = np.asarray(values, dtype=np.float64)
    return float(np.sqrt((v**2).sum(axis=-1)).max()) * grow


def simple_shear(
    gamma_dot: float, dim: int = 2, x_c: np.ndarray | None = None, v_c=None
) -> LinearFlow:
    """Simple shear ``v_bar_x = v_c,x + gamma_dot (y - y_c)``: only ``gamma_x``."""
    return LinearFlow(flow_gradient(gamma_x=gamma_dot, dim=dim), x_c, v_c, dim)


def planar_extension(
    eps_dot: float, dim: int = 2, x_c: np.ndarray | None = None, v_c=None
) -> LinearFlow:
    """Planar extension ``v_bar = eps_dot (x, -y[, 0])`` about ``x_c`` (q = 1)."""
    return LinearFlow(flow_gradient(eps_dot=eps_dot, q=1.0, dim=dim), x_c, v_c, dim)


def uniaxial_extension(
    eps_dot: float, x_c: np.ndarray | None = None, v_c=None
) -> LinearFlow:
    """3D uniaxial extension ``v_bar = eps_dot (x, -y/2, -z/2)`` (q = 0)."""
    return LinearFlow(flow_gradient(eps_dot=eps_dot, q=0.0, dim=3), x_c, v_c, 3)


def mixed_flow(
    eps_dot: float,
    gamma_x: float,
    gamma_y: float,
    q: float | None = None,
    dim: int = 2,
    x_c: np.ndarray | None = None,
    v_c=None,
) -> LinearFlow:
    """Any member of the family (``gamma_x = -gamma_y``: rotation)."""
    return LinearFlow(flow_gradient(eps_dot, gamma_x, gamma_y, q, dim), x_c, v_c, dim)


# -- multilinear interpolation kernel -------------------------------------------


@njit(cache=True)
def interpolate_multilinear(pos, origin, spacing, shape, values, dim, out):
    """Multilinear interpolation of nodal vectors at particle positions.

    Args:
        pos: (N, 3) positions [length].
        origin: (3,) position of node (0, 0, 0).
        spacing: (3,) node spacing per axis (> 0).
        shape: (3,) int64 node counts per axis (>= 2 on the first ``dim``
            axes; the third is 1 in 2D).
        values: (n_x * n_y * n_z, 3) nodal vectors, C order of (i, j, k).
        dim: 2 or 3.
        out: (N, 3) output.

    Per axis ``zeta = (x - x_i)/dx`` in the cell ``i = clamp(floor(.), 0, n-2)``,
    ``psi_1 = 1 - zeta``, ``psi_2 = zeta`` (docs/theory.md section 8); outside the grid
    the edge cell is extrapolated linearly (``zeta`` not clipped), so a linear
    field is reproduced exactly everywhere.
    """
    n = pos.shape[0]
    ny = shape[1]
    nz = shape[2]
    ncorner = 4 if dim == 2 else 8
    for p in range(n):
        ix, zx = _cell_and_fraction(pos[p, 0], origin[0], spacing[0], shape[0])
        iy, zy = _cell_and_fraction(pos[p, 1], origin[1], spacing[1], shape[1])
        iz = 0
        zz = 0.0
        if dim == 3:
            iz, zz = _cell_and_fraction(pos[p, 2], origin[2], spacing[2], shape[2])
        v0 = 0.0
        v1 = 0.0
        v2 = 0.0
        for corner in range(ncorner):
            bx = corner & 1
            by = (corner >> 1) & 1
            bz = (corner >> 2) & 1
            w = (zx if bx else 1.0 - zx) * (zy if by else 1.0 - zy)
            if dim == 3:
                w *= zz if bz else 1.0 - zz
            node = ((ix + bx) * ny + (iy + by)) * nz + iz + bz
            v0 += w * values[node, 0]
            v1 += w * values[node, 1]
            v2 += w * values[node, 2]
        out[p, 0] = v0
        out[p, 1] = v1
        out[p, 2] = v2 if dim == 3 else 0.0


@njit(inline="always", cache=True)
def _cell_and_fraction(x, x0, dx, n):
    """Cell index clamped to [0, n-2] and the unclipped fraction zeta in it."""
    s = (x - x0) / dx
    c = math.floor(s)
    if c < 0:
        c = 0
    elif c > n - 2:
        c = n - 2
    return c, s - c


class GridField(VelocityField):
    """Velocities on a regular grid, multilinear interpolation.

    Nodes at ``lo + (i/(n_x-1)) (hi - lo)`` per axis (the grid includes both
    ends); a continuum solver's nodal output fits directly.

    Args:
        values: nodal velocities, shape ``(n_x, n_y, 2)`` in 2D or
            ``(n_x, n_y, n_z, 3)`` in 3D (``n >= 2`` per axis); in 2D a last
            axis of 3 is accepted (third component ignored).
        lo, hi: first and last node positions per axis [length], ``hi > lo``.

    Outside ``[lo, hi]`` the edge cells are extrapolated linearly.
    """

    def __init__(self, values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        vals = np.asarray(values, dtype=np.float64)
        dim = vals.ndim - 1
        if dim not in (2, 3):
            raise ConfigError(
                "values",
                vals.shape,
                "an array of shape (n_x, n_y, 2) (2D) or (n_x, n_y, n_z, 3) (3D)",
            )
        expected = "(n_x, n_y, 2)" if dim == 2 else "(n_x, n_y, n_z, 3)"
        ok_last = vals.shape[-1] in ((2, 3) if dim == 2 else (3,))
        if not ok_last or any(s < 2 for s in vals.shape[:-1]):
            raise ConfigError(
                "values", vals.shape, f"an array of shape {expected} with n >= 2"
            )
        if not np.all(np.isfinite(vals)):
            raise ConfigError("values", "non-finite entries", "finite velocities")
        self.dim = dim
        self.lo = _as_point(lo, dim, "lo")
        self.hi = _as_point(hi, dim, "hi")
        if np.any(self.hi[:dim] <= self.lo[:dim]):
            raise ConfigError("hi", self.hi[:dim].tolist(), f"> lo = {self.lo[:dim]}")
        shape = np.ones(3, dtype=np.int64)
        shape[:dim] = vals.shape[:-1]
        self.shape = shape
        self.spacing = np.ones(3)
        self.spacing[:dim] = (self.hi[:dim] - self.lo[:dim]) / (shape[:dim] - 1)
        flat = np.zeros((int(np.prod(shape)), 3))
        flat[:, : min(vals.shape[-1], dim)] = vals.reshape(-1, vals.shape[-1])[:, :dim]
        self.values = np.ascontiguousarray(flat)

    @property
    def node_values(self) -> np.ndarray:
        """Nodal velocities reshaped to the grid, ``(n_x, n_y[, n_z], D)``."""
        s = tuple(int(v) for v in self.shape[: self.dim])
        return self.values[:, : self.dim].reshape(*s, self.dim).copy()

    def evaluate(self, pos: np.ndarray) -> np.ndarray:
        """Multilinear interpolation (compiled kernel)."""
        out = np.empty((pos.shape[0], 3))
        interpolate_multilinear(
            pos, self.lo, self.spacing, self.shape, self.values, self.dim, out
        )
        return out

    @classmethod
    def sample(
        cls,
        field: Callable[[np.ndarray], np.ndarray],
        lo: np.ndarray,
        hi: np.ndarray,
        shape: tuple[int, ...],
    ) -> GridField:
        """Grid of ``shape`` nodes between ``lo`` and ``hi`` holding ``field``."""
        dim = len(shape)
        lo3 = _as_point(lo, dim, "lo")
        hi3 = _as_point(hi, dim, "hi")
        axes = [np.linspace(lo3[a], hi3[a], shape[a]) for a in range(dim)]
        grid = np.meshgrid(*axes, indexing="ij")
        pts = np.zeros((grid[0].size, 3))
        for a in range(dim):
            pts[:, a] = grid[a].ravel()
        v = np.asarray(field(pts))[:, :dim]
        return cls(v.reshape(*shape, dim), lo3[:dim], hi3[:dim])


class NodalField(GridField):
    """Corner nodal velocities, bilinear (2D) / trilinear (3D) interpolation.

    Node convention (docs/theory.md section 8): per axis the two nodes are at
    ``alpha_1 <
    alpha_2`` and ``zeta = (alpha - alpha_1)/(alpha_2 - alpha_1)``,
    ``psi_1 = 1 - zeta``, ``psi_2 = zeta``,
    ``v_bar = sum_{a,b(,c)} psi_ax psi_by (psi_cz) v_ab(c)``.

    * ``nodes="outer"`` (default): nodes at the **outer corners of Omega_bc**,
      ``alpha_1 = l_0``, ``alpha_2 = l_0 + l + 2 l_bc`` (``zeta`` in [0, 1] on
      Omega_bc).
    * ``nodes="core"``: nodes at the **core corners**, ``alpha_1 = l_0 + l_bc``,
      ``alpha_2 = alpha_1 + l`` (the seed's ``(alpha - l_bc)/l``; ``zeta`` in
      ``[-l_bc/l, 1 + l_bc/l]`` on Omega_bc, i.e. linear extrapolation).

    Nodal values must be the target at the chosen nodes (use
    :meth:`from_field`); mixing conventions under-imposes gradients by
    ``l/(l + 2 l_bc)``. For a linear flow the interpolation is exact.

    In 2D, the seed's numbering (eq. 9) is ``1 = (x_1, y_2)``, ``2 = (x_2, y_2)``,
    ``3 = (x_2, y_1)``, ``4 = (x_1, y_1)`` (:meth:`from_seed_nodes`).

    Args:
        corner_values: ``(2, 2, D)`` (2D) or ``(2, 2, 2, D)`` (3D) velocities,
            index 0/1 = node at ``alpha_1``/``alpha_2`` on each axis.
        lo, hi: node coordinates ``alpha_1``, ``alpha_2`` per axis.
    """

    def __init__(self, corner_values: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        vals = np.asarray(corner_values, dtype=np.float64)
        dim = vals.ndim - 1
        if dim not in (2, 3) or vals.shape[:-1] != (2,) * dim:
            raise ConfigError(
                "corner_values",
                vals.shape,
                "an array of shape (2, 2, 2) (2D) or (2, 2, 2, 3) (3D)",
            )
        super().__init__(vals, lo, hi)

    @classmethod
    def from_seed_nodes(cls, v1, v2, v3, v4, lo, hi) -> NodalField:
        """2D nodes numbered as seed eq. (9).

        ``1 = (x_1, y_2)``, ``2 = (x_2, y_2)``, ``3 = (x_2, y_1)``, ``4 = (x_1, y_1)``.
        """
        c = np.zeros((2, 2, 2))
        c[0, 1] = np.asarray(v1, dtype=np.float64)[:2]
        c[1, 1] = np.asarray(v2, dtype=np.float64)[:2]
        c[1, 0] = np.asarray(v3, dtype=np.float64)[:2]
        c[0, 0] = np.asarray(v4, dtype=np.float64)[:2]
        return cls(c, lo, hi)

    @classmethod
    def from_field(
        cls,
        field: Callable[[np.ndarray], np.ndarray],
        domain: FlowDomain,
        nodes: str = "outer",
    ) -> NodalField:
        """Nodal values = ``field`` at the nodes of a ``FlowDomain`` convention."""
        lo, hi = node_bounds(domain, nodes)
        dim = domain.dim
        g = GridField.sample(field, lo, hi, (2,) * dim)
        return cls(g.node_values, lo[:dim], hi[:dim])


def node_bounds(
    domain: FlowDomain, nodes: str = "outer"
) -> tuple[np.ndarray, np.ndarray]:
    """``(alpha_1, alpha_2)`` per axis of the NodalField conventions, (3,) each."""
    if nodes == "outer":
        return domain.bc_lo.copy(), domain.bc_hi.copy()
    if nodes == "core":
        return domain.core_lo.copy(), domain.core_hi.copy()
    raise ConfigError("nodes", nodes, "'outer' (corners of Omega_bc) or 'core'")


class CallableField(VelocityField):
    """A user field: ``fn(x) -> v`` with x (N, 3) positions, v (N, D) or (N, 3).

    Args:
        fn: the callable (vectorised over particles).
        dim: 2 or 3.
    """

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray], dim: int) -> None:
        if not callable(fn):
            raise ConfigError("fn", fn, "a callable x (N,3) -> v (N,D)")
        if dim not in (2, 3):
            raise ConfigError("dim", dim, "2 or 3")
        self.fn = fn
        self.dim = int(dim)

    def evaluate(self, pos: np.ndarray) -> np.ndarray:
        """Calls ``fn`` and checks the shape of what it returns."""
        v = np.asarray(self.fn(pos), dtype=np.float64)
        if (
            v.ndim != 2
            or v.shape[0] != pos.shape[0]
            or v.shape[1]
            not in (
                self.dim,
                3,
            )
        ):
            raise ConfigError(
                "CallableField output",
                v.shape,
                f"an ({pos.shape[0]}, {self.dim}) or ({pos.shape[0]}, 3) array",
            )
        out = np.zeros((pos.shape[0], 3))
        out[:, : self.dim] = v[:, : self.dim]
        return out


def as_field(field: object, dim: int) -> VelocityField:
    """A VelocityField from a field, a plain callable or a (D, D) gradient."""
    if isinstance(field, VelocityField):
        if field.dim != dim:
            raise ConfigError("field.dim", field.dim, f"the domain dimension {dim}")
        return field
    if callable(field):
        return CallableField(field, dim)
    arr = np.asarray(field, dtype=np.float64)
    if arr.ndim == 2:
        return LinearFlow(arr, dim=dim)
    raise ConfigError("field", type(field).__name__, "a VelocityField or callable")


def check_divergence(
    field: VelocityField,
    lo: np.ndarray,
    hi: np.ndarray,
    tol: float = DIVERGENCE_TOL,
    n_per_axis: int = 9,
    warn: bool = True,
) -> float:
    """Relative divergence ``max |div v| / max |grad v|`` on a sample grid.

    Central differences with step ``1e-4`` of the smallest extent, on
    ``n_per_axis`` points per axis inside ``[lo, hi]`` (exact for linear and
    multilinear fields up to round-off). Warns (``UserWarning``) above ``tol``.

    Returns:
        The relative divergence (0 for a field with no gradient).
    """
    dim = field.dim
    lo3 = _as_point(lo, dim, "lo")
    hi3 = _as_point(hi, dim, "hi")
    # sample strictly inside cells (avoid the kinks of piecewise fields)
    frac = (np.arange(n_per_axis) + 0.5) / n_per_axis
    axes = [lo3[a] + frac * (hi3[a] - lo3[a]) for a in range(dim)]
    grid = np.meshgrid(*axes, indexing="ij")
    pts = np.zeros((grid[0].size, 3))
    for a in range(dim):
        pts[:, a] = grid[a].ravel()
    step = 1e-4 * float(np.min(hi3[:dim] - lo3[:dim]))
    G = field.gradient_at(pts, step)
    div = np.abs(np.trace(G[:, :dim, :dim], axis1=1, axis2=2))
    scale = float(np.max(np.linalg.norm(G[:, :dim, :dim], axis=(1, 2))))
    if scale == 0.0:
        return 0.0
    rel = float(div.max() / scale)
    if warn and rel > tol:
        warnings.warn(
            f"the prescribed velocity field is not divergence-free: max|div v| / "
            f"max|grad v| = {rel:.3g} > {tol:g} on [{lo3[:dim]}, {hi3[:dim]}]",
            stacklevel=2,
        )
    return rel
