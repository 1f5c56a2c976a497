"""dobtsmc: disturbance-observer-based terminal sliding mode control."""

__version__ = "0.1.0"

from .errors import ConfigError, SimulationDiverged  # noqa: E402
from .scenario import Scenario, load_scenario  # noqa: E402
from .sim.engine import simulate  # noqa: E402
from .sim.result import SimulationResult  # noqa: E402

__all__ = ["ConfigError", "SimulationDiverged", "Scenario", "load_scenario", "simulate", "SimulationResult"]
