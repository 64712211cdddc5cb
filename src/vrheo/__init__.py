"""vrheo: a virtual rheometer built on Smoothed Dissipative Particle Dynamics."""

from .errors import ConfigError, SimulationUnstable, VrheoError
from .geometry.box import Box
from .geometry.lattice import lattice_positions, maxwell_boltzmann
from .physics.fluid import SDPDFluid
from .simulation.simulation import Simulation
from .simulation.state import State

__version__ = "0.1.0"

__all__ = [
    "Box",
    "ConfigError",
    "SDPDFluid",
    "Simulation",
    "SimulationUnstable",
    "State",
    "VrheoError",
    "__version__",
    "lattice_positions",
    "maxwell_boltzmann",
]
