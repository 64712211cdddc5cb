"""FENE bond kernels (docs/theory.md section 9).

Potential and force of a finitely extensible non-linear elastic (FENE) bond
between particles ``i`` and ``j``, ``r_ij = r_i - r_j`` (minimum image)::

    U(r)  = -1/2 k lambda^2 ln[1 - (r/lambda)^2]          (r < lambda)
    f_i   = -k r_ij / (1 - r^2/lambda^2) = -f_j          (force on i due to j)

``k`` [energy/length^2] is the spring constant, ``lambda`` [length] the maximum
bond length (defaults in ``vrheo.polymers``: ``k = 25 kT/lambda^2``,
``lambda = 1.5 h``). ``r >= lambda`` is unphysical (infinite energy): the
kernels never evaluate it and return the index of the first such bond as a
status instead, so that Python raises ``SimulationUnstable``.

Bond tables are given in tag space, ``bonds[b] = (tag_a, tag_b)`` int64, and
mapped to the current rows with ``index_of_tag`` at every call, because the
engine re-sorts the particle arrays whenever it rebuilds the neighbour list.
The loops over bonds are serial, in bond order, so the accumulated forces are
bitwise deterministic whatever the thread count.

Kernel module: imports only numpy, numba and other kernel modules.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..neighbors.verlet import minimum_image

#: status of a kernel that met no over-stretched bond
BONDS_OK = -1


@njit(inline="always", cache=True)
def fene_force_factor(r2, k, lam2):
    """Scalar ``phi = k / (1 - r^2/lambda^2)`` with ``f_i = -phi r_ij``.

    Args:
        r2: squared bond length [length^2], must be < ``lam2``.
        k: spring constant [energy/length^2]. lam2: ``lambda^2`` [length^2].
    """
    return k / (1.0 - r2 / lam2)


@njit(inline="always", cache=True)
def fene_energy(r2, k, lam2):
    """``U = -1/2 k lambda^2 ln(1 - r^2/lambda^2)`` [energy] for ``r2 < lam2``."""
    return -0.5 * k * lam2 * np.log(1.0 - r2 / lam2)


@njit(inline="always", cache=True)
def _bond_vector(b, pos, index_of_tag, bonds, L, dim, le_offset):
    """Rows ``(i, j)`` of bond ``b`` and its minimum-image ``r_ij``, ``r^2``."""
    i = index_of_tag[bonds[b, 0]]
    j = index_of_tag[bonds[b, 1]]
    rx, ry, rz, _ = minimum_image(
        pos[i, 0],
        pos[i, 1],
        pos[i, 2],
        pos[j, 0],
        pos[j, 1],
        pos[j, 2],
        L,
        dim,
        le_offset,
    )
    return i, j, rx, ry, rz, rx * rx + ry * ry + rz * rz


@njit(cache=True)
def add_fene_forces(pos, index_of_tag, bonds, k, lam2, L, dim, le_offset, force):
    """Add the FENE bond forces to ``force`` and return (status, energy).

    Args:
        pos: (N,3) positions [length] inside the box.
        index_of_tag: (N_tags,) int64 current row of each tag.
        bonds: (M,2) int64 bonded tag pairs.
        k: spring constant [energy/length^2]; lam2: ``lambda_max^2``.
        L: (3,) box lengths; dim: 2 or 3; le_offset: Lees-Edwards x offset.
        force: (N,3) forces [force], accumulated in place (serial, in bond
            order: deterministic).

    Returns:
        ``(status, energy)``: status ``BONDS_OK`` (-1) or the index of the
        first bond with ``r >= lambda`` (no force added from that bond on);
        energy = sum of ``U`` over the bonds evaluated [energy].
    """
    energy = 0.0
    for b in range(bonds.shape[0]):
        i, j, rx, ry, rz, r2 = _bond_vector(
            b, pos, index_of_tag, bonds, L, dim, le_offset
        )
        if not r2 < lam2:  # also catches NaN
            return b, energy
        phi = fene_force_factor(r2, k, lam2)
        energy += fene_energy(r2, k, lam2)
        force[i, 0] -= phi * rx
        force[i, 1] -= phi * ry
        force[i, 2] -= phi * rz
        force[j, 0] += phi * rx
        force[j, 1] += phi * ry
        force[j, 2] += phi * rz
    return BONDS_OK, energy


@njit(cache=True)
def fene_pair_forces(
    pos, index_of_tag, bonds, k, lam2, L, dim, le_offset, i_rows, j_rows, f_ij
):
    """Per-bond force vectors, for the Irving-Kirkwood stress (docs/theory.md section 7).

    Fills ``i_rows[b]``, ``j_rows[b]`` (current rows of the bond's particles)
    and ``f_ij[b]`` (force on ``i`` due to ``j``, ``-phi r_ij`` [force]) for
    every bond ``b``; the bond virial is ``f_ij (x) r_ij``.

    Returns:
        status ``BONDS_OK`` (-1) or the index of the first over-stretched bond.
    """
    for b in range(bonds.shape[0]):
        i, j, rx, ry, rz, r2 = _bond_vector(
            b, pos, index_of_tag, bonds, L, dim, le_offset
        )
        if not r2 < lam2:  # also catches NaN
            return b
        phi = fene_force_factor(r2, k, lam2)
        i_rows[b] = i
        j_rows[b] = j
        f_ij[b, 0] = -phi * rx
        f_ij[b, 1] = -phi * ry
        f_ij[b, 2] = -phi * rz
    return BONDS_OK


@njit(cache=True)
def bond_vectors(pos, index_of_tag, bonds, L, dim, le_offset, out):
    """Minimum-image bond vectors ``r_a - r_b`` of ``bonds`` (M,2) into ``out``."""
    for b in range(bonds.shape[0]):
        _, _, rx, ry, rz, _ = _bond_vector(
            b, pos, index_of_tag, bonds, L, dim, le_offset
        )
        out[b, 0] = rx
        out[b, 1] = ry
        out[b, 2] = rz
