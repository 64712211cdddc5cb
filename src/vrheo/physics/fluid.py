"""SDPD fluid parameters (Python side; turned into scalars for the kernels)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError
from ..rng import NOISE_GAUSSIAN, NOISE_UNIFORM
from ..smoothing.lucy import lucy_prefactors
from .eos import tait_B

NOISE_KINDS = {"gaussian": NOISE_GAUSSIAN, "uniform": NOISE_UNIFORM}


@dataclass(frozen=True)
class SDPDFluid:
    """An isothermal SDPD fluid with Lucy kernel and Tait equation of state.

    Args:
        dim: 2 or 3.
        h: kernel support [length].
        rho0: reference mass density [mass/length^D].
        c: artificial sound speed [length/time].
        eta: shear viscosity [mass length^(2-D)/time], > 0.
        kT: thermal energy [energy], >= 0 (0 switches the noise off).
        pb: background pressure [stress], >= 0.
        zeta: bulk viscosity in the standard convention; ``None`` (default)
            selects the recommended ``zeta = (D+2)/D eta`` for which ``a = 0``,
            ``b = 2(D+2) eta`` (docs/theory.md section 4.5, 5).
        noise: ``"uniform"`` (default; unit variance on [-sqrt3, sqrt3],
            established DPD practice, Groot & Warren 1997, twice as fast) or
            ``"gaussian"`` (Box-Muller). Equipartition and the viscosity are
            validated with both.

    The dissipative pair coefficients are (docs/theory.md section 4.2)
    ``a = (D+2)/D eta - zeta`` and ``b = (D+2)(zeta + (D-2)/D eta)``.
    """

    dim: int
    h: float
    rho0: float = 1.0
    c: float = 80.0
    eta: float = 3.0
    kT: float = 1.0
    pb: float = 0.0
    zeta: float | None = None
    noise: str = "uniform"

    def __post_init__(self) -> None:
        checks = [
            ("fluid.dim", self.dim, self.dim in (2, 3), "2 or 3"),
            ("fluid.h", self.h, self.h > 0, "a kernel support > 0"),
            ("fluid.rho0", self.rho0, self.rho0 > 0, "a density > 0"),
            ("fluid.c", self.c, self.c > 0, "a sound speed > 0"),
            ("fluid.eta", self.eta, self.eta > 0, "a viscosity > 0"),
            ("fluid.kT", self.kT, self.kT >= 0, "a thermal energy >= 0"),
            ("fluid.pb", self.pb, self.pb >= 0, "a background pressure >= 0"),
            (
                "fluid.noise",
                self.noise,
                self.noise in NOISE_KINDS,
                f"one of {sorted(NOISE_KINDS)}",
            ),
        ]
        for key, value, ok, allowed in checks:
            if not ok:
                raise ConfigError(key, value, allowed)
        for key in ("h", "rho0", "c", "eta", "kT", "pb"):
            v = getattr(self, key)
            if not math.isfinite(v):
                raise ConfigError(f"fluid.{key}", v, "a finite number")
        if self.zeta is not None:
            a, b = self.a, self.b
            if a < -1e-12 * self.eta or b - a * (self.dim - 2) / self.dim < 0:
                zmax = (self.dim + 2) / self.dim * self.eta
                raise ConfigError(
                    "fluid.zeta",
                    self.zeta,
                    f"0 <= zeta <= (D+2)/D eta = {zmax:g} (real noise needs a >= 0)",
                )

    @property
    def a(self) -> float:
        """Coefficient of v_ij in f^D (0 for the recommended fluid)."""
        if self.zeta is None:
            return 0.0
        a = (self.dim + 2) / self.dim * self.eta - self.zeta
        return max(a, 0.0) if a > -1e-12 * self.eta else a  # clamp round-off

    @property
    def b(self) -> float:
        """Coefficient of (e.v)e in f^D."""
        D = self.dim
        if self.zeta is None:
            return 2.0 * (D + 2) * self.eta
        return (D + 2) * (self.zeta + (D - 2) / D * self.eta)

    @property
    def kappa(self) -> float:
        """Coefficient of grad(div v): b / (D+2)."""
        return self.b / (self.dim + 2)

    @property
    def noise_kind(self) -> int:
        """Kernel code of the noise distribution."""
        return NOISE_KINDS[self.noise]

    @property
    def tait_B(self) -> float:
        """Tait stiffness c^2 rho0 / 7."""
        return tait_B(self.c, self.rho0)

    @property
    def nu(self) -> float:
        """Kinematic viscosity eta / rho0."""
        return self.eta / self.rho0

    def kernel_prefactors(self) -> tuple[float, float]:
        """Lucy ``(w0, f0)`` for this h and dimension."""
        return lucy_prefactors(self.h, self.dim)
