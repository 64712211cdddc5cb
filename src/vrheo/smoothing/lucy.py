"""Lucy (1977) smoothing kernel, docs/theory.md section 1.

.. math::
    W(r,h) = \\frac{w_D}{h^D}(1+3q)(1-q)^3,\\quad q=r/h<1,\\qquad
    w_2 = 5/\\pi,\\ w_3 = 105/(16\\pi)

    F(r) \\equiv -W'(r)/r = \\frac{12 w_D}{h^{D+2}}(1-q)^2 \\ge 0,
    \\qquad \\nabla_i W(r_{ij}) = -F_{ij}\\,\\mathbf r_{ij}.

Units: ``h`` [length], ``W`` [1/length^D], ``F`` [1/length^(D+2)].
The compiled scalar functions take precomputed prefactors so that the hot
loops do no powers of ``h``.
"""

from __future__ import annotations

import math

from numba import njit

LUCY_WD = {2: 5.0 / math.pi, 3: 105.0 / (16.0 * math.pi)}


def lucy_prefactors(h: float, dim: int) -> tuple[float, float]:
    """Return ``(w0, f0)`` with ``w0 = w_D/h^D`` and ``f0 = 12 w_D/h^(D+2)``."""
    if dim not in LUCY_WD:
        raise ValueError(f"dim = {dim!r} is not allowed: 2 or 3")
    if not h > 0:
        raise ValueError(f"h = {h!r} is not allowed: must be > 0")
    wd = LUCY_WD[dim]
    return wd / h**dim, 12.0 * wd / h ** (dim + 2)


@njit(inline="always", cache=True)
def lucy_w(r, inv_h, w0):
    """Lucy kernel W(r) for r < h (caller checks the support); [1/length^D]."""
    q = r * inv_h
    om = 1.0 - q
    return w0 * (1.0 + 3.0 * q) * om * om * om


@njit(inline="always", cache=True)
def lucy_w_clipped(r, inv_h, w0):
    """Lucy W(r) that is 0 for r >= h (branch-free support test)."""
    q = min(r * inv_h, 1.0)
    om = 1.0 - q
    return w0 * (1.0 + 3.0 * q) * om * om * om


@njit(inline="always", cache=True)
def lucy_f(r, inv_h, f0):
    """F(r) = -W'(r)/r for r < h; [1/length^(D+2)]."""
    om = 1.0 - r * inv_h
    return f0 * om * om


@njit(cache=True)
def lucy_w_scalar(r, h, dim):
    """W(r, h) with the support test, for tests and analysis (not hot loops)."""
    if r >= h:
        return 0.0
    wd = 5.0 / math.pi if dim == 2 else 105.0 / (16.0 * math.pi)
    return lucy_w(r, 1.0 / h, wd / h**dim)


@njit(cache=True)
def lucy_f_scalar(r, h, dim):
    """F(r, h) with the support test, for tests and analysis (not hot loops)."""
    if r >= h:
        return 0.0
    wd = 5.0 / math.pi if dim == 2 else 105.0 / (16.0 * math.pi)
    return lucy_f(r, 1.0 / h, 12.0 * wd / h ** (dim + 2))
