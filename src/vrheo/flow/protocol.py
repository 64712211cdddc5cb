"""Time-dependent targets: the rheometric protocols (docs/theory.md section 12).

A protocol multiplies the steady target of the flow table by a scalar
amplitude ``a(t)``:

.. math::
    \\bar{\\mathbf v}(\\mathbf x, t) = a(t)\\,[\\mathbf v_c + \\mathbf L_0
    (\\mathbf x - \\mathbf x_c)],\\qquad \\mathbf L(t) = a(t)\\,\\mathbf L_0,

for the preset families, user fields and nodal velocities alike, so the rate
of the flow table (``gamma_dot``, ``epsilon_dot``) is the rate at full
amplitude and the protocol its time dependence. The accumulated strain is
``gamma(t) = r_0 A(t)`` with ``A(t) = int_0^t a(s) ds`` and ``r_0`` the main
rate of the flow table.

* ``steady``: ``a = 1`` (vrheo's default; no wrapper is built, so steady runs
  are unchanged);
* ``startup``: from rest, ``a = 0`` up to ``t_start`` (default 0) and 1 after;
* ``cessation``: steady (starting in the steady state), ``a = 0`` for
  ``t > t_stop``;
* ``step``: a pulse ``a = gamma_0 / (r_0 tau_p)`` for ``0 < t - t_start <=
  tau_p``, 0 otherwise: a strain ``gamma_0`` applied in ``tau_p``;
* ``oscillatory``: ``a = s cos(omega t)``, so ``gamma(t) = gamma_0
  sin(omega t)`` with ``gamma_0 = s r_0 / omega``;
* ``creep``: ``a`` set at every sample by :class:`CreepController`, an
  integral controller on the measured shear stress.

The target is evaluated at the time of the operation that reads it (the
shell imposition, the stress sampler's streaming velocity, the homogeneous
drive): :class:`ClockedField` reads the simulation's clock.

Boundary driving reaches the core by momentum diffusion. :class:`HomogeneousDrive`
is the remedy for fast protocols: after step ``n`` it adds the change of the
target, ``[a(t_{n+1}) - a(t_n)] v_0(x_i)``, to every particle of the driven
region (a body force ``rho d v_bar/dt``), so that step ``n + 1`` runs with
``v_bar(x, t_{n+1})`` without waiting for diffusion.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import ConfigError
from .fields import LinearFlow, VelocityField

if TYPE_CHECKING:
    from ..operations import SimulationView

Clock = Callable[[], float]


class Amplitude:
    """Base class: the amplitude ``a(t)`` of a protocol and its integral."""

    kind = "steady"

    def __call__(self, t: float) -> float:
        """``a(t)`` [1]."""
        return 1.0

    def integral(self, t: float) -> float:
        """``A(t) = int_0^t a(s) ds`` [time]."""
        return t

    @property
    def initial(self) -> float:
        """``a(0)``: the amplitude of the initial velocities."""
        return self(0.0)

    @property
    def maximum(self) -> float:
        """``max |a(t)|`` (sets the largest flow speed: dt, skin, Mach)."""
        return 1.0


class StartUp(Amplitude):
    """``a = 0`` at ``t <= t_start``, 1 after: the flow switched on from rest
    (after a rest of ``t_start``, e.g. for chains to relax)."""

    kind = "startup"

    def __init__(self, t_start: float = 0.0) -> None:
        if not (math.isfinite(t_start) and t_start >= 0):
            raise ConfigError("protocol.t_start", t_start, "a time >= 0")
        self.t_start = float(t_start)

    def __call__(self, t: float) -> float:
        return 1.0 if t > self.t_start else 0.0

    def integral(self, t: float) -> float:
        return max(t - self.t_start, 0.0)

    @property
    def initial(self) -> float:
        return 0.0


class Cessation(Amplitude):
    """``a = 1`` up to ``t_stop``, 0 after (the run starts in the steady state)."""

    kind = "cessation"

    def __init__(self, t_stop: float) -> None:
        if not (math.isfinite(t_stop) and t_stop > 0):
            raise ConfigError("protocol.t_stop", t_stop, "a time > 0")
        self.t_stop = float(t_stop)

    def __call__(self, t: float) -> float:
        return 1.0 if t <= self.t_stop else 0.0

    def integral(self, t: float) -> float:
        return min(max(t, 0.0), self.t_stop)


class StepPulse(Amplitude):
    """``a = level`` for ``t_start < t <= t_start + pulse``, 0 otherwise (a
    step strain after a rest of ``t_start``)."""

    kind = "step"

    def __init__(self, level: float, pulse: float, t_start: float = 0.0) -> None:
        if not (math.isfinite(level) and level != 0):
            raise ConfigError("protocol.strain", level, "a strain != 0")
        if not (math.isfinite(pulse) and pulse > 0):
            raise ConfigError("protocol.pulse", pulse, "a duration > 0")
        if not (math.isfinite(t_start) and t_start >= 0):
            raise ConfigError("protocol.t_start", t_start, "a time >= 0")
        self.level = float(level)
        self.pulse = float(pulse)
        self.t_start = float(t_start)
        # comparisons on the accumulated clock: allow its round-off
        self._eps = 1e-9 * (self.pulse + self.t_start)

    def __call__(self, t: float) -> float:
        s = t - self.t_start
        return self.level if self._eps < s <= self.pulse + self._eps else 0.0

    def integral(self, t: float) -> float:
        return self.level * min(max(t - self.t_start, 0.0), self.pulse)

    @property
    def initial(self) -> float:
        return 0.0

    @property
    def maximum(self) -> float:
        return abs(self.level)


class Oscillation(Amplitude):
    """``a = scale cos(omega t)``: strain ``(scale r_0/omega) sin(omega t)``."""

    kind = "oscillatory"

    def __init__(self, omega: float, scale: float = 1.0) -> None:
        if not (math.isfinite(omega) and omega > 0):
            raise ConfigError("protocol.omega", omega, "an angular frequency > 0")
        if not (math.isfinite(scale) and scale != 0):
            raise ConfigError("protocol.strain_amplitude", scale, "a value != 0")
        self.omega = float(omega)
        self.scale = float(scale)

    def __call__(self, t: float) -> float:
        return self.scale * math.cos(self.omega * t)

    def integral(self, t: float) -> float:
        return self.scale * math.sin(self.omega * t) / self.omega

    @property
    def maximum(self) -> float:
        return abs(self.scale)


class Controlled(Amplitude):
    """An amplitude set from outside (by :class:`CreepController`)."""

    kind = "creep"

    def __init__(self, value: float = 1.0, bound: float = 4.0) -> None:
        self.value = float(value)
        self.bound = float(bound)
        self.accumulated = 0.0  # int_0^t a ds, kept by the controller

    def __call__(self, t: float) -> float:
        return self.value

    def integral(self, t: float) -> float:
        return self.accumulated

    @property
    def maximum(self) -> float:
        return self.bound


class ClockedField(VelocityField):
    """``a(t) v_0(x)``: a steady field times the protocol's amplitude, at the
    time of the clock (``bind`` sets it; before that ``t = 0``)."""

    def __init__(self, base: VelocityField, amplitude: Amplitude) -> None:
        self.base = base
        self.amplitude = amplitude
        self.dim = base.dim
        self.clock: Clock = _zero

    def bind(self, clock: Clock) -> None:
        """Read the time from ``clock()`` (e.g. ``lambda: sim.state.time``)."""
        self.clock = clock

    def evaluate(self, pos: np.ndarray) -> np.ndarray:
        a = self.amplitude(self.clock())
        return a * self.base.evaluate(pos)

    @property
    def gradient(self) -> np.ndarray:
        """``a(t) L_0`` (linear base fields only: a nonlinear field has no
        single gradient)."""
        if not isinstance(self.base, LinearFlow):
            raise AttributeError(f"{type(self.base).__name__} has no uniform gradient")
        return self.amplitude(self.clock()) * np.asarray(self.base.gradient)


def _zero() -> float:
    return 0.0


@njit(cache=True)
def add_linear_drive(pos, vel, frozen, lo, hi, G, xc, vc, da, dim):
    """``v_i += da [v_c + G (x_i - x_c)]`` for the mobile particles inside the
    box ``[lo, hi)`` (per axis < dim)."""
    for i in range(pos.shape[0]):
        if frozen[i] != 0:
            continue
        inside = True
        for a in range(dim):
            if pos[i, a] < lo[a] or pos[i, a] >= hi[a]:
                inside = False
        if not inside:
            continue
        for a in range(dim):
            v = vc[a]
            for b in range(dim):
                v += G[a, b] * (pos[i, b] - xc[b])
            vel[i, a] += da * v


class HomogeneousDrive:
    """Post-step updater: after step ``n``, ``v_i += [a(t_{n+1}) - a(t_n)]
    v_0(x_i)`` for the mobile particles of the driven box ``[lo, hi)`` (None:
    all particles), so that step ``n + 1`` runs with its own target.

    A linear ``v_0`` (a ``LinearFlow``: the presets, the Lees-Edwards profile)
    is added by one compiled pass; any other field is evaluated on the driven
    rows. It runs before the shell imposition (both are updaters; it is added
    first), so the imposition then resets the shell to the new target.
    """

    category = "updater"
    period = 1

    def __init__(
        self,
        base: Callable[[np.ndarray], np.ndarray],
        amplitude: Amplitude,
        box: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.base = base
        self.amplitude = amplitude
        self.box = box
        self.last = amplitude.initial

    def __call__(self, sim: SimulationView) -> None:
        st = sim.state
        # the velocities set now drive the next step, whose forces (and
        # stress) belong to t + dt: give them that step's target (a lag of
        # one step would be a phase error omega dt in an oscillation)
        a = self.amplitude(st.time + sim.dt)
        da = a - self.last
        self.last = a
        if da == 0.0:
            return
        D = st.dim
        lo, hi = self.box if self.box is not None else (np.zeros(3), sim.L)
        base = self.base
        if isinstance(base, LinearFlow):
            add_linear_drive(
                st.pos, st.vel, st.frozen, lo, hi, base.L, base.x_c, base.v_c, da, D
            )
            return
        inside = np.all((st.pos[:, :D] >= lo[:D]) & (st.pos[:, :D] < hi[:D]), axis=1)
        idx = np.flatnonzero(inside & (st.frozen == 0))
        st.vel[idx, :D] += da * np.asarray(base(st.pos[idx]))[:, :D]

    def state_dict(self) -> dict[str, np.ndarray]:
        """The last amplitude applied (exact restart)."""
        return {"protocol/drive_last": np.array([self.last])}

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.last = float(np.asarray(d["protocol/drive_last"])[0])


class CreepController:
    """Post-step updater holding the shear stress at ``sigma_0`` (creep).

    Every ``period`` steps (the sampling period) it reads the latest sampled
    shear stress ``sigma`` of the measured region and updates, with
    ``dt_s = period dt``,

    .. math::
        s \\leftarrow s + \\frac{dt_s}{\\tau_f}(\\sigma - s),\\qquad
        a \\leftarrow a + \\frac{dt_s}{\\tau_c}\\,\\frac{\\sigma_0 - s}{\\sigma_0},

    an integral controller on the low-pass filtered stress ``s``. For a fluid
    that answers ``sigma = k sigma_0 a`` it is a critically damped
    second-order loop at ``k = 1`` with ``tau_f = tau_c/4`` (double pole at
    ``-2/tau_c``; within 2 % of the set point after about ``3 tau_c``). The
    imposed rate is ``a r_0``: ``r_0 = sigma_0/eta_guess`` is the flow
    table's rate, so ``a = 1`` when the guess is right.
    """

    category = "updater"

    def __init__(
        self,
        amplitude: Controlled,
        read_stress: Callable[[], float],
        sigma_0: float,
        response_time: float,
        period: int,
    ) -> None:
        if not (math.isfinite(sigma_0) and sigma_0 != 0):
            raise ConfigError("protocol.stress", sigma_0, "a shear stress != 0")
        if not (math.isfinite(response_time) and response_time > 0):
            raise ConfigError("protocol.response_time", response_time, "a time > 0")
        self.amplitude = amplitude
        self.read_stress = read_stress
        self.sigma_0 = float(sigma_0)
        self.tau_c = float(response_time)
        self.tau_f = 0.25 * self.tau_c
        self.period = int(period)
        self.filtered = float(sigma_0)
        self.last_time = 0.0

    def __call__(self, sim: SimulationView) -> None:
        t = sim.state.time
        amp = self.amplitude
        amp.accumulated += amp.value * (t - self.last_time)
        dt_s = t - self.last_time
        self.last_time = t
        sigma = float(self.read_stress())
        if not math.isfinite(sigma):
            return
        self.filtered += min(dt_s / self.tau_f, 1.0) * (sigma - self.filtered)
        a = (
            amp.value
            + dt_s / self.tau_c * (self.sigma_0 - self.filtered) / self.sigma_0
        )
        amp.value = float(min(max(a, -amp.bound), amp.bound))

    def state_dict(self) -> dict[str, np.ndarray]:
        """Controller state (exact restart)."""
        amp = self.amplitude
        return {
            "protocol/creep": np.array(
                [amp.value, amp.accumulated, self.filtered, self.last_time]
            )
        }

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        v = np.asarray(d["protocol/creep"], dtype=np.float64)
        self.amplitude.value, self.amplitude.accumulated = float(v[0]), float(v[1])
        self.filtered, self.last_time = float(v[2]), float(v[3])
