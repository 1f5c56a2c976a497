"""dobtsmc: disturbance-observer-based terminal sliding mode control.

The supported names are :data:`__all__` (docs/api.md): load a scenario, simulate it, check its
design, sweep it, tune it, export its controller, run the controller step by step or as
python-control systems, and the errors they raise.  Everything else is reached through its module
and may change.
"""

from ._version import __version__
from .errors import ConfigError, SimulationDiverged, SimulationSingular

__all__ = [
    "__version__",
    "ConfigError",
    "SimulationDiverged",
    "SimulationSingular",
    "Scenario",
    "load_scenario",
    "simulate",
    "SimulationResult",
    "check_design",
    "run_study",
    "run_tune",
    "export_controller",
    "DiscreteController",
    "controller_iosys",
    "plant_iosys",
    "closed_loop",
]

# Imported on first use (PEP 562), so that `import dobtsmc.cli` loads no numpy: the CLI then
# imports the library inside its handlers, where a Ctrl-C is one line and exit 130.
# (A design step, once the package has one, is listed here and in docs/api.md, "Design".)
_LAZY = {
    "Scenario": ".scenario",
    "load_scenario": ".scenario",
    "simulate": ".sim.engine",
    "SimulationResult": ".sim.result",
    "check_design": ".analysis.check",
    "run_study": ".analysis.study",
    "run_tune": ".analysis.tune",
    "export_controller": ".export",
    "DiscreteController": ".controllers.discrete",
    "controller_iosys": ".interop.control",
    "plant_iosys": ".interop.control",
    "closed_loop": ".interop.control",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list:
    return sorted(set(globals()) | set(__all__))
