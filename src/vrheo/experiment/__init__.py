"""Experiments: a validated config (or Python section objects) turned into a
running, measured simulation, its run folder, sweeps and calibration.

Modules, each with one job:

* :mod:`~vrheo.experiment.build`: config -> fluid, particles, chains, walls,
  flow (the build steps, in a fixed order);
* :mod:`~vrheo.experiment.recorder`: the time series, profiles and velocity
  map of the measured region;
* :mod:`~vrheo.experiment.results`: every reported quantity, one function per
  flow family (``FLOW_RESULTS``);
* :mod:`~vrheo.experiment.core`: :class:`Experiment` (build, run, results,
  exact-restart state);
* :mod:`~vrheo.experiment.rundir`: run folders, outputs, checkpoints, resume;
* :mod:`~vrheo.experiment.sweep`: Dask sweeps and flow curves;
* :mod:`~vrheo.experiment.calibrate`: the ``N_u`` and shell checks.
"""

from ..io.derived import Derived, derive
from .calibrate import calibrate
from .core import Experiment, Progress
from .recorder import Recorder, TrajectoryOp
from .results import FLOW_RESULTS, MAIN_QUANTITY
from .rundir import (
    RunFolderError,
    load_run_config,
    prepare_run_dir,
    resume_run,
    start_run,
)
from .sweep import CURVE_QUANTITIES, run_sweep, run_sweep_member

__all__ = [
    "CURVE_QUANTITIES",
    "FLOW_RESULTS",
    "MAIN_QUANTITY",
    "Derived",
    "Experiment",
    "Progress",
    "Recorder",
    "RunFolderError",
    "TrajectoryOp",
    "calibrate",
    "derive",
    "load_run_config",
    "prepare_run_dir",
    "resume_run",
    "run_sweep",
    "run_sweep_member",
    "start_run",
]
