"""Every scenario key: one row each (name, type, default, unit rule, one-line meaning, validation).

:data:`ROWS` is the only definition of what a scenario may hold.  The controller's parameters are the
rows of :data:`dobtsmc.controllers.params.PARAMS` (read here, defined there); every other key is a
:class:`Key` below.  A name with a part in angle brackets is a pattern the plant or the controllers
fill in (:data:`PATTERNS`): ``plant.nominal.<param>`` has one key per declared parameter,
``disturbance.<input>`` one per disturbance input, ``controller.<kind>.<key>`` one per controller and
overridable parameter.  Everything else follows from the rows: the keys a file, ``--set`` and
``--unset`` may name (:func:`key_tree`, with did-you-mean), the default a key takes when it is left out
or unset (:func:`default_of`), which derived work a changed key redoes (``stage``,
:meth:`dobtsmc.scenario.Scenario.with_values`), and the key tables of docs/scenarios.md
(:mod:`dobtsmc.scenario.docs`).  A new key is one row here and its reading in
:mod:`dobtsmc.scenario.sections` (a field of its section).
"""

from __future__ import annotations

import copy
import functools
import types
from dataclasses import dataclass
from typing import Any, Callable

from ..controllers.params import OVERRIDES, PARAMS, REQUIRED, toml_value
from ..controllers.registry import default_run
from ..controllers.spec import CONTROLLERS
from ..plants.base import VARIATION_MODES
from ..plants.registry import MODELS

__all__ = [
    "ABSENT",
    "OBSERVER_MODES",
    "INTEGRALS",
    "NOISE_KINDS",
    "REFERENCE_KEYS",
    "PARAM_TABLES",
    "PATTERNS",
    "Derived",
    "Key",
    "STAGES",
    "SCENARIO_ROWS",
    "CONTROLLER_ROWS",
    "ROWS",
    "SECTIONS",
    "row",
    "expand",
    "find",
    "key_tree",
    "default_of",
    "Context",
]


class _Absent:
    """The default of an optional key that has none: left out, it is not there (``reference.r``)."""

    def __repr__(self) -> str:
        return "ABSENT"


ABSENT = _Absent()

OBSERVER_MODES = ("continuous", "discrete")
INTEGRALS = ("sample", "rk4")
EXPRESSION_MODES = ("auto", "compiled", "interpreted")  # sim.expressions (and $DOBTSMC_EXPRESSIONS)
NOISE_KINDS = ("std", "variance")
REFERENCE_KEYS = ("r", "steps", "profile", "bandwidth", "table", "source")
REFERENCE_SOURCES = ("scenario", "input")  # reference.source: the exports compute r themselves, or take it in
PARAM_TABLES = ("nominal", "params", "variance", "param_units")  # [plant] tables keyed by parameter name
PATTERNS = {  # a pattern part -> what fills it in
    "<param>": "each parameter the plant declares (PlantModel.params; a user plant: its f and g keywords)",
    "<input>": "each disturbance input of the plant (PlantModel.input_names: d1..dn of a canonical plant)",
    "<kind>": "each controller (" + ", ".join(CONTROLLERS) + ")",
    "<key>": "each parameter a controller's own table overrides (" + ", ".join(OVERRIDES) + ")",
    "<state>": "each state of the plant by name (PlantModel.state_names)",
}


@dataclass(frozen=True)
class Derived:
    """A default that depends on the plant: ``text`` for the docs, ``value(plant)`` the value (a TOML value)."""

    text: str
    value: Callable[[Any], Any]


@dataclass(frozen=True)
class Key:
    """One scenario key.

    ``default``: the value a scenario takes when no file sets the key (a TOML value, a :class:`Derived`,
    :data:`REQUIRED`: no value fits every plant, or :data:`ABSENT`: optional, left out).  ``unit``: the unit
    rule (``"s"``, ``"per state: plant.state_units"``, ``"-"`` none).  ``rule``: what is allowed, in words
    (the check of :mod:`dobtsmc.scenario.sections` or of the function named there enforces it).
    ``stage``: the derived work a change of the key redoes (:data:`STAGES`).  ``user``: only a user
    plant (``plant.model = "user"``) has the key.  ``controller``: the row of
    :data:`~dobtsmc.controllers.params.PARAMS` it stands for (its check is the spec's).
    """

    name: str
    type: str
    default: Any
    unit: str
    doc: str
    rule: str = ""
    stage: str = "text"
    user: bool = False
    controller: Any = None

    @property
    def section(self) -> str:
        """The first part of the name (``""`` for a top-level key such as ``name``)."""
        return self.name.split(".", 1)[0] if "." in self.name else ""

    @property
    def pattern(self) -> bool:
        return "<" in self.name


