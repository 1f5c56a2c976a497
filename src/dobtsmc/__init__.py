"""dobtsmc: disturbance-observer-based terminal sliding mode control."""

from ._version import __version__
from .errors import ConfigError, SimulationDiverged
from .scenario import Scenario, load_scenario
from .sim.engine import simulate
from .sim.result import SimulationResult

__all__ = [
    "__version__",
    "ConfigError",
    "SimulationDiverged",
    "Scenario",
    "load_scenario",
    "simulate",
    "SimulationResult",
]
