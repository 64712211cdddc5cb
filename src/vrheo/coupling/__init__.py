"""Multiscale coupling: vrheo as the micro-rheometer of a continuum solver
(the heterogeneous multiscale method, docs/theory.md section 13).

* :mod:`~vrheo.coupling.cell`: :class:`MicroCell`, a boundary-driven cell that
  persists between calls, ``advance(L, duration)`` -> :class:`CellResponse`
  (core stress, its error, ``n_eff``, the measured core gradient); exact
  checkpoints and warm starts;
* :mod:`~vrheo.coupling.pool`: :class:`CellPool`, many cells on Dask, each
  restartable from its last checkpoint;
* :mod:`~vrheo.coupling.table`: :class:`NewtonianTable`, the stress of cells
  that behave Newtonian without running them;
* :mod:`~vrheo.coupling.channel`: the reference macro solver, start-up of
  planar channel flow driven by a body force, with the analytic solution.
"""

from .cell import CellResponse, MicroCell, cell_config
from .channel import (
    ChannelFlow,
    FaceStress,
    HMMStress,
    ModelStress,
    NewtonianStress,
    cells_for_channel,
    poiseuille_profile,
    poiseuille_startup,
    shear_gradient,
)
from .pool import CellPool
from .table import NewtonianTable

__all__ = [
    "CellPool",
    "CellResponse",
    "ChannelFlow",
    "FaceStress",
    "HMMStress",
    "MicroCell",
    "ModelStress",
    "NewtonianStress",
    "NewtonianTable",
    "cell_config",
    "cells_for_channel",
    "poiseuille_profile",
    "poiseuille_startup",
    "shear_gradient",
]
