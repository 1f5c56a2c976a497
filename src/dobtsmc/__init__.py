"""dobtsmc: disturbance-observer-based terminal sliding mode control."""

from ._version import __version__
from .errors import ConfigError, SimulationDiverged

__all__ = [
    "__version__",
    "ConfigError",
    "SimulationDiverged",
    "Scenario",
    "load_scenario",
    "simulate",
    "SimulationResult",
]

# Imported on first use (PEP 562), so that `import dobtsmc.cli` loads no numpy: the CLI then
# imports the library inside its handlers, where a Ctrl-C is one line and exit 130.
_LAZY = {
    "Scenario": ".scenario",
    "load_scenario": ".scenario",
    "simulate": ".sim.engine",
    "SimulationResult": ".sim.result",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
