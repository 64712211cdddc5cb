"""Segment geometry of the Irving-Kirkwood stress: clipping and deposition.

docs/theory.md section 7 (clipping). The pair segment runs from ``r_i`` to
``r_i - r_ij``; ``ell^a_ij in [0, 1]`` is the fraction of it lying in bin
``Omega_a`` (clipped per axis). Segments that leave the box are tested with
their images shifted by the periodic box vectors (with the Lees-Edwards x
offset for y shifts), so a segment crossing a face counts where it physically
lies. All functions are inline Numba helpers of the stress kernels in
``measure.ik_kernels`` and of the force pass's fused region virial
(``physics.sdpd``); lengths are in the box's units, ``z`` is ignored in 2D.
"""

from __future__ import annotations

import numpy as np
from numba import njit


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

    docs/theory.md section 7 (clipping); ``z`` is ignored in 2D. Returns
    ``ell in [0, 1]``.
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
def row_deep_in_region(x, y, z, lo, hi, dim, h):
    """True when every pair segment of length < h starting at (x, y, z) lies
    inside the region [lo, hi) (its fraction is exactly 1: no clipping)."""
    if x - h < lo[0] or x + h >= hi[0]:
        return False
    if y - h < lo[1] or y + h >= hi[1]:
        return False
    return dim == 2 or (z - h >= lo[2] and z + h < hi[2])


@njit(inline="always", cache=True)
def _fraction_in(x0, y0, z0, rx, ry, rz, lo, hi, dim):
    """``segment_fraction`` of the segment ``r_i -> r_i - r_ij`` in the box
    ``[lo, hi)`` (one image, no periodic shift)."""
    return segment_fraction(
        x0, y0, z0, -rx, -ry, -rz, lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], dim
    )


@njit(cache=True, error_model="numpy", forceinline=True)
def _region_fraction_images(
    x0, y0, z0, rx, ry, rz, L, dim, le_offset, lo, hi, xa, xb, ya, yb, za, zb
):  # fmt: skip
    """``region_fraction`` of a segment that leaves the box: the sum over its
    periodic images (a function of its own, not inlined: the rare path,
    compiled once rather than into every pair loop)."""
    sy0, sy1, sz0, sz1 = _image_ranges(xa, xb, ya, yb, za, zb, False, L, dim)
    total = 0.0
    for sy in range(sy0, sy1 + 1):
        s_off = sy * le_offset
        k0, k1 = _x_image_range(xa, xb, s_off, L[0], False)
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
                total += _fraction_in(
                    x0 + shx, y0 + shy, z0 + shz, rx, ry, rz, lo, hi, dim
                )
    return total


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
        return _fraction_in(x0, y0, z0, rx, ry, rz, lo, hi, dim)
    return _region_fraction_images(
        x0, y0, z0, rx, ry, rz, L, dim, le_offset, lo, hi, xa, xb, ya, yb, za, zb
    )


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
    # segment_fraction bin by bin, with the x and z clips hoisted out of the
    # y loop (a slab grid along y clips x and z once): max and min are exact,
    # so the order of the clips leaves every fraction bitwise the same
    for iz in range(iz0, iz1 + 1):
        bz0 = lo[2] + iz * width[2]
        bz1 = lo[2] + (iz + 1) * width[2]
        for ix in range(ix0, ix1 + 1):
            bx0 = lo[0] + ix * width[0]
            bx1 = lo[0] + (ix + 1) * width[0]
            sx_in, sx_out = _clip_axis(0.0, 1.0, x0, -r[0], bx0, bx1)
            if dim == 3:
                sx_in, sx_out = _clip_axis(sx_in, sx_out, z0, -r[2], bz0, bz1)
            if sx_out <= sx_in:
                continue  # every fraction of this column is 0
            for iy in range(iy0, iy1 + 1):
                by0 = lo[1] + iy * width[1]
                by1 = lo[1] + (iy + 1) * width[1]
                s_in, s_out = _clip_axis(sx_in, sx_out, y0, -r[1], by0, by1)
                ell = max(0.0, s_out - s_in)
                if ell > 0.0:
                    a = (iz * nb[1] + iy) * nb[0] + ix
                    _add_outer(buf, a, part0, n_f, ell, F, r, dim)


@njit(inline="always", cache=True)
def _slab_axis(nb):
    """The one axis along which the grid has several bins, or -1."""
    if nb[1] == 1 and nb[2] == 1:
        return 0 if nb[0] > 1 else -1
    if nb[0] == 1 and nb[2] == 1:
        return 1
    if nb[0] == 1 and nb[1] == 1:
        return 2
    return -1


@njit(inline="always", cache=True)
def _deposit_slabs(r, box_lo, box_hi, lo, width, nb, ax, dim, F, part0, n_f, buf):
    """``deposit_segment`` on a grid of slabs (several bins along the axis
    ``ax`` only) for a segment inside the box whose extent across the slabs
    lies in the grid's cross-section; returns False (nothing deposited) when
    it does not.

    The fraction in slab k is then the 1D overlap of the segment's extent
    ``[a_0, a_1]`` along ``ax`` with the slab, over ``a_1 - a_0``: the same
    ``ell`` as the general clipping to round-off, without its per-bin clips
    (two divisions a bin) and its call into the image machinery: the common
    case of a slab profile, 20-25 % cheaper (docs/performance.md).
    """
    for k in range(dim):
        if k != ax and (box_lo[k] < lo[k] or box_hi[k] >= lo[k] + nb[k] * width[k]):
            return False
    a0 = box_lo[ax]
    a1 = box_hi[ax]
    w = width[ax]
    inv_w = 1.0 / w
    k0 = int(np.floor((a0 - lo[ax]) * inv_w))
    k1 = int(np.floor((a1 - lo[ax]) * inv_w))
    stride = 1 if ax == 0 else (nb[0] if ax == 1 else nb[0] * nb[1])
    if k0 == k1:  # one slab holds the segment: ell = 1 there
        if 0 <= k0 < nb[ax]:
            _add_outer(buf, k0 * stride, part0, n_f, 1.0, F, r, dim)
        return True
    inv_span = 1.0 / (a1 - a0)
    for k in range(max(k0, 0), min(k1, nb[ax] - 1) + 1):
        b0 = lo[ax] + k * w
        ell = (min(a1, b0 + w) - max(a0, b0)) * inv_span
        if ell > 0.0:
            _add_outer(buf, k * stride, part0, n_f, ell, F, r, dim)
    return True


@njit(cache=True, error_model="numpy", forceinline=True)
def _deposit_images(
    x0, y0, z0, r, L, dim, le_offset, lo, width, nb, F, part0, n_f, buf,
    xa, xb, ya, yb, za, zb, inside,
):  # fmt: skip
    """``deposit_segment`` over the images of a segment that spans several
    bins or leaves the box (not inlined: one compiled copy, called from
    every pair loop that deposits)."""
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
        ax = _slab_axis(nb)
        if ax >= 0:
            if _deposit_slabs(
                r, (xa, ya, za), (xb, yb, zb), lo, width, nb, ax, dim, F, part0,
                n_f, buf,
            ):  # fmt: skip
                return
        else:
            # fast path: both ends in the same bin of the grid -> ell = 1 there
            a = _single_bin(xa, xb, ya, yb, za, zb, lo, width, nb, dim)
            if a >= 0:
                _add_outer(buf, a, part0, n_f, 1.0, F, r, dim)
                return
    _deposit_images(
        x0, y0, z0, r, L, dim, le_offset, lo, width, nb, F, part0, n_f, buf,
        xa, xb, ya, yb, za, zb, inside,
    )  # fmt: skip
