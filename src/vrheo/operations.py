"""What operations see of a simulation, when they fire and in which order.

An *operation* is an object added to a ``Simulation`` with ``sim.add(op)``:

* a **force operation** has ``add_forces(sim)`` and adds to ``sim.state.force``
  after the SDPD pair forces, at every force evaluation, in the order added
  (bonds, body forces);
* a **post-step operation** is callable, ``op(sim)``, and runs after a
  completed step when its :class:`Trigger` fires (``step % period == phase``;
  ``op.period`` and the optional ``op.phase`` give the default trigger).

Post-step operations run by **category**, whatever order they were added in
(insertion order only breaks ties inside a category):

1. ``"constraint"``: completes the step (wall bounce-back), so that everything
   after sees the state the walls allow;
2. ``"sampler"``: reads the completed step (stress, profiles, flow maps, chain
   statistics), before anything resets velocities;
3. ``"updater"``: changes the state for the next step (the velocity
   imposition in the boundary-condition shell, thermostats); the default of
   an operation that names no category;
4. ``"writer"``: writes files (trajectory frames).

Operations are typed against :class:`SimulationView`, the part of the
``Simulation`` they may use; the flow and measurement layers import this
module, never the simulation loop itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable

import numpy as np

from .state import State

if TYPE_CHECKING:
    from .neighbors.verlet import NeighborList
    from .physics.fluid import SDPDFluid

Category = Literal["constraint", "sampler", "updater", "writer"]
#: the order in which post-step operations of each category run
CATEGORY_ORDER: tuple[Category, ...] = ("constraint", "sampler", "updater", "writer")
DEFAULT_CATEGORY: Category = "updater"


@dataclass(frozen=True)
class Trigger:
    """Fires on the steps ``step % period == phase`` (``0 <= phase < period``)."""

    period: int
    phase: int = 0

    def __post_init__(self) -> None:
        from .errors import ConfigError

        if not (isinstance(self.period, int | np.integer) and self.period >= 1):
            raise ConfigError("period", self.period, "an integer number of steps >= 1")
        if not (
            isinstance(self.phase, int | np.integer) and 0 <= self.phase < self.period
        ):
            raise ConfigError("phase", self.phase, f"an integer in [0, {self.period})")

    def fires(self, step: int) -> bool:
        """True on the steps this trigger selects."""
        return step % self.period == self.phase


class SimulationView(Protocol):
    """The part of a ``Simulation`` that operations use."""

    state: State
    fluid: SDPDFluid
    nlist: NeighborList
    L: np.ndarray
    dt: float
    seed: int
    le_offset: float
    le_dv: float
    pair_virial: np.ndarray | None
    pair_virial_step: int
    pair_virial_bins: np.ndarray | None
    pair_virial_mode: int
    pair_virial_grid: Any
    pair_virial_whole_box: bool

    @property
    def step(self) -> int:
        """Completed steps."""
        ...

    def add(self, op: object, trigger: Trigger | None = None) -> None:
        """Add an operation."""

    def remove(self, op: object) -> None:
        """Remove an operation."""

    def run(self, n_steps: int) -> None:
        """Advance ``n_steps`` steps."""

    def invalidate_forces(self) -> None:
        """Mark forces stale (after positions or velocities were edited)."""


@runtime_checkable
class Operation(Protocol):
    """A post-step operation: fires every ``period`` steps after the step."""

    period: int

    def __call__(self, sim: SimulationView) -> None:
        """Act on the simulation (the step has been completed)."""


@runtime_checkable
class ForceOperation(Protocol):
    """Adds to ``sim.state.force`` after the pair forces (e.g. a body force)."""

    def add_forces(self, sim: SimulationView) -> None:
        """Add this operation's forces in place."""


def category_of(op: object) -> Category:
    """The category of ``op`` (its ``category`` attribute, else the default)."""
    from .errors import ConfigError

    cat = getattr(op, "category", DEFAULT_CATEGORY)
    if cat not in CATEGORY_ORDER:
        raise ConfigError(f"{type(op).__name__}.category", cat, str(CATEGORY_ORDER))
    return cat