# What a changed key makes stale (Scenario.with_values): the plant model, the initial state, the nominal and
# the simulated parameters, the run's length, the expressions, the reference, the noise, the controller
# specs, the metrics' options, nothing derived ("text": name, description; "seed": the noise seed)
STAGES = (
    "model", "initial", "nominal", "true", "sim", "disturbance", "reference", "noise", "seed", "run", "specs",
    "metrics", "text",
)  # fmt: skip

_PER_STATE = "per state: plant.state_units"


def _zeros(plant) -> list:
    return [0.0] * plant.nphys


# fmt: off
SCENARIO_ROWS = (
    Key("name", "str", ABSENT, "-", "the scenario's name (results, reports); default: the file's name"),
    Key("description", "str", ABSENT, "-", "free text; a written scenario.toml appends what differs from its base"),
    Key("base", "str", Derived("the plant model's built-in", lambda p: None), "-",
        "the scenario this one builds on: a built-in name or a TOML file (relative to this file)",
        "a built-in scenario or an existing .toml file; a chain of files must not return to a file"),
    # [plant]
    Key("plant.model", "str", "numerical-v1", "-", "the plant: a built-in model, 'physical' (your physics: "
        "dynamics, output) or 'user' (your f, g of eq. 33)", ", ".join(repr(m) for m in MODELS) + ", 'physical' or "
        "'user' (plants/registry.py MODELS)", "model"),
    Key("plant.file", "str", REQUIRED, "-", "the Python file of the plant (relative to the scenario): 'physical': "
        "STATES, INPUT, DISTURBANCES, dynamics, output; 'user': f(x, t) and g(x, t)", "an existing Python file "
        "(plants/physical checks a physical one, plants/user.py f and g)", "model", user=True),
    Key("plant.n", "int", 2, "-", "order n of the canonical form x_n' = f + g u", "an integer >= 2", "model",
        user=True),
    Key("plant.f", "str", "f", "-", "the name of f in plant.file", "a function defined in plant.file", "model",
        user=True),
    Key("plant.g", "str", "g", "-", "the name of g in plant.file", "a function defined in plant.file", "model",
        user=True),
    Key("plant.x0", "list[float] | table", REQUIRED, _PER_STATE,
        "initial physical state (canonical for a canonical plant), in state order or as a table by state name",
        "one finite number per state, within the plant's limits (PlantModel.limits)", "initial"),
    Key("plant.x0.<state>", "float", REQUIRED, "the state's (plant.state_units)",
        "one state's initial value, when plant.x0 is a table by state name", "every state given, finite",
        "initial"),
    Key("plant.mismatched_channels", "list[int]", Derived("the model's (1..n-1 for a user plant)",
        lambda p: [i + 1 for i in p.mismatched]), "-",
        "1-based channels i of x_i' = x_(i+1) + d_i that get an observer", "distinct integers in [1, n - 1]",
        "initial"),
    Key("plant.nominal.<param>", "float", Derived("the declared value", None), "the parameter's",
        "the controller's model of the parameter (its observers, dobtsmc check, every export)",
        "a finite number (> 0 for a physical magnitude)", "nominal"),
    Key("plant.params.<param>", "float", ABSENT, "the parameter's",
        "the simulated plant's value (default: plant.nominal.<param>); set only this for a model mismatch",
        "a finite number (> 0 for a physical magnitude)", "true"),
    Key("plant.variance.<param>", "float | str", Derived("the declared variance (0; the EHA: Table 4)", None),
        "the parameter's", "how far plant.variation moves the simulated value",
        "an amount >= 0, or a percentage '10%' in [0%, 100%) of plant.params.<param>", "true"),
    Key("plant.param_units.<param>", "str", Derived("the declared unit", None), "-",
        "the parameter's unit (messages, dobtsmc show)", "a non-empty CF/UDUNITS string", "model"),
    Key("plant.variation", "str", "nominal", "-", "how plant.variance moves the simulated plant",
        ", ".join(repr(m) for m in VARIATION_MODES), "true"),
    Key("plant.variation_signs", "list[int]", [], "-", "one of -1, 0, 1 per parameter (plant.variation = 'signs')",
        "a list of one value from -1, 0, 1 per parameter", "true"),
    Key("plant.variation_seed", "int", 0, "-", "the seed of plant.variation = 'random'", "an integer >= 0", "true"),
    Key("plant.state_names", "list[str]", Derived("the model's (x1..xn)", lambda p: list(p.state_names)), "-",
        "display names of the states (figures, metadata); record columns keep the model's",
        "one non-empty string per state", "model"),
    Key("plant.state_units", "list[str]", Derived("the model's, else '1'",
        lambda p: list(p.state_units) or ["1"] * p.nphys), "-",
        "CF/UDUNITS unit of each state (Parquet metadata, figures, metrics.json)", "one non-empty string per state",
        "model"),
    Key("plant.input_unit", "str", Derived("the model's, else '1'", lambda p: p.input_unit), "-",
        "CF/UDUNITS unit of the control u", "a non-empty string", "model"),
    Key("plant.input_name", "str", Derived("the model's, else 'u'", lambda p: p.input_name), "-",
        "the control's name in the exports (C header, golden vectors, FMU output, python-control)",
        "a non-empty string (made a C identifier by the exports' rule, docs/deploy.md)", "model"),
    # [disturbance]
    Key("disturbance.<input>", "expression", "0", "x_i/s of the channel it enters (a canonical plant's d_i)",
        "the disturbance input as an expression of t and x1..xn (docs below: the language)",
        "an expression the package parses itself (dobtsmc.expr), never evaluated as text", "disturbance"),
    Key("disturbance.<input>_on", "float", 0.0, "s", "switch-on time; 0 before (the first after 0 ends the settle "
        "check)", "a finite number", "disturbance"),
    # [reference]
    Key("reference.r", "expression", ABSENT, "x1's", "a reference for x1, an expression of t alone (absent with "
        "reference.steps / .profile / .table; none: regulation, r = 0); with reference.bandwidth the expression, sampled, "
        "is the prefilter's command (min, max, clip allowed)", "finite at t = 0 with its n derivatives (with "
        "reference.bandwidth: finite at t = 0), within a limit of x1", "reference"),
    Key("reference.steps", "list[[float, float]]", ABSENT, "[s, x1's]",
        "instead of reference.r: steps [[t0, v0], ...] through the prefilter (0 before the first)",
        "times >= 0 and strictly increasing, finite values within a limit of x1", "reference"),
    Key("reference.profile", "list[[float, float]]", ABSENT, "[s, x1's]",
        "instead of reference.r: a piecewise-linear profile [[t0, r0], [t1, r1], ...] through the prefilter "
        "(r0 before t0, the last value after the last point; a soft start is two points)",
        "at least two points, times >= 0 and strictly increasing, finite values within a limit of x1", "reference"),
    Key("reference.bandwidth", "float", ABSENT, "rad/s", "the prefilter's w: w^(n+1) / (s + w)^(n+1) (with "
        "reference.steps, reference.profile, or reference.r to filter)", "0 < w < pi / sim.dt, not with "
        "reference.table", "reference"),
    Key("reference.table", "str", ABSENT, "-", "instead of reference.r: a CSV file (relative to the scenario) of "
        "columns t, r and optionally r_d1..r_d<n>; a missing derivative from the column below it (docs/tracking.md)",
        "an existing CSV file, t strictly increasing and covering [0, sim.t_end], finite values within a limit "
        "of x1", "reference"),
    Key("reference.source", "str", ABSENT, "-", "where the exported controller gets r..r^(n): 'scenario' (absent: "
        "computes reference.r itself) or 'input' (P_step(s, y, ref), FMU inputs r, r_d1.., step(t, y, ref=...))",
        "'scenario' or 'input'; 'input' needs reference.r (without reference.bandwidth) or reference.table",
        "reference"),
    # [noise]
    Key("noise.level", "list[float]", Derived("0 per state", _zeros), _PER_STATE,
        "measurement noise per measured physical state", "one number >= 0 per state", "noise"),
    Key("noise.kind", "str", "std", "-", "how noise.level is read", "'std' or 'variance'", "noise"),
    Key("noise.seed", "int", 0, "-", "seed of numpy.random.default_rng for the noise", "an integer >= 0", "seed"),
    Key("noise.quantum", "list[float]", Derived("0 per state", _zeros), _PER_STATE,
        "sensor resolution per measured signal (0: none), e.g. an encoder step", "one number >= 0 per state",
        "noise"),
    # [sim]
    Key("sim.dt", "float", REQUIRED, "s", "sampling period Ts", "> 0", "sim"),
    Key("sim.t_end", "float", REQUIRED, "s", "run length", ">= sim.dt and a whole number of samples; at most 2e8 "
        "RK4 steps per controller", "sim"),
    Key("sim.substeps", "int", 1, "-", "RK4 steps of the plant per sample", "an integer >= 1", "sim"),
    Key("sim.observer", "str", "continuous", "-", "the observer integrated with the plant, or the discrete block "
        "at Ts (forward Euler)", "'continuous' or 'discrete'", "sim"),
    Key("sim.integral", "str", "sample", "-", "Remark 3's int q dt (eq. 31): by Ts q(t_k) per sample, or in the "
        "RK4 stages", "'sample' or 'rk4'", "sim"),
    Key("sim.record_every", "int", 1, "-", "record every k-th sample", "an integer in [1, sim.t_end / sim.dt]; "
        "the record must fit in the memory available", "sim"),
    Key("sim.delay", "int", 0, "samples", "computation delay: u_k reaches the plant at t_(k+delay)",
        "an integer >= 0, less than the run's samples", "sim"),
    Key("sim.expressions", "str", "auto", "-", "how the engine runs the disturbance expressions: 'auto' compiles "
        "a built-in scenario's structure into the loop and reads any other with the expression machine (a new "
        "structure compiles nothing); 'compiled' compiles this scenario's structure into the loop (fastest per "
        "step, one compile per new structure); 'interpreted' always the machine; the same numbers bit for bit; "
        "$DOBTSMC_EXPRESSIONS, when set, wins", "'auto', 'compiled' or 'interpreted'", "sim"),
    # [controller] (the parameters: controllers/params.py)
    Key("controller.run", "list[str]", list(default_run()), "-", "the controllers simulate runs by default (pid: "
        "when asked for)",
        "a non-empty list of " + ", ".join(CONTROLLERS), "run"),
    Key("controller.<kind>.<key>", "as controller.<key>", ABSENT, "as controller.<key>",
        "controller <kind>'s own value of controller.<key> (absent: the shared one)", "as controller.<key>",
        "specs"),
    # [observer] (the parameters: controllers/params.py)
    Key("observer.dob.z0", "list[float] | list[list[float]]", [], "-",
        "the DOB's initial state: [] = Remark 4 (z1 = the channel's state, the rest 0)",
        "[] or n + 1 numbers (a list per observed channel)", "specs"),
    Key("observer.eso.z0", "list[float] | list[list[float]]", [], "-",
        "the ESO's initial state: [] = Z1 = the channel's state, Z2 = 0", "[] or 2 numbers (a list per channel)",
        "specs"),
    # [metrics]
    Key("metrics.window", "list[float]", [], "s", "[t0, t1] of the band metrics; [] = the last half of the run",
        "[] or [t0, t1] with 0 <= t0 < t1 holding a recorded sample", "metrics"),
    Key("metrics.settle_band", "float", REQUIRED, "x1's (e1's with a reference)", "band of |x1| for the settle "
        "time", "> 0", "metrics"),
    Key("metrics.settle_dwell", "float", 1.0, "s", "least time in the band before the settle check ends (else "
        "NaN)", ">= 0", "metrics"),
    Key("metrics.settle_until", "float | []", [], "s", "the settle check's end; [] = the first disturbance "
        "switch-on after 0, else the end of the run", "[] or > 0", "metrics"),
    Key("metrics.step_settle_fraction", "float", 0.0, "1", "a steps reference's per-step settle band as a "
        "fraction of the step's size; 0 = metrics.settle_band", ">= 0", "metrics"),
    Key("metrics.tracking_bound", "float", 0.0, "x1's (e1's with a reference)", "the run status's tracking bound "
        "on |e1| (|x1| without a reference); 0 = 10 x max(|e1(0)|, the reference's span, metrics.settle_band)",
        ">= 0", "metrics"),
    # [design] (dobtsmc.controllers.bandwidth: the defaults of a user or physical plant; dobtsmc design; check)
    Key("design.bandwidth", "float", 0.0, "rad/s", "the closed-loop bandwidth w the design defaults of a user or "
        "physical plant scale with (c = (p + w)^n, ...), read when its file is resolved; 0 = from the plant's time "
        "scale and the sampling (docs/design.md)", ">= 0 (0: auto); at most design.settle_time or this", "text"),
    Key("design.settle_time", "float", 0.0, "s", "instead of design.bandwidth: the wished settle time t_s "
        "(w = 6.3 / t_s for n = 3, docs/design.md); 0 = not given", ">= 0; not with design.bandwidth > 0", "text"),
    Key("design.robust_samples", "int | str", "auto", "-", "random plants over plant.variance beside the "
        "scenario's own in the robustness set of dobtsmc check and dobtsmc design; 'auto' = 8 when a variance "
        "is declared, else 0", "an integer in [0, 1000] or 'auto'", "text"),
    Key("design.robust_seed", "int", 0, "-", "the seed of those random plants (plant.variation_seed = seed + k)",
        "an integer >= 0", "text"),
)
# fmt: on

