"""Scenarios: TOML data -> validated, frozen objects.  Configuration is data only.

A scenario file is TOML.  It may name a ``base`` whose values it overrides: a built-in scenario
(``"numerical"``, ``"eha"``, ...) or another scenario file, relative to the file that names it
(chains allowed).  Every key is a row of :mod:`dobtsmc.scenario.rows` (``dobtsmc show NAME`` prints
them all, docs/scenarios.md lists them).  ``--set KEY=VALUE`` overrides one dotted key; VALUE is read
as a TOML value, else as a string; ``--unset KEY`` removes one (its row's default, or left out).
Expressions (disturbances, the reference) are checked by :mod:`dobtsmc.expr`; nothing is ever
evaluated as text.

The package, by job: :mod:`.rows` (every key: name, type, default, unit rule, meaning, validation),
:mod:`.load` (files, built-ins, ``base`` chains), :mod:`.merge` (the user's keys over the base, ``--set``,
``--unset``), :mod:`.sections` (the typed sections every module reads), :mod:`.validate` (checks across
sections), :mod:`.specs` (the controller specs), :mod:`.build` (resolving: :class:`Scenario`), :mod:`.memory`,
:mod:`.portable` (the scenario written beside results), :mod:`.docs` (docs/scenarios.md's tables).

Reading a value: ``scenario.sections.sim.dt``, ``scenario.sections.controller.value("controller.gain")``;
from a result (its stored scenario data) ``result.sections``; from resolved data ``read_sections(data)``.

    >>> sc = load_scenario("numerical", [("sim.t_end", 2.0), ("reference.r", "0.5*sin(t)")])
    >>> sc.sections.sim.nsteps, sc.sections.reference.kind
    (20000, 'expression')
    >>> load_scenario(sc.data, [("reference.r", UNSET)]).sections.reference.kind
    'none'
"""

from ..controllers.params import OVERRIDES as OVERRIDE_KEYS  # the keys of a controller's own table
from .load import NESTED, builtin_names, parse_toml_text, read_builtin, suggest
from .memory import available_memory, check_memory, memory_limits, run_bytes
from .merge import UNSET, parse_set, parse_value, resolve
from .portable import overrides, portable_data, relative_files
from .build import Scenario, builtin_bodies, load_scenario, plant_of, read_sections
from .rows import INTEGRALS, NOISE_KINDS, OBSERVER_MODES, REFERENCE_KEYS, ROWS
from .sections import MAX_STEPS, Sections
from .validate import stroke_of
from .values import effective_data

__all__ = [
    "INTEGRALS",
    "MAX_STEPS",
    "NESTED",
    "NOISE_KINDS",
    "OBSERVER_MODES",
    "OVERRIDE_KEYS",
    "REFERENCE_KEYS",
    "ROWS",
    "UNSET",
    "Scenario",
    "Sections",
    "available_memory",
    "builtin_bodies",
    "builtin_names",
    "check_memory",
    "effective_data",
    "load_scenario",
    "memory_limits",
    "overrides",
    "parse_set",
    "parse_toml_text",
    "parse_value",
    "plant_of",
    "portable_data",
    "relative_files",
    "read_builtin",
    "read_sections",
    "resolve",
    "run_bytes",
    "stroke_of",
    "suggest",
]
