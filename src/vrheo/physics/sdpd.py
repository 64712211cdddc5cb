"""SDPD density and pair forces: the one place for each pair-force formula.

docs/theory.md sections 2 and 4. For a pair at ``r_ij = r_i - r_j`` (minimum
image), ``e_ij = r_ij/r``, ``v_ij = v_i - v_j``, with ``F_ij = -W'(r)/r``
(Lucy) and ``P_i = p_i / d_i^2``:

.. math::
    f^C_{ij} = (P_i + P_j) F_{ij} r_{ij}

    f^D_{ij} = -\\frac{F_{ij}}{d_i d_j}[a\\,v_{ij} + b\\,(e_{ij}\\cdot v_{ij}) e_{ij}]

    f^R_{ij} = \\sqrt{\\frac{2k_BT F_{ij}}{d_i d_j}}
        [\\sqrt{a+b}\\,P_\\parallel + \\sqrt a\\,P_\\perp]\\frac{\\xi_{ij}}{\\sqrt{\\Delta t}}

The recommended fluid (docs/theory.md section 4.5) is ``a = 0``, ``b = 2(D+2) eta``:
central forces, angular momentum conserved, one random number per pair.
Any ``(a, b)`` with ``a >= 0`` is one parameter change away: the ``a`` term
(non-central) draws ``D`` numbers per pair.

The pair itself (minimum image, Lees-Edwards velocity jump, pair noise, the
three parts) is ``physics.sdpd_pair``: the force driver here and the stress
drivers in ``vrheo.measure`` call the same inline functions with the same
``PairParams``, so the integrator and the stress can never disagree.
"""

from __future__ import annotations

import math

from numba import njit, prange

from ..geometry.segments import (
    deposit_segment,
    region_fraction,
    row_deep_in_region,
    row_far_from_region,
    segment_misses_region,
)
from ..neighbors.verlet import minimum_image
from ..smoothing.lucy import lucy_w_clipped
from .eos import tait_pressure
from .sdpd_pair import pair_force_parts, pair_row, pair_separation, sdpd_pair


@njit(parallel=True, cache=True)
def _add_chunks(scatter, out):
    """``out[q] += sum_b scatter[b, q]``, the chunks in order (``scatter``
    (chunks, M), ``out`` (M,)): the private buffers of a pair pass."""
    for q in prange(out.shape[0]):
        s = 0.0
        for b in range(scatter.shape[0]):
            s += scatter[b, q]
        out[q] += s


