"""Compiled pair-virial and kinetic kernels of the Irving-Kirkwood stress.

docs/theory.md section 7: per bin ``a`` the kernels sum
``sum_{i<j} ell^a_ij f_ij (x) r_ij`` (pair forces by part) and
``sum_{i in a} m v~_i (x) v~_i`` (kinetic) [force length]; ``measure.stress``
divides by the bin volume and applies the sign. The pair forces come from
``physics.sdpd_pair`` (``pair_row``, ``pair_separation``, ``sdpd_pair``) with
the step's ``PairParams``, exactly as in the integrator's force pass.

Each unordered pair is visited once, from the lower row ``i < j`` (the
engine's half Verlet list; a full list works too, its ``j < i`` entries are
skipped); pairs of two frozen particles are skipped. Parallel
pattern, deterministic for any thread count: per-row sums reduced serially
(``one_bin_pair_virial_rows``, ``global_pair_virial``) or a fixed number of
row chunks (``N_CHUNKS``) with one bin buffer each, reduced in chunk order
(``bin_ik_stress``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..geometry.segments import (
    deposit_segment,
    region_fraction,
    row_far_from_region,
    segment_misses_region,
)
from ..neighbors.verlet import listed_neighbour, minimum_image
from ..physics.sdpd_pair import (
    pair_force_parts,
    pair_row,
    pair_separation,
    sdpd_pair,
)

# parts of the stress: the second axis of the (n_bins, N_PARTS, 3, 3) sums
PART_KINETIC = 0
PART_CONSERVATIVE = 1
PART_DISSIPATIVE = 2
PART_RANDOM = 3
PART_BONDED = 4
N_PARTS = 5
PART_NAMES = ("kinetic", "conservative", "dissipative", "random", "bonded")

N_CHUNKS = 32
"""Fixed number of row chunks of the pair pass (determinism, see module doc)."""


@njit(inline="always", cache=True)
def _pair_parts(
    row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag, dim, le_dv, pp
):
    """``(fCx, fCy, fCz, fDx, fDy, fDz, fRx, fRy, fRz)`` of the pair (i, j)."""
    f = sdpd_pair(
        row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag, dim, le_dv, pp
    )
    return pair_force_parts(f, dx, dy, dz, pp.a)


@njit(inline="always", cache=True)
def _one_bin_row(
    i, dim, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, L,
    le_offset, le_dv, pp, exact_box, lo, hi, acc,
):  # fmt: skip
    """Row ``i`` of ``one_bin_pair_virial_rows``; ``dim`` a literal 2 or 3 (so
    each dimension compiles to its own loop, the 3x3 sums in registers)."""
    row = pair_row(i, pos, vel, d, P, inv_d, inv_sqrt_d, tag)
    s000 = 0.0
    s001 = 0.0
    s002 = 0.0
    s010 = 0.0
    s011 = 0.0
    s012 = 0.0
    s020 = 0.0
    s021 = 0.0
    s022 = 0.0
    s100 = 0.0
    s101 = 0.0
    s102 = 0.0
    s110 = 0.0
    s111 = 0.0
    s112 = 0.0
    s120 = 0.0
    s121 = 0.0
    s122 = 0.0
    s200 = 0.0
    s201 = 0.0
    s202 = 0.0
    s210 = 0.0
    s211 = 0.0
    s212 = 0.0
    s220 = 0.0
    s221 = 0.0
    s222 = 0.0
    f_far = nbrs[1][i]
    for kk in range(start[i], start[i + 1]):
        j, f_far = listed_neighbour(i, kk, nbrs[0], nbrs[2], f_far)
        if j <= i or (frozen[i] != 0 and frozen[j] != 0):
            continue
        dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
        if r2 >= pp.h2:
            continue
        w = 1.0
        if not exact_box:
            w = region_fraction(
                row.x, row.y, row.z, dx, dy, dz, L, dim, le_offset, lo, hi
            )
            if w <= 0.0:
                continue
        f = _pair_parts(
            row, j, dx, dy, dz, cr, r2, vel, d, P, inv_d, inv_sqrt_d, tag,
            dim, le_dv, pp,
        )  # fmt: skip
        s000 += w * f[0] * dx
        s001 += w * f[0] * dy
        s010 += w * f[1] * dx
        s011 += w * f[1] * dy
        s100 += w * f[3] * dx
        s101 += w * f[3] * dy
        s110 += w * f[4] * dx
        s111 += w * f[4] * dy
        s200 += w * f[6] * dx
        s201 += w * f[6] * dy
        s210 += w * f[7] * dx
        s211 += w * f[7] * dy
        if dim == 3:
            s002 += w * f[0] * dz
            s012 += w * f[1] * dz
            s020 += w * f[2] * dx
            s021 += w * f[2] * dy
            s022 += w * f[2] * dz
            s102 += w * f[3] * dz
            s112 += w * f[4] * dz
            s120 += w * f[5] * dx
            s121 += w * f[5] * dy
            s122 += w * f[5] * dz
            s202 += w * f[6] * dz
            s212 += w * f[7] * dz
            s220 += w * f[8] * dx
            s221 += w * f[8] * dy
            s222 += w * f[8] * dz
    acc[i, 0] = s000
    acc[i, 1] = s001
    acc[i, 3] = s010
    acc[i, 4] = s011
    acc[i, 9] = s100
    acc[i, 10] = s101
    acc[i, 12] = s110
    acc[i, 13] = s111
    acc[i, 18] = s200
    acc[i, 19] = s201
    acc[i, 21] = s210
    acc[i, 22] = s211
    if dim == 3:
        acc[i, 2] = s002
        acc[i, 5] = s012
        acc[i, 6] = s020
        acc[i, 7] = s021
        acc[i, 8] = s022
        acc[i, 11] = s102
        acc[i, 14] = s112
        acc[i, 15] = s120
        acc[i, 16] = s121
        acc[i, 17] = s122
        acc[i, 20] = s202
        acc[i, 23] = s212
        acc[i, 24] = s220
        acc[i, 25] = s221
        acc[i, 26] = s222


@njit(parallel=True, cache=True, error_model="numpy")
def one_bin_pair_virial_rows(
    pos,
    vel_pred,
    d,
    P,
    inv_d,
    inv_sqrt_d,
    tag,
    frozen,
    start,
    nbrs,
    L,
    dim,
    le_offset,
    le_dv,
    pp,
    exact_box,
    lo,
    hi,
    acc,
):
    """Per-row sums ``sum_{j>i} ell_ij f^p_ij (x) r_ij`` for ONE bin ``[lo, hi)``.

    The single-bin case of ``bin_ik_stress`` (the default: one bin = the
    core): the segment fraction ``ell`` is computed before the pair force, so
    pairs that do not touch the region cost only a minimum image, and the 27
    components (3 parts x 3 x 3) are summed in local scalars (registers).
    ``exact_box``: the region is the whole box (ell = 1).

    Args:
        (as ``bin_ik_stress``); lo, hi: (3,) region corners.
        acc: (N, 27) output, ``acc[i, 9 p + 3 al + be]`` with p = 0, 1, 2 the
            conservative, dissipative, random part; rows are summed serially
            by the caller (rows far from the region are left untouched).
    """
    n = pos.shape[0]
    h = math.sqrt(pp.h2)
    if dim == 2:
        for i in prange(n):
            if exact_box or not row_far_from_region(
                pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, L, 2, le_offset, h
            ):
                _one_bin_row(
                    i, 2, pos, vel_pred, d, P, inv_d, inv_sqrt_d, tag, frozen,
                    start, nbrs, L, le_offset, le_dv, pp, exact_box, lo, hi, acc,
                )  # fmt: skip
        return
    for i in prange(n):
        if exact_box or not row_far_from_region(
            pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, L, 3, le_offset, h
        ):
            _one_bin_row(
                i, 3, pos, vel_pred, d, P, inv_d, inv_sqrt_d, tag, frozen,
                start, nbrs, L, le_offset, le_dv, pp, exact_box, lo, hi, acc,
            )  # fmt: skip


@njit(parallel=True, cache=True, error_model="numpy")
def bin_ik_stress(
    pos,
    vel_pred,
    d,
    P,
    inv_d,
    inv_sqrt_d,
    tag,
    frozen,
    start,
    nbrs,
    L,
    dim,
    le_offset,
    le_dv,
    pp,
    lo,
    width,
    nb,
    exact_box,
    n_chunks,
    out,
):
    """Pair virial sums ``sum_{i<j} ell^a_ij f_ij (x) r_ij`` per bin and part.

    Args:
        pos: (N,3) positions [length], inside the box.
        vel_pred: (N,3) the velocities that entered f^D (``state.vel_pred``).
        d, P, inv_d, inv_sqrt_d, tag, frozen: number density, p/d^2, 1/d,
            1/sqrt(d) (``state.inv_d``, ``state.inv_sqrt_d``), tags, frozen
            flags (N,).
        start, nbrs: CSR Verlet list (``sim.nlist``, full or half: only
            ``j > i`` entries are used).
        L, dim, le_offset, le_dv: box (3,), dimension, Lees-Edwards offset
            and velocity jump.
        pp: ``sim.pair_params()`` of the current step (``PairParams``).
        lo: (3,) lower corner of the bin grid [length]; width: (3,) bin edge
            lengths; nb: (3,) int64 bins per axis (nb[2] = 1 in 2D).
        exact_box: True when the grid is the whole box with one bin.
        n_chunks: number of row chunks (fixed; determinism).
        out: (n_bins, N_PARTS, 3, 3) output; parts CONSERVATIVE, DISSIPATIVE,
            RANDOM are overwritten with the sums [force length] (not divided
            by V_a, sign not applied), other parts untouched.
    """
    n = pos.shape[0]
    n_bins = out.shape[0]
    hi = np.empty(3)
    for k in range(3):
        hi[k] = lo[k] + nb[k] * width[k]
    h = math.sqrt(pp.h2)
    buf = np.zeros((n_chunks, n_bins, N_PARTS, 3, 3))
    for c in prange(n_chunks):
        i0 = (c * n) // n_chunks
        i1 = ((c + 1) * n) // n_chunks
        bc = buf[c]
        for i in range(i0, i1):
            x0 = pos[i, 0]
            y0 = pos[i, 1]
            z0 = pos[i, 2]
            if not exact_box and row_far_from_region(
                x0, y0, z0, lo, hi, L, dim, le_offset, h
            ):
                continue
            row = pair_row(i, pos, vel_pred, d, P, inv_d, inv_sqrt_d, tag)
            f_far = nbrs[1][i]
            for kk in range(start[i], start[i + 1]):
                j, f_far = listed_neighbour(i, kk, nbrs[0], nbrs[2], f_far)
                if j <= i or (frozen[i] != 0 and frozen[j] != 0):
                    continue
                dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
                if r2 >= pp.h2:
                    continue
                # cheap reject of segments that miss the grid entirely
                if not exact_box and segment_misses_region(
                    x0, y0, z0, dx, dy, dz, L, dim, lo, hi
                ):
                    continue
                f = _pair_parts(
                    row, j, dx, dy, dz, cr, r2, vel_pred, d, P, inv_d,
                    inv_sqrt_d, tag, dim, le_dv, pp,
                )  # fmt: skip
                deposit_segment(
                    x0, y0, z0, dx, dy, dz, L, dim, le_offset, lo, width, nb,
                    exact_box, f, PART_CONSERVATIVE, 3, bc,
                )  # fmt: skip
    for a_ in range(n_bins):
        for p in range(PART_CONSERVATIVE, PART_RANDOM + 1):
            for al in range(3):
                for be in range(3):
                    s = 0.0
                    for c in range(n_chunks):
                        s += buf[c, a_, p, al, be]
                    out[a_, p, al, be] = s


@njit(cache=True)
def bin_extra_pair_virial(
    pos, i_rows, j_rows, f_ij, L, dim, le_offset, lo, width, nb, exact_box, part, out
):
    """Add ``sum_k ell^a f_k (x) r_ij`` of extra pair forces (bonds) to ``out``.

    Args:
        pos: (N,3) positions. i_rows, j_rows: (M,) current rows of the pairs.
        f_ij: (M,3) force on ``i`` due to ``j`` [force]. L, dim, le_offset:
            box. lo, width, nb, exact_box: the bin grid (see ``bin_ik_stress``).
        part: the part index to add to (``PART_BONDED``).
        out: (n_bins, N_PARTS, 3, 3), accumulated in place (serial).
    """
    for k in range(i_rows.shape[0]):
        i = i_rows[k]
        j = j_rows[k]
        x0 = pos[i, 0]
        y0 = pos[i, 1]
        z0 = pos[i, 2]
        rx, ry, rz, cr = minimum_image(
            x0, y0, z0, pos[j, 0], pos[j, 1], pos[j, 2], L, dim, le_offset
        )
        F = (f_ij[k, 0], f_ij[k, 1], f_ij[k, 2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        deposit_segment(
            x0, y0, z0, rx, ry, rz, L, dim, le_offset, lo, width, nb, exact_box,
            F, part, 1, out,
        )  # fmt: skip


@njit(cache=True)
def bin_kinetic(pos, vel_pec, mass, frozen, lo, width, nb, dim, out):
    """``sum_{i in a} m v~ (x) v~`` per bin into ``out[:, PART_KINETIC]``.

    Serial (deterministic). ``vel_pec`` (N,3) peculiar velocities; frozen
    particles are left out. Overwrites the kinetic part.
    """
    out[:, PART_KINETIC] = 0.0
    for i in range(pos.shape[0]):
        if frozen[i] != 0:
            continue
        a = 0
        ok = True
        stride = 1
        for k in range(dim):
            t = (pos[i, k] - lo[k]) / width[k]
            if t < 0.0 or t >= nb[k]:
                ok = False
                break
            a += int(np.floor(t)) * stride
            stride *= nb[k]
        if not ok:
            continue
        m = mass[i]
        for al in range(dim):
            for be in range(dim):
                out[a, PART_KINETIC, al, be] += m * vel_pec[i, al] * vel_pec[i, be]


@njit(parallel=True, cache=True)
def global_pair_virial(
    pos,
    vel_pred,
    d,
    P,
    inv_d,
    inv_sqrt_d,
    tag,
    frozen,
    start,
    nbrs,
    L,
    dim,
    le_offset,
    le_dv,
    pp,
    out,
):
    """``sum_{i<j} f_ij (x) r_ij`` over the whole box, by part (no clipping).

    Arguments as ``bin_ik_stress``. Per-row accumulation (row i holds its
    pairs with j > i), then a serial sum over rows. ``out``: (N_PARTS, 3, 3);
    parts 1-3 overwritten [force length].
    """
    n = pos.shape[0]
    rows = np.zeros((n, 3, 3, 3))
    for i in prange(n):
        row = pair_row(i, pos, vel_pred, d, P, inv_d, inv_sqrt_d, tag)
        f_far = nbrs[1][i]
        for kk in range(start[i], start[i + 1]):
            j, f_far = listed_neighbour(i, kk, nbrs[0], nbrs[2], f_far)
            if j <= i or (frozen[i] != 0 and frozen[j] != 0):
                continue
            dx, dy, dz, cr, r2 = pair_separation(row, j, pos, L, dim, le_offset)
            if r2 >= pp.h2:
                continue
            f = _pair_parts(
                row, j, dx, dy, dz, cr, r2, vel_pred, d, P, inv_d, inv_sqrt_d,
                tag, dim, le_dv, pp,
            )  # fmt: skip
            r = (dx, dy, dz)
            fC = (f[0], f[1], f[2])
            fD = (f[3], f[4], f[5])
            fR = (f[6], f[7], f[8])
            for al in range(dim):
                for be in range(dim):
                    rows[i, 0, al, be] += fC[al] * r[be]
                    rows[i, 1, al, be] += fD[al] * r[be]
                    rows[i, 2, al, be] += fR[al] * r[be]
    for p in range(3):
        for al in range(3):
            for be in range(3):
                s = 0.0
                for i in range(n):
                    s += rows[i, p, al, be]
                out[1 + p, al, be] = s
