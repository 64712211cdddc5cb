"""Irving-Kirkwood (Hardy) stress in bins and the global virial stress.

physics.md section 7. For a bin ``Omega_a`` of volume ``V_a`` (constant
weight), with ``f_ij`` the pair force on ``i`` due to ``j`` and
``r_ij = r_i - r_j`` (minimum image):

.. math::
    \\sigma^a = -\\frac{1}{V_a}\\Big[
        \\sum_{i\\in\\Omega_a} m\\,\\tilde v_i\\otimes\\tilde v_i
        + \\sum_{i<j} \\ell^a_{ij}\\, f_{ij}\\otimes r_{ij}\\Big]

``tilde v_i = v_i - vbar(r_i)`` is the peculiar velocity relative to the
streaming (imposed) field, ``ell^a_ij in [0, 1]`` the fraction of the straight
segment ``r_i -> r_i - r_ij`` lying in ``Omega_a`` (clipped per axis; images
of the segment shifted by the periodic / Lees-Edwards box vectors are tested
for segments that leave the box). The first index of ``f (x) r`` is the force
component; the tensor is not symmetrised. Units: stress = force/length^(D-1).

The pair forces are evaluated by the same inline functions and with the same
arguments as the integrator (``compute_sdpd_forces``): ``physics.sdpd_pair``
(``pair_separation``, ``sdpd_pair``) with the per-particle ``1/d`` and
``1/sqrt(d)`` of the state, the step's ``sim.pair_params()`` (pair random
numbers of the current step) and velocities ``state.vel_pred``, so the stress
and the dynamics can never disagree.
Conventions:

* Each unordered pair is visited once, from the lower row ``i < j`` of the
  (symmetric) Verlet list; the force is evaluated from ``i``'s side, which is
  exactly the negative of ``j``'s side (antisymmetric minimum image, symmetric
  pair noise).
* Pairs of two frozen (wall) particles exert no force in the dynamics and are
  skipped; frozen particles have no kinetic term.
* The stress is split into parts ``PART_KINETIC``, ``PART_CONSERVATIVE``,
  ``PART_DISSIPATIVE``, ``PART_RANDOM``, ``PART_BONDED``; the total is their
  sum (the random part has zero mean and may be left out as variance
  reduction, physics.md 7).
* Parallel pattern, deterministic for any thread count: a single bin (the
  default, e.g. the core) uses ``one_bin_pair_virial_rows``, per-row sums in
  registers reduced serially; a bin grid uses ``bin_ik_stress``, rows split
  into a fixed number of chunks (``N_CHUNKS``, independent of the thread
  count), one bin buffer per chunk, buffers reduced serially in chunk order.
* The pair pass runs over a half (j > i) copy of ``sim.nlist``, cached until
  the next list rebuild (``half_neighbor_list``).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Sequence

import numpy as np
from numba import njit, prange

from ..neighbors.verlet import minimum_image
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


# -- compiled kernels -----------------------------------------------------------
@njit(inline="always", cache=True)
def _clip_axis(s_in, s_out, x0, D, lo, hi):
    """Intersect the parameter interval [s_in, s_out] with lo <= x0 + s D < hi."""
    if D == 0.0:
        if x0 < lo or x0 >= hi:
            return 1.0, 0.0
        return s_in, s_out
    t1 = (lo - x0) / D
    t2 = (hi - x0) / D
    if t1 > t2:
        t1, t2 = t2, t1
    return max(s_in, t1), min(s_out, t2)


@njit(inline="always", cache=True)
def segment_fraction(x0, y0, z0, Dx, Dy, Dz, lox, loy, loz, hix, hiy, hiz, dim):
    """Fraction of the segment ``r0 + s Delta``, s in [0,1], inside [lo, hi).

    physics.md 7 (clipping); ``z`` is ignored in 2D. Returns ``ell in [0, 1]``.
    """
    s_in, s_out = _clip_axis(0.0, 1.0, x0, Dx, lox, hix)
    s_in, s_out = _clip_axis(s_in, s_out, y0, Dy, loy, hiy)
    if dim == 3:
        s_in, s_out = _clip_axis(s_in, s_out, z0, Dz, loz, hiz)
    return max(0.0, s_out - s_in)


@njit(inline="always", cache=True)
def _bin_range(a0, a1, lo, w, nb):
    """Bins along one axis touched by [a0, a1] (clipped to 0..nb-1)."""
    k0 = int(np.floor((a0 - lo) / w))
    k1 = int(np.floor((a1 - lo) / w))
    return max(k0, 0), min(k1, nb - 1)


@njit(inline="always", cache=True)
def segment_bbox(x0, y0, z0, rx, ry, rz, L, dim):
    """Bounding box of the segment r_i -> r_i - r_ij and whether it is in the box."""
    xa = min(x0, x0 - rx)
    xb = max(x0, x0 - rx)
    ya = min(y0, y0 - ry)
    yb = max(y0, y0 - ry)
    za = 0.0
    zb = 0.0
    inside = xa >= 0.0 and xb < L[0] and ya >= 0.0 and yb < L[1]
    if dim == 3:
        za = min(z0, z0 - rz)
        zb = max(z0, z0 - rz)
        inside = inside and za >= 0.0 and zb < L[2]
    return xa, xb, ya, yb, za, zb, inside


@njit(inline="always", cache=True)
def bbox_misses(xa, xb, ya, yb, za, zb, lo, hi, dim):
    """True when the box ``[xa, xb] x [ya, yb] (x [za, zb])`` misses ``[lo, hi)``."""
    if xb < lo[0] or xa >= hi[0] or yb < lo[1] or ya >= hi[1]:
        return True
    return dim == 3 and (zb < lo[2] or za >= hi[2])


@njit(inline="always", cache=True)
def segment_misses_region(x0, y0, z0, rx, ry, rz, L, dim, lo, hi):
    """True when the segment ``r_i -> r_i - r_ij`` lies in the box and misses
    ``[lo, hi)`` (a cheap reject before the pair force; False when unsure)."""
    xa, xb, ya, yb, za, zb, inside = segment_bbox(x0, y0, z0, rx, ry, rz, L, dim)
    return inside and bbox_misses(xa, xb, ya, yb, za, zb, lo, hi, dim)


@njit(inline="always", cache=True)
def _image_ranges(xa, xb, ya, yb, za, zb, inside, L, dim):
    """Ranges of the y and z image shifts that can bring the segment into the box."""
    sy0 = 0
    sy1 = 0
    sz0 = 0
    sz1 = 0
    if not inside:
        if ya < 0.0:
            sy1 = 1
        if yb >= L[1]:
            sy0 = -1
        if dim == 3:
            if za < 0.0:
                sz1 = 1
            if zb >= L[2]:
                sz0 = -1
    return sy0, sy1, sz0, sz1


@njit(inline="always", cache=True)
def _x_image_range(xa, xb, s_off, Lx, inside):
    """x shifts ``k L_x + s_off`` (k in the returned range) overlapping [0, L_x)."""
    if inside:
        return 0, 0
    return int(np.ceil(-(xb + s_off) / Lx)), int(np.ceil((Lx - xa - s_off) / Lx)) - 1


@njit(inline="always", cache=True)
def _axis_gap(x, lo, hi, Lk):
    """Periodic distance from coordinate x to the interval [lo, hi) (0 inside)."""
    t = x - lo
    t -= Lk * np.floor(t / Lk)
    w = hi - lo
    if t < w:
        return 0.0
    return min(t - w, Lk - t)


@njit(inline="always", cache=True)
def row_far_from_region(x, y, z, lo, hi, L, dim, le_offset, h):
    """True when no pair segment of length < h starting at (x, y, z) can reach
    the region [lo, hi) (so the whole row can be skipped).

    y and z are tested periodically; x too, unless a Lees-Edwards offset is set
    and the particle is within h of a y face (its cross-face pairs are shifted
    in x by the offset).
    """
    if _axis_gap(y, lo[1], hi[1], L[1]) >= h:
        return True
    if dim == 3 and _axis_gap(z, lo[2], hi[2], L[2]) >= h:
        return True
    if le_offset != 0.0 and (y < h or y >= L[1] - h):
        return False
    return _axis_gap(x, lo[0], hi[0], L[0]) >= h


@njit(inline="always", cache=True)
def region_fraction(x0, y0, z0, rx, ry, rz, L, dim, le_offset, lo, hi):
    """Fraction ``ell`` of the segment ``r_i -> r_i - r_ij`` inside ``[lo, hi)``.

    Sums over the periodic (and Lees-Edwards shifted) images of the segment,
    so a segment crossing a box face is counted where it physically lies.
    """
    xa, xb, ya, yb, za, zb, inside = segment_bbox(x0, y0, z0, rx, ry, rz, L, dim)
    if inside:
        if bbox_misses(xa, xb, ya, yb, za, zb, lo, hi, dim):
            return 0.0
        return segment_fraction(
            x0,
            y0,
            z0,
            -rx,
            -ry,
            -rz,
            lo[0],
            lo[1],
            lo[2],
            hi[0],
            hi[1],
            hi[2],
            dim,
        )
    sy0, sy1, sz0, sz1 = _image_ranges(xa, xb, ya, yb, za, zb, inside, L, dim)
    total = 0.0
    for sy in range(sy0, sy1 + 1):
        s_off = sy * le_offset
        k0, k1 = _x_image_range(xa, xb, s_off, L[0], inside)
        for sz in range(sz0, sz1 + 1):
            for k in range(k0, k1 + 1):
                shx = k * L[0] + s_off
                shy = sy * L[1]
                shz = sz * L[2]
                if xb + shx < lo[0] or xa + shx >= hi[0]:
                    continue
                if yb + shy < lo[1] or ya + shy >= hi[1]:
                    continue
                if dim == 3 and (zb + shz < lo[2] or za + shz >= hi[2]):
                    continue
                total += segment_fraction(
                    x0 + shx,
                    y0 + shy,
                    z0 + shz,
                    -rx,
                    -ry,
                    -rz,
                    lo[0],
                    lo[1],
                    lo[2],
                    hi[0],
                    hi[1],
                    hi[2],
                    dim,
                )
    return total


@njit(inline="always", cache=True)
def _add_outer(buf, a, part0, n_f, w, F, r, dim):
    """``buf[a, part0 + k] += w F_k (x) r`` for the first ``n_f`` vectors of F."""
    for k in range(n_f):
        if k == 0:
            fx, fy, fz = F[0], F[1], F[2]
        elif k == 1:
            fx, fy, fz = F[3], F[4], F[5]
        else:
            fx, fy, fz = F[6], F[7], F[8]
        p = part0 + k
        fx *= w
        fy *= w
        buf[a, p, 0, 0] += fx * r[0]
        buf[a, p, 0, 1] += fx * r[1]
        buf[a, p, 1, 0] += fy * r[0]
        buf[a, p, 1, 1] += fy * r[1]
        if dim == 3:
            fz *= w
            buf[a, p, 0, 2] += fx * r[2]
            buf[a, p, 1, 2] += fy * r[2]
            buf[a, p, 2, 0] += fz * r[0]
            buf[a, p, 2, 1] += fz * r[1]
            buf[a, p, 2, 2] += fz * r[2]


@njit(inline="always", cache=True)
def _single_bin(xa, xb, ya, yb, za, zb, lo, width, nb, dim):
    """Index of the grid bin holding the whole bounding box, or -1."""
    ta = (xa - lo[0]) / width[0]
    tb = (xb - lo[0]) / width[0]
    ua = (ya - lo[1]) / width[1]
    ub = (yb - lo[1]) / width[1]
    if ta >= 0.0 and tb < nb[0] and ua >= 0.0 and ub < nb[1]:
        ix = int(np.floor(ta))
        iy = int(np.floor(ua))
        iz = 0
        same = ix == int(np.floor(tb)) and iy == int(np.floor(ub))
        if dim == 3:
            va = (za - lo[2]) / width[2]
            vb = (zb - lo[2]) / width[2]
            if va >= 0.0 and vb < nb[2]:
                iz = int(np.floor(va))
                same = same and iz == int(np.floor(vb))
            else:
                same = False
        if same:
            return (iz * nb[1] + iy) * nb[0] + ix
    return -1


@njit(inline="always", cache=True)
def _deposit_image(
    x0, y0, z0, r, box_lo, box_hi, lo, width, nb, dim, F, part0, n_f, buf
):  # fmt: skip
    """``deposit_segment`` for one image of the segment: ``(x0, y0, z0)`` its
    start, ``box_lo``/``box_hi`` its bounding box (both shifted alike)."""
    ix0, ix1 = _bin_range(box_lo[0], box_hi[0], lo[0], width[0], nb[0])
    iy0, iy1 = _bin_range(box_lo[1], box_hi[1], lo[1], width[1], nb[1])
    iz0 = 0
    iz1 = 0
    if dim == 3:
        iz0, iz1 = _bin_range(box_lo[2], box_hi[2], lo[2], width[2], nb[2])
    for iz in range(iz0, iz1 + 1):
        bz0 = lo[2] + iz * width[2]
        bz1 = lo[2] + (iz + 1) * width[2]
        for iy in range(iy0, iy1 + 1):
            by0 = lo[1] + iy * width[1]
            by1 = lo[1] + (iy + 1) * width[1]
            for ix in range(ix0, ix1 + 1):
                bx0 = lo[0] + ix * width[0]
                bx1 = lo[0] + (ix + 1) * width[0]
                ell = segment_fraction(
                    x0, y0, z0, -r[0], -r[1], -r[2], bx0, by0, bz0, bx1, by1,
                    bz1, dim,
                )  # fmt: skip
                if ell > 0.0:
                    a = (iz * nb[1] + iy) * nb[0] + ix
                    _add_outer(buf, a, part0, n_f, ell, F, r, dim)


@njit(inline="always", cache=True)
def deposit_segment(
    x0, y0, z0, rx, ry, rz, L, dim, le_offset, lo, width, nb, exact_box, F,
    part0, n_f, buf,
):  # fmt: skip
    """Add ``ell^a_ij F_k (x) r_ij`` to ``buf[a, part0 + k]`` for every bin ``a``.

    ``(x0, y0, z0) = r_i`` (inside the box), the segment runs to
    ``r_i - r_ij``; ``F`` holds ``n_f`` force vectors (9 values) deposited
    into consecutive parts. Images of the segment shifted by periodic box
    vectors (with the Lees-Edwards x offset for y shifts) are tested when the
    segment leaves the box. ``exact_box``: the grid is the whole box as one
    bin, so ell = 1.
    """
    r = (rx, ry, rz)
    if exact_box:
        _add_outer(buf, 0, part0, n_f, 1.0, F, r, dim)
        return
    xa, xb, ya, yb, za, zb, inside = segment_bbox(x0, y0, z0, rx, ry, rz, L, dim)
    if inside:
        # fast path: both ends in the same bin of the grid -> ell = 1 there
        a = _single_bin(xa, xb, ya, yb, za, zb, lo, width, nb, dim)
        if a >= 0:
            _add_outer(buf, a, part0, n_f, 1.0, F, r, dim)
            return
    sy0, sy1, sz0, sz1 = _image_ranges(xa, xb, ya, yb, za, zb, inside, L, dim)
    hix_r = lo[0] + nb[0] * width[0]
    hiy_r = lo[1] + nb[1] * width[1]
    hiz_r = lo[2] + nb[2] * width[2]
    for sy in range(sy0, sy1 + 1):
        s_off = sy * le_offset
        k0, k1 = _x_image_range(xa, xb, s_off, L[0], inside)
        for sz in range(sz0, sz1 + 1):
            for k in range(k0, k1 + 1):
                shx = k * L[0] + s_off
                shy = sy * L[1]
                shz = sz * L[2]
                if xb + shx < lo[0] or xa + shx >= hix_r:
                    continue
                if yb + shy < lo[1] or ya + shy >= hiy_r:
                    continue
                if dim == 3 and (zb + shz < lo[2] or za + shz >= hiz_r):
                    continue
                _deposit_image(
                    x0 + shx, y0 + shy, z0 + shz, r,
                    (xa + shx, ya + shy, za + shz), (xb + shx, yb + shy, zb + shz),
                    lo, width, nb, dim, F, part0, n_f, buf,
                )  # fmt: skip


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
    i, dim, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, idx, L,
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
    for kk in range(start[i], start[i + 1]):
        j = idx[kk]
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
    idx,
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
                    start, idx, L, le_offset, le_dv, pp, exact_box, lo, hi, acc,
                )  # fmt: skip
        return
    for i in prange(n):
        if exact_box or not row_far_from_region(
            pos[i, 0], pos[i, 1], pos[i, 2], lo, hi, L, 3, le_offset, h
        ):
            _one_bin_row(
                i, 3, pos, vel_pred, d, P, inv_d, inv_sqrt_d, tag, frozen,
                start, idx, L, le_offset, le_dv, pp, exact_box, lo, hi, acc,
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
    idx,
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
        start, idx: CSR Verlet list (``sim.nlist``, full or half: only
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
            for kk in range(start[i], start[i + 1]):
                j = idx[kk]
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
    idx,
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
        for kk in range(start[i], start[i + 1]):
            j = idx[kk]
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


@njit(cache=True)
def build_half_list(start, idx):
    """CSR half list: the neighbours ``j > i`` of each row of a full list."""
    n = start.shape[0] - 1
    hstart = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        for k in range(start[i], start[i + 1]):
            if idx[k] > i:
                c += 1
        hstart[i + 1] = hstart[i] + c
    hidx = np.empty(max(hstart[n], 1), dtype=np.int32)
    for i in range(n):
        p = hstart[i]
        for k in range(start[i], start[i + 1]):
            if idx[k] > i:
                hidx[p] = idx[k]
                p += 1
    return hstart, hidx


# -- Python side ----------------------------------------------------------------
_HALF_LISTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def half_neighbor_list(nlist) -> tuple[np.ndarray, np.ndarray]:
    """Half (j > i) CSR list of ``sim.nlist``, rebuilt only when the list is.

    Particles are re-sorted only at list rebuilds, so the half list stays
    valid until the next build (tracked by ``nlist.n_builds``). Halving the
    list removes the ``j > i`` branch from the stress pass.
    """
    key = (nlist.n_builds, id(nlist.idx), nlist.counts.shape[0])
    hit = _HALF_LISTS.get(nlist)
    if hit is not None and hit[0] == key:
        return hit[1], hit[2]
    hstart, hidx = build_half_list(nlist.start, nlist.idx)
    _HALF_LISTS[nlist] = (key, hstart, hidx)
    return hstart, hidx


BondedFn = Callable[[object], tuple[np.ndarray, np.ndarray, np.ndarray]]
StreamingFn = Callable[[np.ndarray], np.ndarray]


class BinGrid:
    """A regular grid of bins over a rectangular region ``[lo, hi)``.

    Args:
        box_L: (3,) box lengths (``sim.L``). dim: 2 or 3.
        region: ``(lo, hi)`` corners (D or 3 values each), an object with
            ``lo`` and ``hi`` attributes, or ``None`` for the whole box. The
            region must lie inside the box ``[0, L)``.
        bins: bins per axis (an int for every axis, or D ints); default 1.

    Bin ``a`` has index ``(iz nb_y + iy) nb_x + ix``; ``centres`` (n_bins, 3).
    """

    def __init__(
        self,
        box_L: np.ndarray,
        dim: int,
        region: object = None,
        bins: int | Sequence[int] = 1,
    ) -> None:
        from ..errors import ConfigError

        self.dim = dim
        L = np.asarray(box_L, dtype=np.float64)
        lo = np.zeros(3)
        hi = L.copy()
        if region is not None:
            if hasattr(region, "lo") and hasattr(region, "hi"):
                rlo, rhi = region.lo, region.hi
            else:
                rlo, rhi = region
            rlo = np.asarray(rlo, dtype=np.float64)
            rhi = np.asarray(rhi, dtype=np.float64)
            lo[: rlo.shape[0]] = rlo[:3]
            hi[: rhi.shape[0]] = rhi[:3]
        if dim == 2:
            lo[2], hi[2] = 0.0, L[2]
        for k in range(dim):
            if not (0.0 <= lo[k] < hi[k] <= L[k] * (1 + 1e-12)):
                raise ConfigError(
                    "region",
                    (tuple(lo[:dim]), tuple(hi[:dim])),
                    f"lo < hi inside the box [0, {L[k]:g}) on axis {k}",
                )
        nb = np.ones(3, dtype=np.int64)
        if isinstance(bins, int | np.integer):
            nb[:dim] = int(bins)
        else:
            bins = list(bins)
            if len(bins) not in (dim, 3):
                raise ConfigError("bins", bins, f"{dim} integers")
            nb[:dim] = bins[:dim]
        if np.any(nb < 1):
            raise ConfigError("bins", tuple(nb[:dim]), "integers >= 1")
        self.lo = lo
        self.hi = hi
        self.nb = nb
        self.width = (hi - lo) / nb
        self.exact_box = bool(
            np.all(nb == 1)
            and np.all(lo[:dim] == 0.0)
            and np.all(np.abs(hi[:dim] - L[:dim]) <= 1e-12 * L[:dim])
        )
        self.n_bins = int(np.prod(nb))
        self.bin_volume = float(np.prod(self.width[:dim]))
        self.volume = float(np.prod((hi - lo)[:dim]))
        ix = (np.arange(self.n_bins) % nb[0]).astype(np.float64)
        iy = ((np.arange(self.n_bins) // nb[0]) % nb[1]).astype(np.float64)
        iz = (np.arange(self.n_bins) // (nb[0] * nb[1])).astype(np.float64)
        self.centres = np.stack(
            [
                lo[0] + (ix + 0.5) * self.width[0],
                lo[1] + (iy + 0.5) * self.width[1],
                lo[2] + (iz + 0.5) * self.width[2],
            ],
            axis=1,
        )
        if dim == 2:
            self.centres[:, 2] = 0.0


def peculiar_velocity(
    vel: np.ndarray, pos: np.ndarray, streaming: StreamingFn | None
) -> np.ndarray:
    """``v - vbar(r)`` with ``streaming`` a callable (N,3) -> (N,3), or ``v``."""
    if streaming is None:
        return vel
    vbar = np.asarray(streaming(pos), dtype=np.float64)
    return np.ascontiguousarray(vel - vbar)


def _pair_virial_pass(
    sim, grid: BinGrid, force_clipping: bool, random: bool, out: np.ndarray
) -> None:
    """Add the pair virial per bin and part to ``out`` in a pass of its own."""
    st = sim.state
    start, idx = half_neighbor_list(sim.nlist)
    pp = sim.pair_params()
    if not random:
        pp = pp.without_noise()
    if grid.n_bins == 1 and not force_clipping:
        acc = np.zeros((st.n, 27))
        one_bin_pair_virial_rows(
            st.pos,
            st.vel_pred,
            st.d,
            st.P,
            st.inv_d,
            st.inv_sqrt_d,
            st.tag,
            st.frozen,
            start,
            idx,
            sim.L,
            st.dim,
            sim.le_offset,
            sim.le_dv,
            pp,
            grid.exact_box,
            grid.lo,
            grid.hi,
            acc,
        )
        out[0, 1:4] = acc.sum(axis=0).reshape(3, 3, 3)
    else:
        bin_ik_stress(
            st.pos,
            st.vel_pred,
            st.d,
            st.P,
            st.inv_d,
            st.inv_sqrt_d,
            st.tag,
            st.frozen,
            start,
            idx,
            sim.L,
            st.dim,
            sim.le_offset,
            sim.le_dv,
            pp,
            grid.lo,
            grid.width,
            grid.nb,
            grid.exact_box and not force_clipping,
            min(N_CHUNKS, max(st.n, 1)),
            out,
        )


def ik_stress_sums(
    sim,
    grid: BinGrid,
    streaming: StreamingFn | None = None,
    bonded=None,
    force_clipping: bool = False,
    random: bool = True,
    fused: bool = True,
) -> np.ndarray:
    """Sums ``sum m v~ v~`` and ``sum ell f (x) r`` per bin and part (not /V).

    Args:
        sim: a ``Simulation`` after at least one completed step (the pair
            forces are re-evaluated with ``state.vel_pred``, the velocities of
            the step's dissipative forces; before the first step the engine
            evaluates forces with ``state.vel`` instead). For the whole box as
            one bin, the virial the engine summed in this step's force pass
            (``sim.pair_virial``, when an operation asked for it) is used
            instead of a second pass.
        grid: the bins. streaming: the streaming field (callable) or None.
        bonded: optional callable ``bonded(sim) -> (i_rows, j_rows, f_ij)``
            of extra pair forces (e.g. FENE bonds) on ``i`` due to ``j``.
        force_clipping: use the general segment-clipping path even for the
            whole box as one bin (for tests).
        random: evaluate the random-force virial; False leaves that part
            exactly zero and skips the pair random numbers (cheaper; the
            random virial has zero mean, physics.md 7).
        fused: use the engine's fused virial of this step when there is one
            (whole box, one bin); False always makes a pass of its own.

    Returns:
        (n_bins, N_PARTS, 3, 3) sums [force length].
    """
    st = sim.state
    out = np.zeros((grid.n_bins, N_PARTS, 3, 3))
    fused = (
        fused
        and grid.exact_box  # (the whole box as one bin)
        and not force_clipping
        and getattr(sim, "pair_virial_step", -1) == st.step
    )
    if fused:
        # the integrator's force pass of this step summed the virial already
        out[0, 1:4] = sim.pair_virial.sum(axis=0).reshape(3, 3, 3)
        if not random:
            out[0, PART_RANDOM] = 0.0
    else:
        _pair_virial_pass(sim, grid, force_clipping, random, out)
    vpec = peculiar_velocity(st.vel, st.pos, streaming)
    bin_kinetic(
        st.pos, vpec, st.mass, st.frozen, grid.lo, grid.width, grid.nb, st.dim, out
    )
    if bonded is not None:
        bi, bj, bf = bonded(sim)
        bin_extra_pair_virial(
            st.pos,
            np.asarray(bi, dtype=np.int64),
            np.asarray(bj, dtype=np.int64),
            np.ascontiguousarray(bf, dtype=np.float64),
            sim.L,
            st.dim,
            sim.le_offset,
            grid.lo,
            grid.width,
            grid.nb,
            grid.exact_box,
            PART_BONDED,
            out,
        )
    return out


def ik_stress(
    sim,
    region: object = None,
    bins: int | Sequence[int] = 1,
    streaming: StreamingFn | None = None,
    bonded=None,
) -> np.ndarray:
    """Instantaneous IK stress per bin and part, ``sigma^a`` (n_bins, 5, 3, 3).

    ``sigma^a_part = -sums / V_a``; the total stress is ``.sum(axis=1)``.
    See ``BinGrid`` for ``region`` and ``bins``.
    """
    grid = BinGrid(sim.L, sim.state.dim, region, bins)
    return -ik_stress_sums(sim, grid, streaming, bonded) / grid.bin_volume


def global_virial_stress(
    sim, streaming: StreamingFn | None = None, bonded=None
) -> np.ndarray:
    """Global virial stress of the whole box by part, (N_PARTS, 3, 3).

    ``sigma = -(1/V)[sum_i m v~_i v~_i + sum_{i<j} f_ij (x) r_ij]`` with no
    segment clipping (an independent code path from ``bin_ik_stress``).
    """
    st, nl = sim.state, sim.nlist
    out = np.zeros((N_PARTS, 3, 3))
    global_pair_virial(
        st.pos,
        st.vel_pred,
        st.d,
        st.P,
        st.inv_d,
        st.inv_sqrt_d,
        st.tag,
        st.frozen,
        nl.start,
        nl.idx,
        sim.L,
        st.dim,
        sim.le_offset,
        sim.le_dv,
        sim.pair_params(),
        out,
    )
    dim = st.dim
    vpec = peculiar_velocity(st.vel, st.pos, streaming)[:, :dim]
    m = st.mass * (st.frozen == 0)
    out[PART_KINETIC, :dim, :dim] = np.einsum("i,ia,ib->ab", m, vpec, vpec)
    if bonded is not None:
        bi, bj, bf = bonded(sim)
        for i, j, f in zip(np.asarray(bi), np.asarray(bj), np.asarray(bf), strict=True):
            r = minimum_image(
                st.pos[i, 0],
                st.pos[i, 1],
                st.pos[i, 2],
                st.pos[j, 0],
                st.pos[j, 1],
                st.pos[j, 2],
                sim.L,
                dim,
                sim.le_offset,
            )[:3]
            out[PART_BONDED, :dim, :dim] += np.outer(f[:dim], np.asarray(r)[:dim])
    return -out / st.box.volume


class StressSampler:
    """Post-step operation: time-averaged IK stress in bins over a region.

    Args:
        region: ``(lo, hi)`` or an object with ``lo``/``hi`` (e.g. the core);
            ``None`` = whole box.
        bins: bins per axis (default one bin = the whole region).
        period: sample every ``period`` steps.
        streaming: callable (N,3) positions -> (N,3) imposed streaming
            velocity, subtracted in the kinetic part (None = 0).
        bonded: optional callable ``bonded(sim) -> (i_rows, j_rows, f_ij)``.
        start: first step sampled (samples with ``step < start`` are skipped).
        random_virial: evaluate the random-force part (default). False leaves
            it zero and skips the pair random numbers, ~1/4 cheaper; the
            random virial has zero mean, so leaving it out is an unbiased
            variance reduction (physics.md 7), the same as
            ``total_series(include_random=False)``.
        fused_virial: for the whole box as one bin (``region=None``, one
            bin), let the engine sum the pair virial inside the force pass of
            the sampled steps (default) instead of a second pass over the
            pairs; the same forces, summed in another order (round-off).

    Attributes after a run:
        ``n_samples``; ``mean`` (n_bins, N_PARTS, 3, 3) time-averaged stress
        per bin and part; ``series`` (n_samples, N_PARTS, 3, 3) the
        whole-region stress of every sample (for statistics); ``steps``.
    """

    def __init__(
        self,
        region: object = None,
        bins: int | Sequence[int] = 1,
        period: int = 1,
        streaming: StreamingFn | None = None,
        bonded=None,
        start: int = 0,
        random_virial: bool = True,
        fused_virial: bool = True,
    ) -> None:
        from ..errors import ConfigError

        if not (isinstance(period, int | np.integer) and period >= 1):
            raise ConfigError("period", period, "an integer >= 1")
        self.random_virial = bool(random_virial)
        self.fused_virial = bool(fused_virial)
        self._fused = False
        self.region = region
        self.bins = bins
        self.period = int(period)
        self.streaming = streaming
        self.bonded = bonded
        self.start = int(start)
        self.grid: BinGrid | None = None
        self._sum: np.ndarray | None = None
        self._series: list[np.ndarray] = []
        self.steps: list[int] = []
        self.n_samples = 0

    def attach(self, sim) -> None:
        """Build the bin grid for the simulation's box."""
        self.grid = BinGrid(sim.L, sim.state.dim, self.region, self.bins)
        self._sum = np.zeros((self.grid.n_bins, N_PARTS, 3, 3))
        # exact_box: the whole box as one bin
        self._fused = self.fused_virial and self.grid.exact_box

    def wants_pair_virial(self, step: int) -> bool:
        """Whether the engine should sum the pair virial in the force pass of
        ``step``: on this sampler's steps, when it samples the whole box as one
        bin (then no second pass over the pairs is needed)."""
        return self._fused and step >= self.start and step % self.period == 0

    def __call__(self, sim) -> None:
        """Sample the stress of the current (completed) step."""
        if sim.state.step < self.start:
            return
        if self.grid is None:
            self.attach(sim)
        g = self.grid
        sums = ik_stress_sums(
            sim,
            g,
            self.streaming,
            self.bonded,
            random=self.random_virial,
            fused=self.fused_virial,
        )
        self._sum += -sums / g.bin_volume
        self._series.append(-sums.sum(axis=0) / g.volume)
        self.steps.append(sim.state.step)
        self.n_samples += 1

    def reset(self) -> None:
        """Forget all samples (e.g. after equilibration)."""
        if self._sum is not None:
            self._sum[:] = 0.0
        self._series = []
        self.steps = []
        self.n_samples = 0

    @property
    def mean(self) -> np.ndarray:
        """Time-averaged stress per bin and part, (n_bins, N_PARTS, 3, 3)."""
        if self.n_samples == 0:
            raise RuntimeError("StressSampler has no samples yet")
        return self._sum / self.n_samples

    @property
    def series(self) -> np.ndarray:
        """Whole-region stress per sample and part, (n_samples, N_PARTS, 3, 3)."""
        if self.n_samples == 0:
            return np.zeros((0, N_PARTS, 3, 3))
        return np.array(self._series)

    def total_series(self, include_random: bool = True) -> np.ndarray:
        """Whole-region total stress per sample, (n_samples, 3, 3)."""
        return total_stress(self.series, include_random)


def total_stress(parts: np.ndarray, include_random: bool = True) -> np.ndarray:
    """Sum of the parts (axis -3) of a stress array ``(..., N_PARTS, 3, 3)``.

    ``include_random=False`` leaves out the random virial (zero mean; an
    unbiased variance reduction, physics.md 7).
    """
    parts = np.asarray(parts)
    tot = parts.sum(axis=-3)
    if not include_random:
        tot = tot - parts[..., PART_RANDOM, :, :]
    return tot
