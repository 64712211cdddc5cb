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

from ..neighbors.verlet import listed_neighbour, minimum_image
from ..smoothing.lucy import lucy_w_clipped
from .eos import tait_pressure
from .pair_buffers import add_chunks, finish_forces
from .sdpd_pair import pair_force_total, pair_row, pair_separation, sdpd_pair
from .sdpd_virial import (
    forces_grid,
    forces_grid_total,
    forces_region,
    forces_total,
    forces_whole_box,
)


@njit(parallel=True, cache=True)
def compute_density(
    pos, mass, start, nbrs, colour_start, colour_blocks, block_start,
    block_particles, scatter_d, L, dim, le_offset, h2, inv_h, w0, inv_rho0, B,
    pb, rho_min, rho_max, d, p, P, inv_d, inv_sqrt_d,
):  # fmt: skip
    """Number density by summation (self term included), Tait pressure.

    ``d_i = sum_j W(r_ij)`` over the half list ``start, nbrs``: each pair adds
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
                f_far = nbrs[1][i]
                for k in range(start[i], start[i + 1]):
                    j, f_far = listed_neighbour(i, k, nbrs[0], nbrs[2], f_far)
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
        add_chunks(scatter_d, d)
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
def _row_plain(
    i, dim, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, L,
    le_offset, le_dv, pp, force,
):  # fmt: skip
    """Row ``i`` of ``compute_sdpd_forces``: the pairs listed with ``i``, each
    added to ``i`` and subtracted from ``j`` (f_ji = -f_ij); ``dim`` a literal
    2 or 3 (so each dimension compiles to its own loop)."""
    use_perp = pp.a > 0.0
    h2 = pp.h2
    fx = fy = fz = 0.0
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
    force[i, 0] += fx
    force[i, 1] += fy
    force[i, 2] += fz


@njit(parallel=True, cache=True)
def _forces_plain(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """``compute_sdpd_forces`` without a virial (mode 0, most steps)."""
    private = scatter_f.shape[0] > 0
    force[:] = 0.0
    scatter_f[:] = 0.0
    for c in range(colour_start.shape[0] - 1):
        for t in prange(colour_start[c], colour_start[c + 1]):
            b = colour_blocks[t]
            acc = scatter_f[b] if private else force
            # the rows stay in the parallel loop's body (in every force
            # kernel): moved to a serial per-block function, even one LLVM
            # inlines, they compiled 2-3x faster but ran 10-16 % slower here
            # and 40-60 % slower in the grid modes (docs/performance.md)
            for s in range(block_start[b], block_start[b + 1]):
                i = block_particles[s]
                if dim == 2:
                    _row_plain(
                        i, 2, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen,
                        start, nbrs, L, le_offset, le_dv, pp, acc,
                    )  # fmt: skip
                else:
                    _row_plain(
                        i, 3, pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen,
                        start, nbrs, L, le_offset, le_dv, pp, acc,
                    )  # fmt: skip
    finish_forces(scatter_f, force, frozen)


#: the force pass of each virial mode, indexed by ``want_virial``
_FORCE_KERNELS = (
    _forces_plain,
    forces_whole_box,
    forces_total,
    forces_region,
    forces_grid,
    forces_grid_total,
)


def compute_sdpd_forces(
    pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs, colour_start,
    colour_blocks, block_start, block_particles, scatter_f, L, dim, le_offset,
    le_dv, pp, force, want_virial, virial, lo, hi, width, nb, bin_buf,
):  # fmt: skip
    """SDPD pair forces on every mobile particle (each pair once, both ends).

    One compiled kernel per virial mode (``_FORCE_KERNELS``; the modes 1-4
    in ``physics.sdpd_virial``), each compiled the first time a run asks for
    its mode: the virial code of the modes a run does not use is neither
    compiled nor in its hot loop.

    Args:
        pos, vel: (N,3) positions and the velocities that enter f^D
            (the predictor of the modified velocity Verlet).
        d, P: number density and p/d^2 of each particle; inv_d, inv_sqrt_d:
            1/d and 1/sqrt(d) (written by ``compute_density``).
        tag: stable particle ids (keys of the pair random numbers).
        frozen: 1 for wall particles (their force is left at zero).
        start, nbrs: CSR half Verlet list (``j > i``;
            ``neighbors.verlet.NeighborList.nbrs``).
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
            the virial row of its block, wall-wall pairs left out: 0 none; 1
            by part, ``virial`` (n_blocks, 27); 2 the total and its random
            part, (n_blocks, 18); 3 by part for the region ``[lo, hi)``, each pair weighted by
            its segment fraction, (n_blocks, 27); 4 by part and bin of the grid
            of ``nb`` bins of edges ``width`` from ``lo`` into ``bin_buf``
            (n_blocks, n_bins, 3, 3, 3); 5 as 4 and the whole box's total
            and random part into ``virial`` (n_blocks, 18); the caller sums the blocks in
            order (layouts:
            ``physics.sdpd_virial``) [force length].
    """
    _FORCE_KERNELS[want_virial](
        pos, vel, d, P, inv_d, inv_sqrt_d, tag, frozen, start, nbrs,
        colour_start, colour_blocks, block_start, block_particles, scatter_f, L,
        dim, le_offset, le_dv, pp, force, virial, lo, hi, width, nb, bin_buf,
    )  # fmt: skip
