"""vrheo: a virtual rheometer built on Smoothed Dissipative Particle Dynamics."""

# first: the kernels' cache key covers every source they inline
from . import kernel_cache  # noqa: F401  (isort: skip)
from .errors import ConfigError, SimulationUnstable, VrheoError
from .flow.domain import FlowDomain
from .flow.fields import (
    LinearFlow,
    mixed_flow,
    planar_extension,
    simple_shear,
    uniaxial_extension,
)
from .flow.imposition import VelocityImposition
from .flow.walls import Wall, freeze_walls
from .geometry.box import Box
from .geometry.lattice import lattice_positions, maxwell_boltzmann
from .measure.stress import StressSampler
from .physics.fluid import SDPDFluid
from .polymers import FENEBonds, build_melt, build_solution
from .simulation.lees_edwards import LeesEdwardsSimulation
from .simulation.simulation import Simulation
from .state import State

__version__ = "0.1.0"

__all__ = [
    "Box",
    "ConfigError",
    "FENEBonds",
    "FlowDomain",
    "LeesEdwardsSimulation",
    "LinearFlow",
    "SDPDFluid",
    "Simulation",
    "SimulationUnstable",
    "State",
    "StressSampler",
    "VelocityImposition",
    "VrheoError",
    "Wall",
    "__version__",
    "build_melt",
    "build_solution",
    "freeze_walls",
    "lattice_positions",
    "maxwell_boltzmann",
    "mixed_flow",
    "planar_extension",
    "simple_shear",
    "uniaxial_extension",
]
