"""Modified velocity Verlet of Groot & Warren, docs/theory.md section 6.

1. ``v^{n+1/2} = v^n + dt/(2m) f^n``; predictor ``v~ = v^n + lambda dt/m f^n``
   (docs/theory.md and LAMMPS use lambda = 1; vrheo defaults to lambda = 1/2,
   whose temperature error at the automatic dt is ten times smaller)
2. ``r^{n+1} = r^n + dt v^{n+1/2}``
3. density, pressure and ``f^{n+1}(r^{n+1}, v~)`` with fresh noise
4. ``v^{n+1} = v^{n+1/2} + dt/(2m) f^{n+1}``

Frozen (wall) particles are not integrated: they keep their prescribed
velocity and translate rigidly with it (a wall at rest stays put).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(inline="always", cache=True)
def _fold(x, Lk):
    if x >= Lk or x < 0.0:
        x -= Lk * np.floor(x / Lk)
        if x >= Lk:  # round-off at the upper edge
            x -= Lk
    return x


@njit(parallel=True, cache=True)
def kick_drift(
    pos, vel, vel_pred, force, mass, frozen, dt, L, dim, h2, le_offset, le_dv, lam
):
    """Steps 1-2 in place; wraps positions.

    With a Lees-Edwards box (``le_offset``, ``le_dv`` non-zero) a particle
    leaving through the top y face re-enters at the bottom shifted by
    ``-le_offset`` in x with ``v_x - le_dv`` (and the reverse at the bottom).

    Returns the number of particles that moved more than ``sqrt(h2)`` in this
    step or have a NaN velocity (instability guard; an integer, so the result
    is deterministic).
    """
    n = pos.shape[0]
    bad = 0
    for i in prange(n):
        if frozen[i] == 0:
            c = 0.5 * dt / mass[i]
            s = 0.0
            for k in range(3):
                fk = force[i, k]
                vh = vel[i, k] + c * fk
                vel_pred[i, k] = vel[i, k] + 2.0 * lam * c * fk
                vel[i, k] = vh
                s += vh * vh
            if s * dt * dt > h2 or s != s:
                bad += 1
        else:
            for k in range(3):
                vel_pred[i, k] = vel[i, k]
        y = pos[i, 1] + dt * vel[i, 1]
        x = pos[i, 0] + dt * vel[i, 0]
        if y >= L[1] or y < 0.0:
            if le_dv != 0.0 or le_offset != 0.0:
                shift = np.floor(y / L[1])  # +1 through the top
                x -= shift * le_offset
                vel[i, 0] -= shift * le_dv
                vel_pred[i, 0] -= shift * le_dv
            y = _fold(y, L[1])
        pos[i, 0] = _fold(x, L[0])
        pos[i, 1] = y
        if dim == 3:
            pos[i, 2] = _fold(pos[i, 2] + dt * vel[i, 2], L[2])
    return bad


@njit(parallel=True, cache=True)
def final_kick(vel, force, mass, frozen, dt):
    """Step 4: ``v += dt/(2m) f`` for mobile particles."""
    n = vel.shape[0]
    for i in prange(n):
        if frozen[i] == 0:
            c = 0.5 * dt / mass[i]
            vel[i, 0] += c * force[i, 0]
            vel[i, 1] += c * force[i, 1]
            vel[i, 2] += c * force[i, 2]