@njit(parallel=True, cache=True)
def compute_density(
    pos, mass, start, idx, colour_start, colour_blocks, block_start,
    block_particles, scatter_d, L, dim, le_offset, h2, inv_h, w0, inv_rho0, B,
    pb, rho_min, rho_max, d, p, P, inv_d, inv_sqrt_d,
):  # fmt: skip
    """Number density by summation (self term included), Tait pressure.

    ``d_i = sum_j W(r_ij)`` over the half list ``start, idx``: each pair adds
    its kernel value to both ends, the coloured blocks ``colour_start,
    colour_blocks, block_start, block_particles`` (``neighbors.blocks``) one
    colour at a time, so the sums do not depend on the thread count; in a
    box without stripes into the private buffers ``scatter_d`` (chunks, N),
    summed in chunk order.

    Writes ``d`` [1/length^D], ``p`` [stress], ``P = p/d^2``, ``1/d`` and
    ``1/sqrt(d)`` (used by the force driver). Returns the
    number of particles whose mass density is not finite or outside
    ``[rho_min, rho_max]`` (an instability guard; integer, so deterministic).
    """
    n = pos.shape[0]
    private = scatter_d.shape[0] > 0
    d[:] = w0
    scatter_d[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_d[b] if private else d
            for s_ in range(block_start[b], block_start[b + 1]):
                i = block_particles[s_]
                xi = pos[i, 0]
                yi = pos[i, 1]
                zi = pos[i, 2]
                s = 0.0
                for k in range(start[i], start[i + 1]):
                    j = idx[k]
                    dx, dy, dz, cr = minimum_image(
                        xi, yi, zi, pos[j, 0], pos[j, 1], pos[j, 2], L, dim, le_offset
                    )
                    # branch-free: lucy_w_clipped is 0 beyond the support,
                    # which avoids a mispredicted branch on every listed pair
                    w = lucy_w_clipped(
                        math.sqrt(dx * dx + dy * dy + dz * dz), inv_h, w0
                    )
                    s += w
                    acc[j] += w
                acc[i] += s
    if private:
        _add_chunks(scatter_d, d)
    bad = 0
    for i in prange(n):
        s = d[i]
        inv_d[i] = 1.0 / s
        inv_sqrt_d[i] = 1.0 / math.sqrt(s)
        rho = mass[i] * s
        pi = tait_pressure(rho, inv_rho0, B, pb)
        p[i] = pi
        P[i] = pi / (s * s)
        if not (rho >= rho_min and rho <= rho_max):
            bad += 1
    return bad


@njit(inline="always", cache=True)
def _force_row(
    i, dim, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, idx, L,
    le_offset, le_dv, pp, force, want_virial, virial, lo, hi, width, nb, bins,
):  # fmt: skip
    """Row ``i`` of ``compute_sdpd_forces``: the pairs listed with ``i``, each
    added to ``i`` and subtracted from ``j`` (f_ji = -f_ij); ``dim`` a literal
    2 or 3 (so each dimension compiles to its own loop).

    The virial layouts (``want_virial``): by part (modes 1 and 3)
    ``virial[i, 9 p + 3 al + be] += f^p_ij[al] r_ij[be]`` with p = 0, 1, 2
    the conservative, dissipative and random parts (in mode 3 the rows far
    from the region are left untouched and every term carries its segment
    fraction: the numbers of ``measure.ik_kernels.one_bin_pair_virial_rows``);
    the total (mode 2) ``virial[i, 3 al + be] += f_ij[al] r_ij[be]``; by bin
    (mode 4) ``bins[bin, p, al, be]`` of this row's block (the numbers of
    ``measure.ik_kernels.bin_ik_stress``). The rows of modes 1 and 2 sum to
    the whole-box ``sum_{i<j} f_ij (x) r_ij`` that ``measure.stress``
    computes in a separate pass."""
    use_perp = pp.a > 0.0
    h2 = pp.h2
    # by part: the whole box (1), or the region [lo, hi) (3) for the rows
    # whose pairs can reach it, each pair weighted by its segment fraction
    # (rows deep inside it: every fraction is 1, none is computed), or the
    # bins of a grid over [lo, hi) (4), deposited into this block's ``bins``
    near = (want_virial == 3 or want_virial == 4) and not row_far_from_region(
        pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, L, dim, le_offset, math.sqrt(h2)
    )
    clip = near and not row_deep_in_region(
        pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, dim, math.sqrt(h2)
    )
    by_part = want_virial == 1 or (want_virial == 3 and near)
    binned = want_virial == 4 and near
    fx = 0.0
    fy = 0.0
    fz = 0.0
    c0 = c1 = c2 = c3 = c4 = c5 = 0.0
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0
    e0 = e1 = e2 = e3 = e4 = e5 = 0.0
    # total virial f_ij (x) r_ij of row i (want_virial 2), row-major 3 x 3
    t0 = t1 = t2 = t3 = t4 = t5 = t6 = t7 = t8 = 0.0
    i_frozen = frozen[i] != 0
    row = pair_row(i, pos, vel, d, P, inv_d, inv_sqrt_d, tag)
    for k in range(start[i], start[i + 1]):
        j = idx[k]
        if i_frozen and frozen[j] != 0:
            continue  # wall-wall pair: no force is needed on either end
        dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
        if r2 >= h2:
            continue
        f = sdpd_pair(
            row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag,
            dim, le_dv, pp,
        )  # fmt: skip
        s = f.s_C + f.s_D + f.s_R
        gx = s * dx
        gy = s * dy
        gz = s * dz
        if use_perp:
            gx += f.nDx + f.nRx
            gy += f.nDy + f.nRy
            gz += f.nDz + f.nRz
        fx += gx
        fy += gy
        fz += gz
        force[j, 0] -= gx
        force[j, 1] -= gy
        force[j, 2] -= gz
        if want_virial == 2:
            # total only (Green-Kubo): the pair force already in registers
            t0 += gx * dx
            t1 += gx * dy
            t3 += gy * dx
            t4 += gy * dy
            if dim == 3:
                t2 += gx * dz
                t5 += gy * dz
                t6 += gz * dx
                t7 += gz * dy
                t8 += gz * dz
        elif binned:
            # the grid's bins: the separate pass's deposition (segment
            # fractions per bin, periodic and Lees-Edwards images)
            if not segment_misses_region(
                row.x, row.y, row.z, dx, dy, dz, L, dim, lo, hi
            ):
                F = pair_force_parts(f, dx, dy, dz, pp.a)
                deposit_segment(
                    row.x, row.y, row.z, dx, dy, dz, L, dim, le_offset, lo,
                    width, nb, False, F, 0, 3, bins,
                )  # fmt: skip
        elif by_part:
            # fused virial (no second pass over the pairs); the pair is
            # visited once, its w f_ij (x) r_ij goes to row i (w = 1 for the
            # whole box: exact, the sums are those of weight 1)
            w = 1.0
            if clip:
                w = region_fraction(
                    row.x, row.y, row.z, dx, dy, dz, L, dim, le_offset, lo, hi
                )
            if use_perp:
                rv = (dx, dy, dz)
                qD = (w * f.nDx, w * f.nDy, w * f.nDz)
                qR = (w * f.nRx, w * f.nRy, w * f.nRz)
                for al in range(dim):
                    for be in range(dim):
                        virial[i, 9 + 3 * al + be] += qD[al] * rv[be]
                        virial[i, 18 + 3 * al + be] += qR[al] * rv[be]
            # the central parts s_p r (x) r are symmetric, summed in
            # registers as w_p (xx, xy, xz, yy, yz, zz)
            sC = w * f.s_C
            sD = w * f.s_D
            sR = w * f.s_R
            rxx = dx * dx
            rxy = dx * dy
            ryy = dy * dy
            c0 += sC * rxx
            c1 += sC * rxy
            c3 += sC * ryy
            d0 += sD * rxx
            d1 += sD * rxy
            d3 += sD * ryy
            e0 += sR * rxx
            e1 += sR * rxy
            e3 += sR * ryy
            if dim == 3:
                rxz = dx * dz
                ryz = dy * dz
                rzz = dz * dz
                c2 += sC * rxz
                c4 += sC * ryz
                c5 += sC * rzz
                d2 += sD * rxz
                d4 += sD * ryz
                d5 += sD * rzz
                e2 += sR * rxz
                e4 += sR * ryz
                e5 += sR * rzz
    force[i, 0] += fx
    force[i, 1] += fy
    force[i, 2] += fz
    if want_virial == 2:
        for k, w in enumerate((t0, t1, t2, t3, t4, t5, t6, t7, t8)):
            virial[i, k] += w
    elif by_part:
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


@njit(parallel=True, cache=True)
def compute_sdpd_forces(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, idx, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, want_virial, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """SDPD pair forces on every mobile particle (each pair once, both ends).

    Args:
        pos, vel: (N,3) positions and the velocities that enter f^D
            (the predictor of the modified velocity Verlet).
        d, P: number density and p/d^2 of each particle; inv_d, inv_sqrt_d:
            1/d and 1/sqrt(d) (written by ``compute_density``).
        tag: stable particle ids (keys of the pair random numbers).
        frozen: 1 for wall particles (their force is left at zero).
        start, idx: CSR half Verlet list (``j > i``).
        colour_start, colour_blocks, block_start, block_particles: the
            coloured blocks of the list (``neighbors.blocks``): one colour at
            a time, its blocks in parallel, so every force is summed in one
            fixed order on any number of threads; ``scatter_f`` (chunks,
            N, 3) the private buffers of a box without stripes, else empty.
        L, dim, le_offset, le_dv: box, dimension, Lees-Edwards x offset and
            velocity jump (gamma_dot L_y) across the y face, 0 if none.
        pp: ``sdpd_pair.PairParams`` of the step: h^2, 1/h, the Lucy factor
            of F, a, b (docs/theory.md section 4.2), the noise amplitudes
            sqrt(2 kT (a+b)/dt), sqrt(2 kT a/dt), step key, noise kind.
        force: (N,3) output [force].
        want_virial, virial, lo, hi, width, nb, bin_buf: the pair virial
            (docs/theory.md section 7; zeroed by the caller), each pair once in
            the row of its lower index, wall-wall pairs left out: 0 none; 1 by
            part, ``virial`` (N, 27); 2 the total only, (N, 9); 3 by part for
            the region ``[lo, hi)``, each pair weighted by its segment fraction;
            4 by part and bin of the grid of ``nb`` bins of edges ``width`` from
            ``lo`` into ``bin_buf`` (n_blocks, n_bins, 3, 3, 3), one slice per
            block, summed by the caller in block order (``_force_row``) [F L].
    """
    n = pos.shape[0]
    private = scatter_f.shape[0] > 0
    force[:] = 0.0
    scatter_f[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_f[b] if private else force
            bins = bin_buf[b] if want_virial == 4 else bin_buf[0]
            for s in range(block_start[b], block_start[b + 1]):
                i = block_particles[s]
                # the steps without a virial run a copy of the row with the
                # literal mode 0, so the compiler drops the virial code from
                # the hot loop (as ``dim`` selects its own loop)
                if dim == 2 and want_virial == 0:
                    _force_row(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen,
                        start, idx, L, le_offset, le_dv, pp, acc, 0,
                        virial, lo, hi, width, nb, bins,
                    )  # fmt: skip
                elif dim == 2:
                    _force_row(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen,
                        start, idx, L, le_offset, le_dv, pp, acc, want_virial,
                        virial, lo, hi, width, nb, bins,
                    )  # fmt: skip
                elif want_virial == 0:
                    _force_row(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen,
                        start, idx, L, le_offset, le_dv, pp, acc, 0,
                        virial, lo, hi, width, nb, bins,
                    )  # fmt: skip
                else:
                    _force_row(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen,
                        start, idx, L, le_offset, le_dv, pp, acc, want_virial,
                        virial, lo, hi, width, nb, bins,
                    )  # fmt: skip
    if private:
        _add_chunks(scatter_f.reshape(scatter_f.shape[0], 3 * n), force.reshape(3 * n))
    for i in prange(n):
        if frozen[i] != 0:
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
