"""Time-step limits of explicit SDPD, docs/theory.md section 6.

Practical (recommended) step:
``dt <= min(0.1 h/(c + v_max), 0.02 rho h^2/eta)``. Stability limit (refused
above unless forced): ``min(0.25 h/(c + v_max), 0.04 rho h^2/eta)``. ``h`` is
the kernel support; ``v_max`` includes a few thermal speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TimeStepLimits:
    """The CFL and viscous bounds of a fluid, practical and stability."""

    cfl_practical: float
    viscous_practical: float
    cfl_stability: float
    viscous_stability: float

    @property
    def recommended(self) -> float:
        """The practical step min(0.1 h/(c+v), 0.02 rho h^2/eta)."""
        return min(self.cfl_practical, self.viscous_practical)

    @property
    def stability(self) -> float:
        """The explicit stability limit min(0.25 h/(c+v), 0.04 rho h^2/eta)."""
        return min(self.cfl_stability, self.viscous_stability)


def time_step_limits(
    h: float,
    c: float,
    eta: float,
    rho0: float,
    kT: float,
    mass: float,
    v_flow: float = 0.0,
) -> TimeStepLimits:
    """Bounds for a fluid with flow speed ``v_flow`` and thermal speed sqrt(kT/m)."""
    v_max = v_flow + 4.0 * math.sqrt(max(kT, 0.0) / mass)
    return TimeStepLimits(
        cfl_practical=0.1 * h / (c + v_max),
        viscous_practical=0.02 * rho0 * h * h / eta,
        cfl_stability=0.25 * h / (c + v_max),
        viscous_stability=0.04 * rho0 * h * h / eta,
    )


def choose_time_step(requested: float | str | None, limits: TimeStepLimits) -> float:
    """The run's time step: ``requested`` when it is a number, else (``"auto"``
    or None) the recommended step of ``limits``. The one place where the
    automatic step is chosen: the input checks, ``vrheo check`` and the run
    all call it with the same limits."""
    if requested is None or requested == "auto":
        return limits.recommended
    if isinstance(requested, float | int) and not isinstance(requested, bool):
        return float(requested)
    from ..errors import ConfigError

    raise ConfigError("dt", requested, 'a time step > 0, "auto" or None')
