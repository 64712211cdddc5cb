"""Tait (Cole) equation of state, docs/theory.md section 3.

.. math::  p(\\rho) = \\frac{c^2\\rho_0}{7}\\Big[\\Big(\\frac{\\rho}{\\rho_0}\\Big)^7-1\\Big]+p_b

``c`` [length/time] is the artificial sound speed (``c^2 = dp/drho`` at
``rho0``), ``pb`` [stress] the background pressure.
"""

from __future__ import annotations

from numba import njit


@njit(inline="always", cache=True)
def tait_pressure(rho, inv_rho0, B, pb):
    """p = B[(rho/rho0)^7 - 1] + pb with B = c^2 rho0 / 7; [stress]."""
    x = rho * inv_rho0
    x2 = x * x
    x3 = x2 * x
    return B * (x3 * x3 * x - 1.0) + pb


def tait_B(c: float, rho0: float) -> float:
    """Tait stiffness B = c^2 rho0 / 7."""
    return c * c * rho0 / 7.0
