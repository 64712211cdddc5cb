"""The SDPD pair: one compiled body for every pass over the pairs.

docs/theory.md sections 2 and 4. For a pair at ``r_ij = r_i - r_j`` (minimum
image), ``e_ij = r_ij/r``, ``v_ij = v_i - v_j`` (with the Lees-Edwards
velocity jump across the y face), ``F_ij = -W'(r)/r`` (Lucy) and
``P_i = p_i / d_i^2``, the force on ``i`` due to ``j`` is

.. math::
    f^C_{ij} = (P_i + P_j) F_{ij} r_{ij}

    f^D_{ij} = -\\frac{F_{ij}}{d_i d_j}[a\\,v_{ij} + b\\,(e_{ij}\\cdot v_{ij}) e_{ij}]

    f^R_{ij} = \\sqrt{\\frac{2k_BT F_{ij}}{d_i d_j}}
        [\\sqrt{a+b}\\,P_\\parallel + \\sqrt a\\,P_\\perp]\\frac{\\xi_{ij}}{\\sqrt{\\Delta t}}

Units: force; ``r_ij`` [length], ``d`` [1/length^D], ``P`` [stress length^(2D)].

Every pass over the pairs (the integrator's force pass
``physics.sdpd.compute_sdpd_forces``, whose virial modes are the kernels of
``physics.sdpd_virial``, and the stress
passes of ``vrheo.measure``) evaluates a pair with the same three inline
steps, so the dynamics and the stress can never disagree:

* ``pair_row(i, ...)``: the values of row ``i`` (read once per row);
* ``pair_separation(row, j, ...)``: the minimum image ``r_ij`` and ``r^2``
  (the caller tests ``r^2 < h^2``, and the stress passes their segment
  geometry, before paying for the force);
* ``sdpd_pair(row, j, ...)``: the Lees-Edwards velocity difference, the pair
  random numbers of the step and the force parts, returned as ``PairForce``
  (central scalars ``f^p = s_p r_ij`` plus the non-central ``a``-term
  vectors); ``pair_force_parts`` turns it into the three force vectors.

The parameters of the step travel as one ``PairParams`` record
(``Simulation.pair_params()``). A zero noise amplitude (``sig_par`` or
``sig_perp``) skips the pair hashes: the random part is then exactly zero
(the stress passes use it to leave the random virial out).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..neighbors.verlet import minimum_image
from ..rng import hash_pair, noise_from_hash
from ..smoothing.lucy import lucy_f


class PairParams(NamedTuple):
    """Scalars of the SDPD pair force for one step (``Simulation.pair_params``).

    A Numba-compatible record: kernels read the fields by name (free).
    """

    h2: float
    """h^2, the squared kernel support [length^2]."""
    inv_h: float
    """1/h [1/length]."""
    f0: float
    """12 w_D / h^(D+2), the Lucy prefactor of F [1/length^(D+2)]."""
    sqrt_f0: float
    """sqrt(f0)."""
    a: float
    """Dissipative coefficient of the non-central term (docs/theory.md section 4.2)."""
    b: float
    """Dissipative coefficient of the central term (docs/theory.md section 4.2)."""
    c_par: float
    """a + b, the friction along e_ij."""
    sig_par: float
    """sqrt(2 kT (a+b)/dt), the noise amplitude along e_ij (0: no noise)."""
    sig_perp: float
    """sqrt(2 kT a/dt), the noise amplitude across e_ij (0: no noise)."""
    key: np.uint64
    """Step key of the SDPD random stream (``rng.step_key``)."""
    noise_kind: int
    """``rng.NOISE_GAUSSIAN`` or ``rng.NOISE_UNIFORM``."""

    def without_noise(self) -> PairParams:
        """The same step with the random force exactly zero (no pair hashes)."""
        return self._replace(sig_par=0.0, sig_perp=0.0)


class PairRow(NamedTuple):
    """Values of row ``i`` that every pair of the row reads (``pair_row``)."""

    x: float
    y: float
    z: float
    vx: float
    vy: float
    vz: float
    d: float
    P: float
    inv_d: float
    inv_sqrt_d: float
    tag: int


class PairForce(NamedTuple):
    """Pair force on ``i`` due to ``j`` by part (``sdpd_pair``) [force].

    ``f^p_ij = s_p r_ij`` for the central parts; the non-central ``a`` term
    adds ``(nDx, nDy, nDz)`` to the dissipative and ``(nRx, nRy, nRz)`` to the
    random part (all zero when ``a = 0``).
    """

    s_C: float
    s_D: float
    s_R: float
    nDx: float
    nDy: float
    nDz: float
    nRx: float
    nRy: float
    nRz: float


@njit(inline="always", cache=True)
def sdpd_pair_scalars(
    r, inv_r, rdotv, P_sum, inv_dd, inv_sqrt_dd, inv_h, f0, sqrt_f0, c_par, sig_par, xi
):
    """Central pair-force scalars ``f_ij = (s_C + s_D + s_R) r_ij`` (hot-loop form).

    With ``om = 1 - r/h``, ``F = f0 om^2`` (Lucy), ``g = F/(d_i d_j)``:
    ``s_C = (P_i + P_j) F``, ``s_D = -(a+b) g (r_ij.v_ij)/r^2`` and
    ``s_R = sqrt(2 kT (a+b)/dt) sqrt(g) xi / r`` with ``sqrt(g)`` evaluated as
    ``sqrt(f0) om / sqrt(d_i d_j)``: no division or square root per pair
    beyond ``1/r``, from per-particle ``1/d`` and ``1/sqrt(d)``.

    Args:
        r, inv_r: pair distance (< h) and its inverse. rdotv: r_ij . v_ij.
        P_sum: P_i + P_j with P = p/d^2.
        inv_dd: (1/d_i)(1/d_j). inv_sqrt_dd: (1/sqrt d_i)(1/sqrt d_j).
        inv_h, f0, sqrt_f0: 1/h, 12 w_D/h^(D+2) and its square root.
        c_par: a + b, the friction along e_ij.
        sig_par: sqrt(2 kT (a+b)/dt), the noise amplitude along e_ij.
        xi: unit-variance random number of the pair (same for i and j).

    Returns:
        (s_C, s_D, s_R): conservative, dissipative and random parts.
    """
    om = 1.0 - r * inv_h
    F = f0 * om * om
    s_C = P_sum * F
    s_D = -c_par * (F * inv_dd) * rdotv * (inv_r * inv_r)
    s_R = sig_par * (sqrt_f0 * om * inv_sqrt_dd) * xi * inv_r
    return s_C, s_D, s_R


@njit(inline="always", cache=True)
def sdpd_pair_perp(
    r, ex, ey, ez, dvx, dvy, dvz, d_i, d_j, inv_h, f0, a, sig_perp, x1, x2, x3
):
    """Non-central ``a`` term: ``-a g P_perp v_ij + sig_perp sqrt(g) P_perp xi``.

    ``(x1, x2, x3)`` is the pair's random vector, already multiplied by the
    antisymmetry sign. Returns the dissipative and random force vectors
    ``(fDx, fDy, fDz, fRx, fRy, fRz)``.
    """
    F = lucy_f(r, inv_h, f0)
    g = F / (d_i * d_j)
    ev = ex * dvx + ey * dvy + ez * dvz
    ex_ = ex * x1 + ey * x2 + ez * x3
    cD = -a * g
    cR = sig_perp * math.sqrt(g)
    return (
        cD * (dvx - ev * ex),
        cD * (dvy - ev * ey),
        cD * (dvz - ev * ez),
        cR * (x1 - ex_ * ex),
        cR * (x2 - ex_ * ey),
        cR * (x3 - ex_ * ez),
    )


@njit(inline="always", cache=True)
def pair_random_vector(key, ti, tj, kind, dim):
    """Random vector for the a-term, antisymmetric under i <-> j."""
    s = 1.0 if ti < tj else -1.0
    x1 = s * noise_from_hash(hash_pair(key, ti, tj, 1), kind)
    x2 = s * noise_from_hash(hash_pair(key, ti, tj, 2), kind)
    x3 = 0.0
    if dim == 3:
        x3 = s * noise_from_hash(hash_pair(key, ti, tj, 3), kind)
    return x1, x2, x3


@njit(inline="always", cache=True)
def pair_row(i, pos, vel, d, P, inv_d, inv_sqrt_d, tag):
    """``PairRow`` of particle ``i``: position, velocity (the one entering
    f^D), d, P = p/d^2, 1/d, 1/sqrt(d) (``compute_density``) and tag."""
    return PairRow(
        pos[i, 0],
        pos[i, 1],
        pos[i, 2],
        vel[i, 0],
        vel[i, 1],
        vel[i, 2],
        d[i],
        P[i],
        inv_d[i],
        inv_sqrt_d[i],
        tag[i],
    )


@njit(inline="always", cache=True)
def pair_separation(row, j, pos, L, dim, le_offset):
    """Minimum image ``r_ij = r_i - r_j`` of row ``row`` and particle ``j``.

    Returns ``(dx, dy, dz, cr, r2)``: ``r_ij`` [length], the Lees-Edwards
    crossing ``cr`` (-1, 0, +1; ``neighbors.verlet.minimum_image``) and
    ``r2 = |r_ij|^2`` [length^2].
    """
    dx, dy, dz, cr = minimum_image(
        row.x, row.y, row.z, pos[j, 0], pos[j, 1], pos[j, 2], L, dim, le_offset
    )
    return dx, dy, dz, cr, dx * dx + dy * dy + dz * dz


@njit(inline="always", cache=True)
def sdpd_pair(
    row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag, dim, le_dv, pp
):
    """SDPD pair force on row ``row`` due to ``j``, split by part (``PairForce``).

    Args:
        row: ``pair_row`` of ``i``. j: the other particle.
        dx, dy, dz, cr, r2: ``pair_separation(row, j, ...)``, ``r2 < h^2``.
        vel: (N,3) the velocities entering f^D (``state.vel_pred`` in a step).
        d, P, inv_d, inv_sqrt_d: number density, p/d^2, 1/d, 1/sqrt(d).
        tag: stable particle ids (keys of the pair random numbers).
        dim: 2 or 3. le_dv: Lees-Edwards velocity jump (gamma_dot L_y) across
            the y face, 0 if none: ``v_ij = v_i - v_j - cr le_dv e_x``.
        pp: ``PairParams`` of the step.
    """
    r = math.sqrt(r2)
    inv_r = 1.0 / r
    dvx = row.vx - vel[j, 0] - cr * le_dv
    dvy = row.vy - vel[j, 1]
    dvz = row.vz - vel[j, 2]
    tj = tag[j]
    xi = 0.0
    if pp.sig_par:
        xi = noise_from_hash(hash_pair(pp.key, row.tag, tj, 0), pp.noise_kind)
    s_C, s_D, s_R = sdpd_pair_scalars(
        r,
        inv_r,
        dx * dvx + dy * dvy + dz * dvz,
        row.P + P[j],
        row.inv_d * inv_d[j],
        row.inv_sqrt_d * inv_sqrt_d[j],
        pp.inv_h,
        pp.f0,
        pp.sqrt_f0,
        pp.c_par,
        pp.sig_par,
        xi,
    )
    nDx = nDy = nDz = nRx = nRy = nRz = 0.0
    if pp.a > 0.0:
        x1, x2, x3 = 0.0, 0.0, 0.0
        if pp.sig_perp:
            x1, x2, x3 = pair_random_vector(pp.key, row.tag, tj, pp.noise_kind, dim)
        nDx, nDy, nDz, nRx, nRy, nRz = sdpd_pair_perp(
            r,
            dx * inv_r,
            dy * inv_r,
            dz * inv_r,
            dvx,
            dvy,
            dvz,
            row.d,
            d[j],
            pp.inv_h,
            pp.f0,
            pp.a,
            pp.sig_perp,
            x1,
            x2,
            x3,
        )
    return PairForce(s_C, s_D, s_R, nDx, nDy, nDz, nRx, nRy, nRz)


@njit(inline="always", cache=True)
def pair_force_parts(f, dx, dy, dz, a):
    """The three force vectors of a ``PairForce`` ``f`` at ``r_ij = (dx, dy, dz)``.

    ``a``: ``PairParams.a`` (the non-central vectors are added when a > 0).

    Returns:
        ``(fCx, fCy, fCz, fDx, fDy, fDz, fRx, fRy, fRz)`` [force].
    """
    fDx = f.s_D * dx
    fDy = f.s_D * dy
    fDz = f.s_D * dz
    fRx = f.s_R * dx
    fRy = f.s_R * dy
    fRz = f.s_R * dz
    if a > 0.0:
        fDx += f.nDx
        fDy += f.nDy
        fDz += f.nDz
        fRx += f.nRx
        fRy += f.nRy
        fRz += f.nRz
    return (f.s_C * dx, f.s_C * dy, f.s_C * dz, fDx, fDy, fDz, fRx, fRy, fRz)


@njit(inline="always", cache=True)
def pair_force_total(f, dx, dy, dz, use_perp):
    """The pair force ``f_ij = f^C + f^D + f^R`` of a ``PairForce`` ``f`` at
    ``r_ij = (dx, dy, dz)``; ``use_perp``: ``PairParams.a > 0`` (the
    non-central vectors are added). Returns ``(fx, fy, fz)`` [force]."""
    s = f.s_C + f.s_D + f.s_R
    gx = s * dx
    gy = s * dy
    gz = s * dz
    if use_perp:
        gx += f.nDx + f.nRx
        gy += f.nDy + f.nRy
        gz += f.nDz + f.nRz
    return gx, gy, gz
