"""Chain-aware velocity imposition: reset whole chains at their centre of mass.

docs/theory.md section 8 ("Chains in the shell"). The bead-wise reset of
``flow.imposition`` gives every bead of Omega_bc the target velocity at its own
position, ``v_i <- v_bar(r_i) + delta v_i``. A chain in the shell then moves
affinely with the target field at every reset: its internal (relative)
velocities are overwritten, so it is stretched and rotated as an affine
material line and never relaxes there. Chains that diffuse from the shell into
the core carry that extra deformation, and the core stress of a melt comes out
too high.

The centre-of-mass reset imposes the target on each chain as a whole. For a
chain ``c`` of beads ``i in c`` (masses ``m_i``, ``M_c = sum m_i``) whose centre
``R_c`` (of the unwrapped beads, wrapped into the box) lies in Omega_bc,

.. math::
    \\mathbf v_i \\leftarrow \\mathbf v_i - \\mathbf V_c
        + \\bar{\\mathbf v}(\\mathbf R_c) + \\delta\\mathbf V_c, \\qquad
    \\delta\\mathbf V_c \\sim N(0, k_BT/M_c\\,\\mathbf I_D),

with ``V_c = sum m_i v_i / M_c``. So ``<V_c> = v_bar(R_c)`` with the chain's
equilibrium centre-of-mass fluctuation, and the velocities of the beads relative
to their centre, which carry the chain's stretch and rotation, are kept. The
SDPD pair forces thermostat them as everywhere else. Beads of chains whose
centre is outside Omega_bc are left alone; single particles (the solvent of a
solution) get the bead-wise reset. The Gaussian of chain ``c`` comes from
``vrheo.rng.particle_gaussians`` keyed on its first bead's tag (a tag that the
bead-wise reset does not use in this mode): reproducible and independent of
array order and threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..neighbors.verlet import minimum_image


@njit(cache=True)
def chain_centres(pos, vel, mass, index_of_tag, chain_tags, L, dim, com, vcom, mtot):
    """Centres of mass, centre-of-mass velocities and masses of chains.

    Args:
        pos, vel: (N, 3) positions (in the box) and velocities. mass: (N,).
        index_of_tag: (N_tags,) rows of tags. chain_tags: (n_chains, N_chain)
            int64 tags in chain order (bonded neighbours are consecutive).
        L: (3,) box lengths. dim: 2 or 3.
        com: (n_chains, 3) out, mass-weighted centre of the beads unwrapped
            along the chain by minimum-image bond vectors, wrapped into
            ``[0, L)`` [length].
        vcom: (n_chains, 3) out, ``V_c = sum m_i v_i / M_c`` [length/time].
        mtot: (n_chains,) out, ``M_c`` [mass].
    """
    for c in range(chain_tags.shape[0]):
        i0 = index_of_tag[chain_tags[c, 0]]
        prev = i0
        ux = 0.0
        uy = 0.0
        uz = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        px = 0.0
        py = 0.0
        pz = 0.0
        m = 0.0
        for s in range(chain_tags.shape[1]):
            i = index_of_tag[chain_tags[c, s]]
            if s > 0:
                dx, dy, dz, _ = minimum_image(
                    pos[i, 0], pos[i, 1], pos[i, 2],
                    pos[prev, 0], pos[prev, 1], pos[prev, 2], L, dim, 0.0,
                )  # fmt: skip
                ux += dx
                uy += dy
                uz += dz
            mi = mass[i]
            sx += mi * ux
            sy += mi * uy
            sz += mi * uz
            px += mi * vel[i, 0]
            py += mi * vel[i, 1]
            pz += mi * vel[i, 2]
            m += mi
            prev = i
        com[c, 0] = pos[i0, 0] + sx / m
        com[c, 1] = pos[i0, 1] + sy / m
        com[c, 2] = pos[i0, 2] + sz / m
        for a in range(dim):
            com[c, a] -= L[a] * np.floor(com[c, a] / L[a])
        vcom[c, 0] = px / m
        vcom[c, 1] = py / m
        vcom[c, 2] = pz / m
        mtot[c] = m


def reset_chain_velocities(
    vel: np.ndarray,
    rows: np.ndarray,
    vcom: np.ndarray,
    target: np.ndarray,
    dim: int,
) -> None:
    """``v_i += target_c - V_c`` for every bead ``i`` of each chain.

    Args:
        vel: (N, 3) velocities, changed in place.
        rows: (n, N_chain) bead rows of the chains to reset (distinct rows).
        vcom: (n, 3) their centre-of-mass velocities.
        target: (n, 3) their new centre-of-mass velocities
            ``v_bar(R_c) + delta V_c``.
        dim: 2 or 3 (the third component of 2D chains is untouched).
    """
    shift = target[:, :dim] - vcom[:, :dim]
    vel[rows, :dim] += shift[:, None, :]
