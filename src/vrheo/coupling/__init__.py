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
  planar channel flow driven by a body force, with the analytic solution;
* :mod:`~vrheo.coupling.study`: the channel through micro cells end to end;
* :mod:`~vrheo.coupling.models` and :mod:`~vrheo.coupling.export`: the
  sequential route, constitutive models fitted to measured data (Carreau-
  Yasuda, Cross, a Maxwell spectrum, Giesekus) written as JSON and as
  OpenFOAM dictionaries.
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
from .export import openfoam_files, write_json, write_openfoam
from .models import (
    CarreauYasuda,
    Cross,
    Fit,
    Giesekus,
    MaxwellSpectrum,
    fit_flow_curve,
    fit_giesekus,
    fit_maxwell,
)
from .pool import CellPool
from .table import NewtonianTable

__all__ = [
    "CarreauYasuda",
    "CellPool",
    "CellResponse",
    "ChannelFlow",
    "Cross",
    "FaceStress",
    "Fit",
    "Giesekus",
    "HMMStress",
    "MaxwellSpectrum",
    "MicroCell",
    "ModelStress",
    "NewtonianStress",
    "NewtonianTable",
    "cell_config",
    "cells_for_channel",
    "fit_flow_curve",
    "fit_giesekus",
    "fit_maxwell",
    "openfoam_files",
    "poiseuille_profile",
    "poiseuille_startup",
    "shear_gradient",
    "write_json",
    "write_openfoam",
]
