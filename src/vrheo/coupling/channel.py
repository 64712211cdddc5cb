"""A reference macro solver: planar channel flow driven by a body force.

The continuum problem (docs/theory.md section 13): a fluid at rest between
two walls ``y = 0`` and ``y = H`` is set moving at ``t = 0`` by a body force
``rho g`` along x,

.. math::
    \\rho\\,\\partial_t u = \\partial_y \\sigma_{xy} + \\rho g,
    \\qquad u(0, t) = u(H, t) = 0,\\qquad u(y, 0) = 0.

It is discretised by finite differences on a staggered grid: velocities on
the ``n + 1`` nodes ``y_j = j H / n`` (the two wall nodes held at 0), shear
rates and stresses on the ``n`` faces ``y_{j+1/2}`` between them, where the
material points sit (one micro cell per face in HMM). Time stepping is
explicit Euler,

.. math::
    u_j^{k+1} = u_j^k + \\Delta t\\,[(\\sigma_{j+1/2} - \\sigma_{j-1/2})/(\\rho
    \\Delta y) + g],

stable for a Newtonian fluid when ``Delta t <= rho Delta y^2 / (2 eta)``.
For a Newtonian fluid the scheme's steady state is the exact parabola at the
nodes. The stress comes from a *stress source*: a constitutive model
(:class:`NewtonianStress`, or a fitted model's ``shear_stress``), or the
micro cells (:class:`HMMStress`).

The analytic solution of the Newtonian start-up (``nu = eta / rho``)::

    u(y, t) = g H^2 / (2 nu) [xi (1 - xi)
              - sum_{n odd} 8 / (n pi)^3 sin(n pi xi) exp(-(n pi)^2 nu t / H^2)]

with ``xi = y / H`` (:func:`poiseuille_startup`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError
from .cell import CellResponse, MicroCell
from .table import NewtonianTable


def poiseuille_profile(y: np.ndarray, H: float, g: float, nu: float) -> np.ndarray:
    """Steady ``u(y) = g y (H - y) / (2 nu)`` [length/time]."""
    y = np.asarray(y, dtype=np.float64)
    return g * y * (H - y) / (2.0 * nu)


def poiseuille_startup(
    y: np.ndarray, t: float, H: float, g: float, nu: float, terms: int = 400
) -> np.ndarray:
    """The start-up from rest ``u(y, t)`` (module docstring), ``terms`` odd modes."""
    xi = np.asarray(y, dtype=np.float64) / H
    u = xi * (1.0 - xi)
    for k in range(terms):
        n = 2 * k + 1
        a = n * math.pi
        u = u - 8.0 / a**3 * np.sin(a * xi) * math.exp(-(a**2) * nu * t / H**2)
    return g * H**2 / (2.0 * nu) * u


@dataclass
class FaceStress:
    """The stress a source returns on the faces."""

    shear: np.ndarray  # (n,) sigma_xy
    error: np.ndarray  # (n,) its standard error
    n1: np.ndarray  # (n,) sigma_xx - sigma_yy
    simulated: int = 0  # faces answered by a micro cell
    tabulated: int = 0  # faces answered by a table
    responses: list[CellResponse] = field(default_factory=list)


#: a stress source: (shear rates on the faces, macro dt) -> FaceStress
StressSource = Callable[[np.ndarray, float], FaceStress]


class NewtonianStress:
    """``sigma_xy = eta gamma_dot`` (exact, no noise)."""

    def __init__(self, eta: float) -> None:
        self.eta = float(eta)

    def __call__(self, rates: np.ndarray, dt: float) -> FaceStress:
        z = np.zeros_like(rates)
        return FaceStress(self.eta * rates, z, z.copy())


class ModelStress:
    """Any ``shear_stress(gamma_dot) -> sigma_xy`` (e.g. a fitted
    generalized-Newtonian model of ``vrheo.coupling.models``)."""

    def __init__(self, shear_stress: Callable[[np.ndarray], np.ndarray]) -> None:
        self.shear_stress = shear_stress

    def __call__(self, rates: np.ndarray, dt: float) -> FaceStress:
        z = np.zeros_like(rates)
        return FaceStress(np.asarray(self.shear_stress(rates), float), z, z.copy())


def shear_gradient(rate: float, dim: int) -> np.ndarray:
    """``L`` of simple shear ``v_x = rate y``: ``L_xy = rate``."""
    L = np.zeros((dim, dim))
    L[0, 1] = rate
    return L


class HMMStress:
    """The micro cells as the stress source: face ``j`` is cell ``j``.

    Args:
        cells: a :class:`~vrheo.coupling.pool.CellPool` (parallel) or a list
            of :class:`MicroCell` (advanced one after the other).
        duration: micro time per macro step [time].
        discard: start of each call left out of the averages [time].
        ramp: ramp each cell's gradient from the previous macro step's to
            the new one across the call.
        table: a :class:`NewtonianTable`: faces it covers are answered from
            it; every simulated response is added to it.
    """

    def __init__(
        self,
        cells: Any,
        duration: float,
        discard: float = 0.0,
        ramp: bool = False,
        table: NewtonianTable | None = None,
    ) -> None:
        self.cells = cells
        self.duration = float(duration)
        self.discard = float(discard)
        self.ramp = bool(ramp)
        self.table = table
        self.dim = self._dim()

    def _dim(self) -> int:
        if isinstance(self.cells, list):
            return self.cells[0].dim
        return self.cells.load(self.cells.names[0]).dim

    def __len__(self) -> int:
        return (
            len(self.cells) if isinstance(self.cells, list) else len(self.cells.names)
        )

    def __call__(self, rates: np.ndarray, dt: float) -> FaceStress:
        n = rates.shape[0]
        if n != len(self):
            raise ConfigError("cells", len(self), f"one cell per face ({n})")
        Ls = [shear_gradient(float(r), self.dim) for r in rates]
        resp: list[CellResponse | None] = [None] * n
        todo = []
        for j, L in enumerate(Ls):
            if self.table is not None and self.table.covers(L, self.dim):
                resp[j] = self.table.stress(L, self.dim)
            else:
                todo.append(j)
        for j, r in zip(todo, self._simulate(todo, Ls), strict=True):
            resp[j] = r
            if self.table is not None:
                self.table.add(Ls[j], r)
        done = [r for r in resp if r is not None]
        return FaceStress(
            np.array([r.stress[0, 1] for r in done]),
            np.array([r.stress_error[0, 1] for r in done]),
            np.array([r.stress[0, 0] - r.stress[1, 1] for r in done]),
            simulated=len(todo),
            tabulated=n - len(todo),
            responses=done,
        )

    def _simulate(self, faces: list[int], Ls: list[np.ndarray]) -> list[CellResponse]:
        kw = {"ramp": self.ramp, "discard": self.discard}
        if isinstance(self.cells, list):
            return [self.cells[j].advance(Ls[j], self.duration, **kw) for j in faces]
        pool = self.cells
        futs = [pool.advance(pool.names[j], Ls[j], self.duration, **kw) for j in faces]
        return list(pool.client.gather(futs))


class ChannelFlow:
    """The start-up of planar channel flow (module docstring).

    Args:
        H: channel width [length]. n_faces: faces (material points), >= 2.
        rho: density [mass/length^D]. g: body force per mass [length/time^2].
        dt: macro time step [time].
    """

    def __init__(self, H: float, n_faces: int, rho: float, g: float, dt: float):
        if not (isinstance(n_faces, int) and n_faces >= 2):
            raise ConfigError("n_faces", n_faces, "an integer >= 2")
        for key, v in (("H", H), ("rho", rho), ("dt", dt)):
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(key, v, "a value > 0")
        self.H, self.n, self.rho, self.g, self.dt = H, n_faces, rho, g, dt
        self.dy = H / n_faces
        self.nodes = np.linspace(0.0, H, n_faces + 1)
        self.faces = 0.5 * (self.nodes[1:] + self.nodes[:-1])
        self.u = np.zeros(n_faces + 1)
        self.time = 0.0
        self.steps = 0

    def stable_dt(self, eta: float) -> float:
        """The explicit limit ``rho dy^2 / (2 eta)`` for viscosity ``eta``."""
        return self.rho * self.dy**2 / (2.0 * eta)

    def rates(self) -> np.ndarray:
        """Shear rates ``du/dy`` on the faces [1/time]."""
        return np.diff(self.u) / self.dy

    def step(self, source: StressSource) -> FaceStress:
        """One macro step with the stress of ``source`` at the current rates."""
        s = source(self.rates(), self.dt)
        div = np.diff(s.shear) / self.dy
        self.u[1:-1] += self.dt * (div / self.rho + self.g)
        self.time += self.dt
        self.steps += 1
        return s

    def run(
        self,
        source: StressSource,
        t_end: float,
        on_step: Callable[[ChannelFlow, FaceStress], None] | None = None,
    ) -> dict[str, np.ndarray]:
        """Step to ``t_end``; the history of every step: time, node
        velocities, face stresses (and errors, ``N_1``) and how many faces
        the micro cells answered."""
        n_steps = max(0, round((t_end - self.time) / self.dt))
        names = ("time", "u", "shear", "error", "n1", "simulated")
        hist: dict[str, list] = {k: [] for k in names}
        for _ in range(n_steps):
            s = self.step(source)
            for k, v in (("time", self.time), ("u", self.u.copy()),
                         ("shear", s.shear), ("error", s.error), ("n1", s.n1),
                         ("simulated", s.simulated)):  # fmt: skip
                hist[k].append(v)
            if on_step is not None:
                on_step(self, s)
        return {k: np.asarray(v) for k, v in hist.items()}

    def state_dict(self) -> dict[str, np.ndarray]:
        """The macro state (with the cells' checkpoints: an exact restart)."""
        return {
            "channel/u": self.u.copy(),
            "channel/clock": np.array([self.time, self.steps], dtype=np.float64),
        }

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.u = np.array(d["channel/u"], dtype=np.float64)
        t, k = np.asarray(d["channel/clock"])
        self.time, self.steps = float(t), int(k)


def cells_for_channel(template: MicroCell, n_faces: int, seed: int) -> list[MicroCell]:
    """``n_faces`` independent warm copies of a relaxed ``template`` (seeds
    ``seed``, ``seed + 1``, ...), one per face."""
    return [template.warm_copy(seed + j) for j in range(n_faces)]
