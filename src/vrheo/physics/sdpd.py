"""SDPD density and pair forces: the one place for each pair-force formula.

physics.md sections 2 and 4. For a pair at ``r_ij = r_i - r_j`` (minimum
image), ``e_ij = r_ij/r``, ``v_ij = v_i - v_j``, with ``F_ij = -W'(r)/r``
(Lucy) and ``P_i = p_i / d_i^2``:

.. math::
    f^C_{ij} = (P_i + P_j) F_{ij} r_{ij}

    f^D_{ij} = -\\frac{F_{ij}}{d_i d_j}[a\\,v_{ij} + b\\,(e_{ij}\\cdot v_{ij}) e_{ij}]

    f^R_{ij} = \\sqrt{\\frac{2k_BT F_{ij}}{d_i d_j}}
        [\\sqrt{a+b}\\,P_\\parallel + \\sqrt a\\,P_\\perp]\\frac{\\xi_{ij}}{\\sqrt{\\Delta t}}

The recommended fluid (physics.md 4.5) is ``a = 0``, ``b = 2(D+2) eta``:
central forces, angular momentum conserved, one random number per pair.
Any ``(a, b)`` with ``a >= 0`` is one parameter change away: the ``a`` term
(non-central) draws ``D`` numbers per pair.

``sdpd_pair_central`` and ``sdpd_pair_perp`` are used by the force driver
here and by the stress drivers in ``vrheo.measure``, so the integrator and the
stress can never disagree.
"""

from __future__ import annotations

import math

from numba import njit, prange

from ..neighbors.verlet import minimum_image
from ..rng import hash_pair, noise_from_hash
from ..smoothing.lucy import lucy_f, lucy_w_clipped
from .eos import tait_pressure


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
def sdpd_pair_central(r, rdotv, P_i, P_j, d_i, d_j, inv_h, f0, c_par, sig_par, xi):
    """``sdpd_pair_scalars`` from the pair's densities (analysis/stress form).

    Bitwise identical to the force driver, which precomputes ``1/d`` and
    ``1/sqrt(d)`` per particle with the same operations.

    Args:
        r: pair distance (< h). rdotv: r_ij . v_ij.
        P_i, P_j: p/d^2 of each particle. d_i, d_j: number densities.
        inv_h, f0: 1/h and 12 w_D / h^(D+2) (Lucy prefactor of F).
        c_par: a + b. sig_par: sqrt(2 kT (a+b)/dt). xi: the pair's noise.

    Returns:
        (s_C, s_D, s_R): conservative, dissipative and random parts.
    """
    inv_dd = (1.0 / d_i) * (1.0 / d_j)
    inv_sqrt_dd = (1.0 / math.sqrt(d_i)) * (1.0 / math.sqrt(d_j))
    return sdpd_pair_scalars(
        r,
        1.0 / r,
        rdotv,
        P_i + P_j,
        inv_dd,
        inv_sqrt_dd,
        inv_h,
        f0,
        math.sqrt(f0),
        c_par,
        sig_par,
        xi,
    )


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


