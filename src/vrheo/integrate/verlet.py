"""Modified velocity Verlet of Groot & Warren (lambda = 1), physics.md section 6.

1. ``v^{n+1/2} = v^n + dt/(2m) f^n``; predictor ``v~ = v^n + dt/m f^n``
2. ``r^{n+1} = r^n + dt v^{n+1/2}``
3. density, pressure and ``f^{n+1}(r^{n+1}, v~)`` with fresh noise
4. ``v^{n+1} = v^{n+1/2} + dt/(2m) f^{n+1}``

Frozen (wall) particles are not integrated: they keep their prescribed
velocity and translate rigidly with it (a wall at rest stays put).
"""

from __future__ import annotations

from numba import njit, prange


@njit(parallel=True, cache=True)
def kick_drift(pos, vel, vel_pred, force, mass, frozen, dt, L, dim, h2):
    """Steps 1-2 in place; wraps positions. Returns the number of particles
    that moved more than ``sqrt(h2)`` in this step (instability guard)."""
    n = pos.shape[0]
    bad = 0
    for i in prange(n):
        if frozen[i] == 0:
            c = 0.5 * dt / mass[i]
            s = 0.0
            for k in range(3):
                fk = force[i, k]
                vh = vel[i, k] + c * fk
                vel_pred[i, k] = vh + c * fk
                vel[i, k] = vh
                s += vh * vh
            if s * dt * dt > h2 or s != s:
                bad += 1
        else:
            for k in range(3):
                vel_pred[i, k] = vel[i, k]
        for k in range(dim):
            x = pos[i, k] + dt * vel[i, k]
            if x >= L[k]:
                x -= L[k]
                if x >= L[k]:
                    x -= L[k] * (x // L[k])
            elif x < 0.0:
                x += L[k]
                if x < 0.0 or x >= L[k]:
                    x -= L[k] * (x // L[k])
            pos[i, k] = x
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
