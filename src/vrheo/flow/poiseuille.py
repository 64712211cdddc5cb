"""Reverse (periodic, double) Poiseuille flow: opposite body forces in two halves.

docs/theory.md section 10 (Backer et al. 2005). In a box periodic along ``y`` of
period ``L``, the body acceleration is ``+g e_x`` on ``0 <= y < L/2`` and
``-g e_x`` on ``L/2 <= y < L``. The steady Newtonian profile is

.. math::
    v_x(y) = \\frac{\\rho g}{2\\eta}\\,\\phi(y),\\qquad
    \\phi(y) = \\begin{cases} y(L/2 - y) & y < L/2 \\\\
                              -(y - L/2)(L - y) & y \\ge L/2 \\end{cases}

(plus a uniform drift set by the initial momentum), with
``v_max = rho g L^2 / (32 eta)``. The viscosity fit lives in
``vrheo.measure.rheology.reverse_poiseuille_viscosity``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..errors import ConfigError


@njit(parallel=True, cache=True)
def add_reverse_poiseuille_force(pos, mass, frozen, L_y, y0, g, force):
    """``force_x += +m g`` for ``(y - y0) mod L_y < L_y/2``, else ``-m g``.

    Frozen particles get no body force. ``g`` [length/time^2].
    """
    half = 0.5 * L_y
    for i in prange(pos.shape[0]):
        if frozen[i] != 0:
            continue
        y = pos[i, 1] - y0
        y -= L_y * math.floor(y / L_y)
        if y < half:
            force[i, 0] += mass[i] * g
        else:
            force[i, 0] -= mass[i] * g


class ReversePoiseuilleForce:
    """Force operation of the reverse Poiseuille flow (``sim.add(...)``).

    Args:
        g: body acceleration [length/time^2] (``+g`` on the lower half).
        y0: origin of the halves (default 0: halves ``[0, L/2)``, ``[L/2, L)``).
    """

    def __init__(self, g: float, y0: float = 0.0) -> None:
        if not math.isfinite(g):
            raise ConfigError("g", g, "a finite body acceleration")
        self.g = float(g)
        self.y0 = float(y0)

    def add_forces(self, sim) -> None:
        """Add ``+-m g`` along x to every mobile particle."""
        st = sim.state
        add_reverse_poiseuille_force(
            st.pos, st.mass, st.frozen, float(sim.L[1]), self.y0, self.g, st.force
        )


def reverse_poiseuille_shape(y: np.ndarray, L_y: float) -> np.ndarray:
    """Unit profile ``phi(y)`` (see module doc); ``y`` taken modulo ``L_y``."""
    y = np.mod(np.asarray(y, dtype=np.float64), L_y)
    half = 0.5 * L_y
    return np.where(y < half, y * (half - y), -(y - half) * (L_y - y))


def reverse_poiseuille_profile(
    y: np.ndarray, L_y: float, g: float, rho: float, eta: float
) -> np.ndarray:
    """Steady Newtonian ``v_x(y) = rho g phi(y) / (2 eta)`` (zero mean drift)."""
    return rho * g / (2.0 * eta) * reverse_poiseuille_shape(y, L_y)


def reverse_poiseuille_shape_bin_average(y_edges: np.ndarray, L_y: float) -> np.ndarray:
    """Average of ``phi`` over each bin ``[y_k, y_{k+1})`` (exact).

    Each bin is split at ``L_y/2`` and Simpson's rule (exact for the
    parabola pieces) applied to each piece.
    """
    e = np.asarray(y_edges, dtype=np.float64)
    half = 0.5 * L_y
    out = np.empty(e.shape[0] - 1)
    for k in range(out.shape[0]):
        a, b = e[k], e[k + 1]
        pieces = [(a, b)] if (b <= half or a >= half) else [(a, half), (half, b)]
        total = 0.0
        for p, q in pieces:
            mid = 0.5 * (p + q)
            # evaluate each piece on its own branch (avoid the kink at L/2)
            upper = mid >= half
            f = _branch(np.array([p, mid, q]), half, L_y, upper)
            total += (q - p) * (f[0] + 4.0 * f[1] + f[2]) / 6.0
        out[k] = total / (b - a)
    return out


def _branch(y: np.ndarray, half: float, L_y: float, upper: bool) -> np.ndarray:
    return -(y - half) * (L_y - y) if upper else y * (half - y)