_TYPES = {"float": "float", "tuple": "list", "str": "str", "int": "int", "bool": "bool"}
_UNITS = {  # the unit rule of a controller row (units the equations give; "-": none, or one per element)
    "controller.alpha": "1",
    "controller.T": "1/s",
    "controller.sign_lag": "samples",
    "observer.substeps": "-",
    "observer.kalman.bandwidth": "rad/s",
    "plant.u_limit": "plant.input_unit",
    "plant.u_rate_limit": "plant.input_unit/s",
    "controller.pid_crossover": "rad/s",
    "controller.pid_margin": "degree",
}


def _controller_row(p) -> Key:
    """The :class:`Key` of one row of ``PARAMS`` (its default, meaning and check are the row's)."""
    default = p.default if p.default is REQUIRED else toml_value(p.default)
    doc = p.doc + (" (per controller: controller.<kind>." + p.name + ")" if p.override else "")
    return Key(p.key, _TYPES.get(p.annotation, p.annotation), default, _UNITS.get(p.key, "-"), doc,
               "checked by ControllerSpec (controllers/params.py)", "specs", controller=p)  # fmt: skip


CONTROLLER_ROWS = tuple(_controller_row(p) for p in PARAMS if p.scenario)
_ORDER = (
    "", "plant", "disturbance", "reference", "noise", "sim", "controller", "observer", "sensors", "metrics", "design",
)  # fmt: skip


