"""Time-step limits of explicit SDPD, physics.md section 6.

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
