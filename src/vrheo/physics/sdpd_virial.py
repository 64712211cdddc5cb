"""The SDPD force pass with the pair virial summed in it (the stress's pairs).

docs/theory.md section 7. The sampled steps of a run ask the force pass of
their predictor for the pair virial ``sum_{i<j} f_ij (x) r_ij`` as well, so the
stress needs no second pass over the pairs. Each mode is its own kernel,
compiled the first time a run asks for it (``physics.sdpd.compute_sdpd_forces``
picks one); each evaluates the pair with the same inline functions as the
plain force pass (``physics.sdpd_pair``), so forces are bitwise those of
``physics.sdpd._forces_plain``.

Modes and layouts (each pair once, in the row of its lower index ``i``,
summed into the virial row of that row's block ``b`` of the list's fixed
blocks: each block is one thread's, so the sums are bitwise the same on any
number of threads, and the buffer is (n_blocks, ...) rather than one row a
particle; wall-wall pairs left out):

- 1, whole box, by part: ``virial[b, 9 p + 3 al + be] += f^p_ij[al] r_ij[be]``,
  p = 0, 1, 2 the conservative, dissipative and random parts, (n_blocks, 27);
- 2, whole box, the total and its random part (Green-Kubo):
  ``virial[b, 3 al + be] += f_ij[al] r_ij[be]`` and ``virial[b, 9 + 3 al +
  be] += f^R_ij[al] r_ij[be]``, (n_blocks, 18);
- 3, the region ``[lo, hi)`` by part, each term weighted by the fraction of the
  pair's segment inside it (the numbers of
  ``measure.ik_kernels.one_bin_pair_virial_rows``); rows that cannot reach
  the region add nothing;
- 4, a grid of ``nb`` bins of edges ``width`` from ``lo``, by part:
  ``bins[bin, p, al, be]`` of the row's block (``bin_buf`` (n_blocks,
  n_bins, 3, 3, 3), summed by the caller in block order; the numbers of
  ``measure.ik_kernels.bin_ik_stress``);
- 5, mode 4 and the whole box's total and random part as mode 2 into
  ``virial`` (n_blocks, 18) (a Green-Kubo step that is also a slab step of
  the stress recorder).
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
from ..neighbors.verlet import listed_neighbour
from .pair_buffers import finish_forces
from .sdpd_pair import (
    pair_force_parts,
    pair_force_total,
    pair_row,
    pair_separation,
    sdpd_pair,
)


@njit(inline="always", cache=True)
def _add_sym(vir, o, w):
    """``vir[o:o + 9]`` (row-major 3 x 3) += the symmetric sums ``w`` (xx,
    xy, xz, yy, yz, zz)."""
    vir[o + 0] += w[0]
    vir[o + 1] += w[1]
    vir[o + 2] += w[2]
    vir[o + 3] += w[1]
    vir[o + 4] += w[3]
    vir[o + 5] += w[4]
    vir[o + 6] += w[2]
    vir[o + 7] += w[4]
    vir[o + 8] += w[5]


@njit(inline="always", cache=True)
def _add_sym_parts(vir, c, d, e):
    """A by-part virial row ``vir`` (27,) += the symmetric central parts ``c,
    d, e`` (conservative, dissipative, random), each (xx, xy, xz, yy, yz, zz)."""
    _add_sym(vir, 0, c)
    _add_sym(vir, 9, d)
    _add_sym(vir, 18, e)


@njit(inline="always", cache=True)
def _add_random_perp(vir, f, dx, dy, dz, dim):
    """``vir[9:18]`` += the random perpendicular part ``n^R_ij (x) r_ij`` of
    the pair (the terms of ``a > 0``)."""
    rv = (dx, dy, dz)
    qR = (f.nRx, f.nRy, f.nRz)
    for al in range(dim):
        for be in range(dim):
            vir[9 + 3 * al + be] += qR[al] * rv[be]


@njit(inline="always", cache=True)
def _add_total(vir, t0, t1, t2, t3, t4, t5, t6, t7, t8):
    """A total-virial row ``vir`` (9,) += the row-major 3 x 3 sums ``t``."""
    vir[0] += t0
    vir[1] += t1
    vir[2] += t2
    vir[3] += t3
    vir[4] += t4
    vir[5] += t5
    vir[6] += t6
    vir[7] += t7
    vir[8] += t8


@njit(inline="always", cache=True)
def _row_by_part(
    i, dim, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, L,
    le_offset, le_dv, pp, force, region, vir, lo, hi,
):  # fmt: skip
    """Row ``i`` with its virial by part: the whole box, or (``region``, a
    literal) the region ``[lo, hi)`` for the rows whose pairs can reach it,
    each pair weighted by its segment fraction (rows deep inside: every
    fraction is 1, none is computed); ``dim`` a literal 2 or 3."""
    use_perp = pp.a > 0.0
    h2 = pp.h2
    near = not region or not row_far_from_region(
        pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, L, dim, le_offset, math.sqrt(h2)
    )
    clip = (
        region
        and near
        and not row_deep_in_region(
            pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, dim, math.sqrt(h2)
        )
    )
    fx = fy = fz = 0.0
    c0 = c1 = c2 = c3 = c4 = c5 = 0.0
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0
    e0 = e1 = e2 = e3 = e4 = e5 = 0.0
    i_frozen = frozen[i] != 0
    row = pair_row(i, pos, vel, d, P, inv_d, inv_sqrt_d, tag)
    f_far = nbrs[1][i]
    for k in range(start[i], start[i + 1]):
        j, f_far = listed_neighbour(i, k, nbrs[0], nbrs[2], f_far)
        if i_frozen and frozen[j] != 0:
            continue  # wall-wall pair: no force is needed on either end
        dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
        if r2 >= h2:
            continue
        f = sdpd_pair(
            row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag,
            dim, le_dv, pp,
        )  # fmt: skip
        gx, gy, gz = pair_force_total(f, dx, dy, dz, use_perp)
        fx += gx
        fy += gy
        fz += gz
        force[j, 0] -= gx
        force[j, 1] -= gy
        force[j, 2] -= gz
        if not near:
            continue
        # the pair is visited once, its w f_ij (x) r_ij goes to row i (w = 1
        # for the whole box: exact, the sums are those of weight 1)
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
                    vir[9 + 3 * al + be] += qD[al] * rv[be]
                    vir[18 + 3 * al + be] += qR[al] * rv[be]
        # the central parts s_p r (x) r are symmetric, summed in registers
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
    if near:
        _add_sym_parts(
            vir, (c0, c1, c2, c3, c4, c5), (d0, d1, d2, d3, d4, d5),
            (e0, e1, e2, e3, e4, e5),
        )  # fmt: skip


@njit(inline="always", cache=True)
def _row_total(
    i, dim, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, L,
    le_offset, le_dv, pp, force, vir,
):  # fmt: skip
    """Row ``i`` with the total virial f_ij (x) r_ij added to ``vir[:9]``
    (row-major 3 x 3, the pair force already in registers) and its random
    part f^R_ij (x) r_ij to ``vir[9:18]``; ``dim`` a literal 2 or 3."""
    use_perp = pp.a > 0.0
    h2 = pp.h2
    fx = fy = fz = 0.0
    t0 = t1 = t2 = t3 = t4 = t5 = t6 = t7 = t8 = 0.0
    e0 = e1 = e2 = e3 = e4 = e5 = 0.0
    i_frozen = frozen[i] != 0
    row = pair_row(i, pos, vel, d, P, inv_d, inv_sqrt_d, tag)
    f_far = nbrs[1][i]
    for k in range(start[i], start[i + 1]):
        j, f_far = listed_neighbour(i, k, nbrs[0], nbrs[2], f_far)
        if i_frozen and frozen[j] != 0:
            continue  # wall-wall pair: no force is needed on either end
        dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
        if r2 >= h2:
            continue
        f = sdpd_pair(
            row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag,
            dim, le_dv, pp,
        )  # fmt: skip
        gx, gy, gz = pair_force_total(f, dx, dy, dz, use_perp)
        fx += gx
        fy += gy
        fz += gz
        force[j, 0] -= gx
        force[j, 1] -= gy
        force[j, 2] -= gz
        t0 += gx * dx
        t1 += gx * dy
        t3 += gy * dx
        t4 += gy * dy
        sR = f.s_R
        e0 += sR * dx * dx
        e1 += sR * dx * dy
        e3 += sR * dy * dy
        if dim == 3:
            t2 += gx * dz
            t5 += gy * dz
            t6 += gz * dx
            t7 += gz * dy
            t8 += gz * dz
            e2 += sR * dx * dz
            e4 += sR * dy * dz
            e5 += sR * dz * dz
        if use_perp:
            _add_random_perp(vir, f, dx, dy, dz, dim)
    force[i, 0] += fx
    force[i, 1] += fy
    force[i, 2] += fz
    _add_total(vir, t0, t1, t2, t3, t4, t5, t6, t7, t8)
    _add_sym(vir, 9, (e0, e1, e2, e3, e4, e5))


@njit(inline="always", cache=True)
def _row_grid(
    i, dim, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, L,
    le_offset, le_dv, pp, force, lo, hi, width, nb, bins, total, vir,
):  # fmt: skip
    """Row ``i`` with its pairs' virial deposited, by part, into the bins of
    the grid over ``[lo, hi)`` (segment fractions per bin, periodic and
    Lees-Edwards images: the separate pass's deposition) of this row's
    block's ``bins``; with ``total`` (a literal) also the whole box's total
    virial and its random part into ``vir`` (18,), as ``_row_total``; ``dim``
    a literal 2 or 3."""
    use_perp = pp.a > 0.0
    h2 = pp.h2
    near = not row_far_from_region(
        pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, L, dim, le_offset, math.sqrt(h2)
    )
    fx = fy = fz = 0.0
    t0 = t1 = t2 = t3 = t4 = t5 = t6 = t7 = t8 = 0.0
    e0 = e1 = e2 = e3 = e4 = e5 = 0.0
    i_frozen = frozen[i] != 0
    row = pair_row(i, pos, vel, d, P, inv_d, inv_sqrt_d, tag)
    f_far = nbrs[1][i]
    for k in range(start[i], start[i + 1]):
        j, f_far = listed_neighbour(i, k, nbrs[0], nbrs[2], f_far)
        if i_frozen and frozen[j] != 0:
            continue  # wall-wall pair: no force is needed on either end
        dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
        if r2 >= h2:
            continue
        f = sdpd_pair(
            row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag,
            dim, le_dv, pp,
        )  # fmt: skip
        gx, gy, gz = pair_force_total(f, dx, dy, dz, use_perp)
        fx += gx
        fy += gy
        fz += gz
        force[j, 0] -= gx
        force[j, 1] -= gy
        force[j, 2] -= gz
        if total:
            t0 += gx * dx
            t1 += gx * dy
            t3 += gy * dx
            t4 += gy * dy
            sR = f.s_R
            e0 += sR * dx * dx
            e1 += sR * dx * dy
            e3 += sR * dy * dy
            if dim == 3:
                t2 += gx * dz
                t5 += gy * dz
                t6 += gz * dx
                t7 += gz * dy
                t8 += gz * dz
                e2 += sR * dx * dz
                e4 += sR * dy * dz
                e5 += sR * dz * dz
            if use_perp:
                _add_random_perp(vir, f, dx, dy, dz, dim)
        if near and not segment_misses_region(
            row.x, row.y, row.z, dx, dy, dz, L, dim, lo, hi
        ):
            F = pair_force_parts(f, dx, dy, dz, pp.a)
            deposit_segment(
                row.x, row.y, row.z, dx, dy, dz, L, dim, le_offset, lo, width,
                nb, False, F, 0, 3, bins,
            )  # fmt: skip
    force[i, 0] += fx
    force[i, 1] += fy
    force[i, 2] += fz
    if total:
        _add_total(vir, t0, t1, t2, t3, t4, t5, t6, t7, t8)
        _add_sym(vir, 9, (e0, e1, e2, e3, e4, e5))


@njit(parallel=True, cache=True)
def forces_whole_box(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """``physics.sdpd.compute_sdpd_forces`` with the virial of the whole box
    by part (mode 1)."""
    private = scatter_f.shape[0] > 0
    force[:] = 0.0
    scatter_f[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_f[b] if private else force
            for s in range(block_start[b], block_start[b + 1]):
                i = block_particles[s]
                if dim == 2:
                    _row_by_part(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, False, virial[b], lo, hi,
                    )  # fmt: skip
                else:
                    _row_by_part(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, False, virial[b], lo, hi,
                    )  # fmt: skip
    finish_forces(scatter_f, force, frozen)


@njit(parallel=True, cache=True)
def forces_total(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """``physics.sdpd.compute_sdpd_forces`` with the total virial and its
    random part (mode 2)."""
    private = scatter_f.shape[0] > 0
    force[:] = 0.0
    scatter_f[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_f[b] if private else force
            for s in range(block_start[b], block_start[b + 1]):
                i = block_particles[s]
                if dim == 2:
                    _row_total(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, virial[b],
                    )  # fmt: skip
                else:
                    _row_total(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, virial[b],
                    )  # fmt: skip
    finish_forces(scatter_f, force, frozen)


@njit(parallel=True, cache=True)
def forces_region(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """``physics.sdpd.compute_sdpd_forces`` with the virial of the region
    ``[lo, hi)`` by part (mode 3)."""
    private = scatter_f.shape[0] > 0
    force[:] = 0.0
    scatter_f[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_f[b] if private else force
            for s in range(block_start[b], block_start[b + 1]):
                i = block_particles[s]
                if dim == 2:
                    _row_by_part(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, True, virial[b], lo, hi,
                    )  # fmt: skip
                else:
                    _row_by_part(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, True, virial[b], lo, hi,
                    )  # fmt: skip
    finish_forces(scatter_f, force, frozen)


@njit(parallel=True, cache=True)
def forces_grid(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """``physics.sdpd.compute_sdpd_forces`` with the virial by part in the
    bins of a grid (mode 4)."""
    private = scatter_f.shape[0] > 0
    force[:] = 0.0
    scatter_f[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_f[b] if private else force
            bins = bin_buf[b]
            vir = virial[b]
            for s in range(block_start[b], block_start[b + 1]):
                i = block_particles[s]
                if dim == 2:
                    _row_grid(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, lo, hi, width, nb, bins, False, vir,
                    )  # fmt: skip
                else:
                    _row_grid(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, lo, hi, width, nb, bins, False, vir,
                    )  # fmt: skip
    finish_forces(scatter_f, force, frozen)


@njit(parallel=True, cache=True)
def forces_grid_total(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """``physics.sdpd.compute_sdpd_forces`` with the virial by part in the
    bins of a grid and the whole box's total and random part in ``virial``
    (n_blocks, 18)
    (mode 5: a Green-Kubo step that is also a slab step). Its own kernel, so
    that the grid pass of mode 4 carries none of the total's sums."""
    private = scatter_f.shape[0] > 0
    force[:] = 0.0
    scatter_f[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_f[b] if private else force
            bins = bin_buf[b]
            vir = virial[b]
            for s in range(block_start[b], block_start[b + 1]):
                i = block_particles[s]
                if dim == 2:
                    _row_grid(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, lo, hi, width, nb, bins, True, vir,
                    )  # fmt: skip
                else:
                    _row_grid(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag,
                        frozen, start, nbrs, L, le_offset, le_dv, pp,
                        acc, lo, hi, width, nb, bins, True, vir,
                    )  # fmt: skip
    finish_forces(scatter_f, force, frozen)