def _ordered(rows) -> tuple:
    """The rows by section (:data:`_ORDER`), each section's in its rows' order."""
    return tuple(sorted(rows, key=lambda k: _ORDER.index(k.section)))


ROWS = _ordered(SCENARIO_ROWS + CONTROLLER_ROWS)
SECTIONS = tuple(s for s in _ORDER if s)  # the scenario's tables
_BY_NAME = {k.name: k for k in ROWS}
if len(_BY_NAME) != len(ROWS):
    raise ValueError("two rows name the same scenario key")


def row(name: str) -> Key:
    """The row of a key or pattern name (``"sim.dt"``, ``"plant.nominal.<param>"``)."""
    return _BY_NAME[name]


# the keys of a canonical plant file that a physical plant file (plant.model = "physical") does not take: its STATES
# name the states and their units, its chain form's relative degree r is the order
PHYSICAL_REFUSED = ("plant.n", "plant.f", "plant.g", "plant.state_names", "plant.state_units")


def is_physical(plant) -> bool:
    """A physical plant file's model or :class:`Context` (``plant.model = "physical"``)."""
    return bool(getattr(plant, "physical", False) or getattr(plant, "derived", False))


def expand(plant) -> dict:
    """See :func:`_expand` (cached per plant: resolving a scenario asks for it a few times)."""
    user = bool(getattr(plant, "user", False) or getattr(plant, "file", None))
    names = (tuple(plant.params), tuple(plant.input_names), tuple(plant.state_names), user, is_physical(plant))
    return _expanded(*names)


