"""A velocity gradient set from outside, segment by segment: the target of a
micro cell coupled to a continuum solver (docs/theory.md section 13).

A continuum solver hands the micro cell a new gradient at every macro step.
:class:`GradientSchedule` is the linear target

.. math::
    \\bar{\\mathbf v}(\\mathbf x, t) = \\mathbf v_c + \\mathbf L(t)\\,
    (\\mathbf x - \\mathbf x_c),

with ``L(t)`` piecewise linear in time: each call of :meth:`GradientSchedule.set`
starts a segment at the current time ``t_0`` that either jumps to the new
gradient at once (``ramp = 0``) or ramps linearly from the gradient in force
to the new one over ``ramp`` (the macro gradient interpolated across the
macro step), and holds it after. Like ``ClockedField``, it reads the
simulation's clock, so the shell imposition and the stress sampler's
streaming velocity both follow ``L(t)``.

:class:`ScheduleDrive` is the homogeneous drive of a schedule: after step
``n`` it adds ``[L(t_{n+1}) - L(t_n)] (x_i - x_c)`` to the velocity of every
mobile particle of the driven box, the affine velocity change of a
homogeneous deformation, so that the core follows a new gradient without
waiting for momentum to diffuse in from the shell.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError
from .fields import VelocityField
from .protocol import Clock, _zero, add_linear_drive

if TYPE_CHECKING:
    from ..operations import SimulationView


def as_gradient(L: object, dim: int, key: str = "L") -> np.ndarray:
    """A finite (D, D) (or (3, 3), zero third row and column in 2D) gradient
    as a (3, 3) array; anything else raises ``ConfigError`` naming ``key``."""
    a = np.asarray(L, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] not in (dim, 3):
        raise ConfigError(key, list(a.shape), f"a ({dim}, {dim}) velocity gradient")
    if not np.all(np.isfinite(a)):
        raise ConfigError(key, a.tolist(), "finite entries")
    out = np.zeros((3, 3))
    n = a.shape[0]
    out[:n, :n] = a
    if dim == 2 and (np.any(out[2, :] != 0) or np.any(out[:, 2] != 0)):
        raise ConfigError(key, a.tolist(), "zero third row and column in 2D")
    return out


class GradientSchedule(VelocityField):
    """``v_c + L(t) (x - x_c)`` with ``L(t)`` set segment by segment.

    Args:
        x_c: centre [length], D or 3 numbers (the core centre).
        dim: 2 or 3.
        L: the initial gradient [1/time] (default zero).
        v_c: velocity at ``x_c`` [length/time] (default zero).
    """

    def __init__(
        self,
        x_c: np.ndarray,
        dim: int,
        L: np.ndarray | None = None,
        v_c: np.ndarray | None = None,
    ) -> None:
        self.dim = int(dim)
        self.x_c = np.zeros(3)
        self.x_c[: self.dim] = np.asarray(x_c, dtype=np.float64)[: self.dim]
        self.v_c = np.zeros(3)
        if v_c is not None:
            self.v_c[: self.dim] = np.asarray(v_c, dtype=np.float64)[: self.dim]
        L0 = np.zeros((3, 3)) if L is None else as_gradient(L, self.dim)
        self.L_from = L0.copy()
        self.L_to = L0.copy()
        self.t0 = 0.0
        self.ramp = 0.0
        self.clock: Clock = _zero

    def bind(self, clock: Clock) -> None:
        """Read the time from ``clock()`` (e.g. ``lambda: sim.state.time``)."""
        self.clock = clock

    def at(self, t: float) -> np.ndarray:
        """``L(t)``, (3, 3) [1/time]."""
        if self.ramp <= 0.0 or t >= self.t0 + self.ramp:
            return self.L_to
        s = max(0.0, (t - self.t0) / self.ramp)
        return self.L_from + s * (self.L_to - self.L_from)

    def set(self, L: object, ramp: float = 0.0) -> None:
        """Start a segment now: go to ``L`` at once (``ramp = 0``) or linearly
        from the gradient in force over ``ramp`` [time], then hold it."""
        target = as_gradient(L, self.dim)
        if not (np.isfinite(ramp) and ramp >= 0.0):
            raise ConfigError("ramp", ramp, "a duration >= 0")
        t = self.clock()
        self.L_from = self.at(t).copy()
        self.L_to = target
        self.t0 = float(t)
        self.ramp = float(ramp)

    def evaluate(self, pos: np.ndarray) -> np.ndarray:
        """``v_c + (x - x_c) L(t)^T`` for (N, 3) positions."""
        L = self.at(self.clock())
        return self.v_c[None, :] + (pos - self.x_c[None, :]) @ L.T

    @property
    def gradient(self) -> np.ndarray:
        """``L`` now, as a (D, D) array [1/time]."""
        D = self.dim
        return self.at(self.clock())[:D, :D].copy()

    def state_dict(self) -> dict[str, np.ndarray]:
        """The segment in force (exact restart)."""
        return {
            "schedule/L_from": self.L_from.copy(),
            "schedule/L_to": self.L_to.copy(),
            "schedule/segment": np.array([self.t0, self.ramp]),
        }

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.L_from = np.array(d["schedule/L_from"], dtype=np.float64)
        self.L_to = np.array(d["schedule/L_to"], dtype=np.float64)
        self.t0, self.ramp = (float(x) for x in np.asarray(d["schedule/segment"]))


class ScheduleDrive:
    """Post-step updater: after step ``n``, ``v_i += [L(t_{n+1}) - L_last]
    (x_i - x_c)`` for the mobile particles of the box ``[lo, hi)``.

    ``L_last`` is the gradient the particles were last given (initially the
    schedule's), so a jump set between two steps reaches the core in one
    step and a ramp is followed step by step. It runs before the shell
    imposition (both are updaters; it is added first).
    """

    category = "updater"
    period = 1

    def __init__(
        self, schedule: GradientSchedule, box: tuple[np.ndarray, np.ndarray]
    ) -> None:
        self.schedule = schedule
        self.box = box
        self.last = schedule.at(schedule.clock()).copy()

    def __call__(self, sim: SimulationView) -> None:
        st = sim.state
        # the velocities set now drive the next step: give them its gradient
        L = self.schedule.at(st.time + sim.dt)
        dL = L - self.last
        if not np.any(dL):
            return
        self.last = L.copy()
        lo, hi = self.box
        add_linear_drive(
            st.pos, st.vel, st.frozen, lo, hi, dL, self.schedule.x_c,
            np.zeros(3), 1.0, st.dim,
        )  # fmt: skip

    def state_dict(self) -> dict[str, np.ndarray]:
        """The gradient last applied (exact restart)."""
        return {"schedule/drive_last": self.last.copy()}

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.last = np.array(d["schedule/drive_last"], dtype=np.float64)
