"""Lees-Edwards simple shear: sliding periodic images (reference method).

docs/theory.md section 10. The periodic image above the top ``y``
face slides along ``x`` with velocity ``gamma_dot L_y``: its x offset is
``le_offset(t) = gamma_dot L_y t mod L_x``. A particle leaving through the
top face re-enters at the bottom shifted by ``-le_offset`` in x with
``v_x - gamma_dot L_y``; pairs across the face use the image offset and the
image velocity shifted by ``gamma_dot L_y`` in the density, the forces and
the stress (all handled by the engine once ``le_offset``/``le_dv`` are set).
The steady state is simple shear ``vbar = (gamma_dot (y - y_c), 0, 0)``.

Time-dependent rate (docs/theory.md section 12): with an ``amplitude``
``a(t)`` the rate is ``gamma_dot a(t)``; the image offset integrates it,
``le_offset += gamma_dot a(t_n + dt/2) L_y dt`` (exact for the piecewise
constant pulses of a step strain), and the velocity jump is
``gamma_dot a(t_{n+1}) L_y`` at the force evaluation of step ``n + 1``.

It lives in the simulation layer because it is a ``Simulation`` whose box
moves (it overrides the ``_advance_box`` hook); the flow layer below only
sees the ``le_offset`` and ``le_dv`` numbers.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from ..flow.fields import LinearFlow
from .simulation import Simulation


class LeesEdwardsSimulation(Simulation):
    """A ``Simulation`` with Lees-Edwards sliding boundaries at rate ``gamma_dot``.

    Args:
        state, fluid: as for ``Simulation``.
        gamma_dot: shear rate [1/time] (flow x, gradient y).
        add_profile: add the linear profile ``gamma_dot (y - L_y/2)`` to the
            initial velocities (start in the steady state).
        amplitude: optional ``a(t)`` (a callable of the time): the rate is
            ``gamma_dot a(t)`` (None: constant ``gamma_dot``).
        **kwargs: passed to ``Simulation`` (dt, seed, skin, ...); ``v_flow``
            defaults to ``|gamma_dot| L_y / 2``.
    """

    SLIDING_Y_FACES = True

    def __init__(
        self,
        state,
        fluid,
        gamma_dot: float,
        add_profile: bool = True,
        amplitude=None,
        **kwargs,
    ) -> None:
        if not math.isfinite(gamma_dot):
            raise ConfigError("gamma_dot", gamma_dot, "a finite shear rate")
        L_y = state.box.L3[1]
        kwargs.setdefault("v_flow", abs(gamma_dot) * L_y / 2.0)
        super().__init__(state, fluid, **kwargs)
        self.gamma_dot = float(gamma_dot)
        self.amplitude = amplitude
        self.le_offset = 0.0
        self.le_dv = self.rate(self.state.time) * float(self.L[1])
        self.y_centre = 0.5 * float(self.L[1])
        if add_profile:
            mob = self.state.frozen == 0
            self.state.vel[mob] += self.streaming_velocity(self.state.pos[mob])
        self.invalidate_forces()

    def rate(self, t: float) -> float:
        """Shear rate at time ``t``: ``gamma_dot a(t)`` (``gamma_dot`` if steady)."""
        if self.amplitude is None:
            return self.gamma_dot
        return self.gamma_dot * float(self.amplitude(t))

    def streaming_velocity(self, pos: np.ndarray) -> np.ndarray:
        """Imposed field ``(gamma_dot(t) (y - L_y/2), 0, 0)`` at positions (N,3)."""
        out = np.zeros((pos.shape[0], 3))
        out[:, 0] = self.rate(self.state.time) * (pos[:, 1] - self.y_centre)
        return out

    def unit_profile(self) -> LinearFlow:
        """The profile at full amplitude, ``(gamma_dot (y - L_y/2), 0, 0)``."""
        G = np.zeros((3, 3))
        G[0, 1] = self.gamma_dot
        xc = np.array([0.0, self.y_centre, 0.0])
        return LinearFlow(G, x_c=xc, dim=self.state.dim)

    @property
    def velocity_gradient(self) -> np.ndarray:
        """Imposed ``L`` (3,3) now: ``L_xy = gamma_dot(t)``."""
        L = np.zeros((3, 3))
        L[0, 1] = self.rate(self.state.time)
        return L

    def _advance_box(self, dt: float) -> None:
        """Slide the top image: ``le_offset += gamma_dot L_y dt (mod L_x)``
        (the rate at mid-step for a time-dependent rate)."""
        Lx = float(self.L[0])
        if self.amplitude is None:
            shift = self.le_dv * dt
        else:
            t = self.state.time  # already t_{n+1}
            shift = self.rate(t - 0.5 * dt) * float(self.L[1]) * dt
            self.le_dv = self.rate(t) * float(self.L[1])
        off = math.fmod(self.le_offset + shift, Lx)
        if off < 0.0:
            off += Lx
        self.le_offset = off