@functools.lru_cache(maxsize=64)
def _expanded(params: tuple, input_names: tuple, state_names: tuple, user: bool, physical: bool = False) -> dict:
    plant = types.SimpleNamespace(
        params=params, input_names=input_names, state_names=state_names, user=user, physical=physical
    )
    return _expand(plant)


def _expand(plant) -> dict:
    """``{key: row}`` for every key a scenario of ``plant`` (a :class:`~dobtsmc.plants.base.PlantModel`, or a
    :class:`Context`) may hold: the patterns filled in with its parameters, inputs, states, the controllers and
    their overridable parameters; a user plant's own keys only for a user plant."""
    fill = {
        "<param>": tuple(q.name for q in plant.params),
        "<input>": tuple(plant.input_names),
        "<kind>": CONTROLLERS,
        "<key>": OVERRIDES,
        "<state>": tuple(plant.state_names),
    }
    out = {}
    for k in ROWS:
        if (k.user and not plant.user) or (is_physical(plant) and k.name in PHYSICAL_REFUSED):
            continue
        names = [k.name]
        for part, values in fill.items():
            names = [n.replace(part, v, 1) for n in names for v in values] if part in k.name else names
        for n in names:
            out[n] = k
    return out


def find(name: str, plant) -> "Key | None":
    """The row of the concrete key ``name`` for ``plant`` (``None``: not a key of this plant's scenarios)."""
    return expand(plant).get(name)