@njit(parallel=True, cache=True)
def compute_density(
    pos,
    mass,
    start,
    idx,
    L,
    dim,
    le_offset,
    h2,
    inv_h,
    w0,
    inv_rho0,
    B,
    pb,
    rho_min,
    rho_max,
    d,
    p,
    P,
    inv_d,
    inv_sqrt_d,
):
    """Number density by summation (self term included), Tait pressure.

    Writes ``d`` [1/length^D], ``p`` [stress], ``P = p/d^2``, ``1/d`` and
    ``1/sqrt(d)`` (used by the force driver). Returns the
    number of particles whose mass density is not finite or outside
    ``[rho_min, rho_max]`` (an instability guard; integer, so deterministic).
    """
    n = pos.shape[0]
    bad = 0
    for i in prange(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        s = w0
        for k in range(start[i], start[i + 1]):
            j = idx[k]
            dx, dy, dz, cr = minimum_image(
                xi, yi, zi, pos[j, 0], pos[j, 1], pos[j, 2], L, dim, le_offset
            )
            # branch-free: lucy_w_clipped is 0 beyond the support, which
            # avoids a mispredicted branch on every candidate pair
            s += lucy_w_clipped(math.sqrt(dx * dx + dy * dy + dz * dz), inv_h, w0)
        d[i] = s
        inv_d[i] = 1.0 / s
        inv_sqrt_d[i] = 1.0 / math.sqrt(s)
        rho = mass[i] * s
        pi = tait_pressure(rho, inv_rho0, B, pb)
        p[i] = pi
        P[i] = pi / (s * s)
        if not (rho >= rho_min and rho <= rho_max):
            bad += 1
    return bad


@njit(parallel=True, cache=True)
def compute_sdpd_forces(
    pos,
    vel,
    d,
    P,
    inv_d,
    inv_sqrt_d,
    tag,
    frozen,
    start,
    idx,
    L,
    dim,
    le_offset,
    le_dv,
    h2,
    inv_h,
    f0,
    a,
    b,
    sig_par,
    sig_perp,
    key,
    noise_kind,
    force,
    want_virial,
    virial,
):
    """SDPD pair forces on every mobile particle (gather over the full list).

    Args:
        pos, vel: (N,3) positions and the velocities that enter f^D
            (the predictor of the modified velocity Verlet).
        d, P: number density and p/d^2 of each particle; inv_d, inv_sqrt_d:
            1/d and 1/sqrt(d) (written by ``compute_density``).
        tag: stable particle ids (keys of the pair random numbers).
        frozen: 1 for wall particles (no force computed on them).
        start, idx: CSR Verlet list.
        L, dim, le_offset, le_dv: box, dimension, Lees-Edwards x offset and
            velocity jump (gamma_dot L_y) across the y face, 0 if none.
        h2, inv_h, f0: h^2, 1/h, Lucy prefactor of F.
        a, b: dissipative coefficients (physics.md 4.2).
        sig_par, sig_perp: sqrt(2 kT (a+b)/dt), sqrt(2 kT a/dt).
        key: step key of the SDPD random stream. noise_kind: rng.NOISE_*.
        force: (N,3) output [force].
        want_virial: also accumulate the pair virial of this force pass.
        virial: (N, 27) output when ``want_virial`` (zeroed by the caller),
            ``virial[i, 9 p + 3 al + be] += w f^p_ij[al] r_ij[be]`` with p = 0,
            1, 2 the conservative, dissipative and random parts and ``w`` =
            1/2 for a mobile ``j`` (the pair is visited from both ends) and 1
            for a frozen ``j`` (visited once): the rows sum to the whole-box
            ``sum_{i<j} f_ij (x) r_ij`` of physics.md 7 that
            ``measure.stress`` computes in a separate pass [force length].
    """
    n = pos.shape[0]
    c_par = a + b
    use_perp = a > 0.0
    sqrt_f0 = math.sqrt(f0)
    for i in prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        c0 = c1 = c2 = c3 = c4 = c5 = 0.0
        d0 = d1 = d2 = d3 = d4 = d5 = 0.0
        e0 = e1 = e2 = e3 = e4 = e5 = 0.0
        if frozen[i] == 0:
            xi = pos[i, 0]
            yi = pos[i, 1]
            zi = pos[i, 2]
            vxi = vel[i, 0]
            vyi = vel[i, 1]
            vzi = vel[i, 2]
            d_i = d[i]
            P_i = P[i]
            id_i = inv_d[i]
            isd_i = inv_sqrt_d[i]
            ti = tag[i]
            for k in range(start[i], start[i + 1]):
                j = idx[k]
                dx, dy, dz, cr = minimum_image(
                    xi, yi, zi, pos[j, 0], pos[j, 1], pos[j, 2], L, dim, le_offset
                )
                r2 = dx * dx + dy * dy + dz * dz
                if r2 >= h2:
                    continue
                r = math.sqrt(r2)
                inv_r = 1.0 / r
                dvx = vxi - vel[j, 0] - cr * le_dv
                dvy = vyi - vel[j, 1]
                dvz = vzi - vel[j, 2]
                tj = tag[j]
                xi_ij = noise_from_hash(hash_pair(key, ti, tj, 0), noise_kind)
                s_C, s_D, s_R = sdpd_pair_scalars(
                    r,
                    inv_r,
                    dx * dvx + dy * dvy + dz * dvz,
                    P_i + P[j],
                    id_i * inv_d[j],
                    isd_i * inv_sqrt_d[j],
                    inv_h,
                    f0,
                    sqrt_f0,
                    c_par,
                    sig_par,
                    xi_ij,
                )
                s = s_C + s_D + s_R
                fx += s * dx
                fy += s * dy
                fz += s * dz
                hw = 0.0
                if want_virial:
                    # fused whole-box virial (no second pass over the pairs):
                    # the central parts s_p r (x) r are symmetric, summed in
                    # registers as w_p (xx, xy, xz, yy, yz, zz)
                    hw = 0.5 if frozen[j] == 0 else 1.0
                    rxx = hw * dx * dx
                    rxy = hw * dx * dy
                    ryy = hw * dy * dy
                    c0 += s_C * rxx
                    c1 += s_C * rxy
                    c3 += s_C * ryy
                    d0 += s_D * rxx
                    d1 += s_D * rxy
                    d3 += s_D * ryy
                    e0 += s_R * rxx
                    e1 += s_R * rxy
                    e3 += s_R * ryy
                    if dim == 3:
                        rxz = hw * dx * dz
                        ryz = hw * dy * dz
                        rzz = hw * dz * dz
                        c2 += s_C * rxz
                        c4 += s_C * ryz
                        c5 += s_C * rzz
                        d2 += s_D * rxz
                        d4 += s_D * ryz
                        d5 += s_D * rzz
                        e2 += s_R * rxz
                        e4 += s_R * ryz
                        e5 += s_R * rzz
                if use_perp:
                    x1, x2, x3 = pair_random_vector(key, ti, tj, noise_kind, dim)
                    q = sdpd_pair_perp(
                        r,
                        dx * inv_r,
                        dy * inv_r,
                        dz * inv_r,
                        dvx,
                        dvy,
                        dvz,
                        d_i,
                        d[j],
                        inv_h,
                        f0,
                        a,
                        sig_perp,
                        x1,
                        x2,
                        x3,
                    )
                    fx += q[0] + q[3]
                    fy += q[1] + q[4]
                    fz += q[2] + q[5]
                    if want_virial:
                        rv = (dx, dy, dz)
                        for al in range(dim):
                            for be in range(dim):
                                rb = hw * rv[be]
                                virial[i, 9 + 3 * al + be] += q[al] * rb
                                virial[i, 18 + 3 * al + be] += q[3 + al] * rb
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        if want_virial:
            for p, w in enumerate(
                (
                    (c0, c1, c2, c3, c4, c5),
                    (d0, d1, d2, d3, d4, d5),
                    (e0, e1, e2, e3, e4, e5),
                )
            ):
                o = 9 * p
                virial[i, o + 0] += w[0]
                virial[i, o + 1] += w[1]
                virial[i, o + 2] += w[2]
                virial[i, o + 3] += w[1]
                virial[i, o + 4] += w[3]
                virial[i, o + 5] += w[4]
                virial[i, o + 6] += w[2]
                virial[i, o + 7] += w[4]
                virial[i, o + 8] += w[5]