def key_tree(plant) -> dict:
    """The keys of :func:`expand` as nested tables (``None`` at each key): what a file and ``--set`` may name.
    A table of the expansion (``plant.nominal``, ``controller.dobtsmc``) is a table here even when empty."""
    tree: dict = {}
    for name in expand(plant):
        if name.startswith("plant.x0."):  # an entry of plant.x0's table form, not a table of the schema
            continue
        node, parts = tree, name.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node.setdefault(parts[-1], None)
    tree.setdefault("disturbance", {})  # a plant without disturbance inputs (a physical plant file may have none)
    for table in PARAM_TABLES:
        tree["plant"].setdefault(table, {})
    for kind in CONTROLLERS:
        tree["controller"].setdefault(kind, {})
    return tree


def default_of(name: str, plant) -> Any:
    """The value key ``name`` takes when left out or unset (a TOML value), :data:`ABSENT` or :data:`REQUIRED`."""
    k = find(name, plant)
    if k is None:
        raise KeyError(name)
    d = k.default
    if d is REQUIRED or d is ABSENT:
        return d
    if not isinstance(d, Derived):
        return copy.deepcopy(d)  # a list default is the caller's to change
    if d.value is not None:
        return d.value(plant)
    param = next(q for q in plant.params if q.name == name.rsplit(".", 1)[1])  # a declared parameter's own
    table = name.split(".")[1]
    return {"nominal": param.value, "variance": param.variance, "param_units": param.unit}[table]


@dataclass(frozen=True)
class Context:
    """What the keys of a scenario depend on, before its plant model is built (:func:`expand` takes it as it
    takes a :class:`~dobtsmc.plants.base.PlantModel`): the declared parameters, inputs, states and defaults."""

    params: tuple
    input_names: tuple
    state_names: tuple
    state_units: tuple
    input_unit: str
    mismatched: tuple
    user: bool = False
    input_name: str = "u"
    physical: bool = False  # a physical plant file (plant.model = "physical")
    n: int = 0  # the order of eq. (33) (a physical plant file's relative degree); 0: the number of states

    @property
    def nphys(self) -> int:
        return len(self.state_names)

    @property
    def order(self) -> int:
        return self.n or len(self.state_names)
