"""The scenario's sections as typed, frozen objects: what every module reads instead of the raw tables.

Each section is read from resolved data by one function here, which checks each key as its row of
:mod:`dobtsmc.scenario.rows` says (the message names the key, the value and the rule).  A loaded
:class:`~dobtsmc.scenario.Scenario` carries them (``scenario.sections``); a result's stored scenario
gives them back (``result.sections``, :func:`dobtsmc.scenario.read_sections`).

    >>> from dobtsmc import load_scenario
    >>> sec = load_scenario("eha-steps").sections
    >>> sec.sim.dt, sec.reference.kind, sec.reference.steps[0], sec.metrics.settle_band
    (0.001, 'steps', (1.0, 0.05), 0.0005)
    >>> sec.controller.value("controller.gain"), sec.controller.value("controller.gain", "dobtsmc")
    (30000.0, 15000.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

from ..controllers.params import PARAMS
from ..controllers.prefilter import check_bandwidth, check_profile, check_steps
from ..controllers.spec import CONTROLLERS
from ..errors import ConfigError
from ..expr import compile_expression, derivatives, time_names, value_at
from ..validate import channels as channel_list, choice, number, number_list
from .reftable import read_table
from .rows import EXPRESSION_MODES, INTEGRALS, NOISE_KINDS, OBSERVER_MODES, REFERENCE_SOURCES

__all__ = [
    "MAX_STEPS",
    "SimSection",
    "PlantSection",
    "DisturbanceSection",
    "ReferenceSection",
    "NoiseSection",
    "ControllerSection",
    "MetricsSection",
    "Sections",
    "read_sim",
    "run_samples",
    "initial_state",
    "read_plant",
    "read_disturbance",
    "read_reference",
    "read_noise",
    "read_controller",
    "read_metrics",
]

MAX_STEPS = 2 * 10**8  # RK4 steps per run (sim.t_end / sim.dt x sim.substeps): minutes per controller


def _frozen(d: dict) -> Mapping:
    return MappingProxyType(dict(d))


@dataclass(frozen=True)
class SimSection:
    """``[sim]``: the sampling, the run's length in samples, the integration and the record."""

    dt: float
    t_end: float
    substeps: int
    observer: str
    integral: str
    record_every: int
    delay: int
    nsteps: int  # samples of the run: t_end / dt (whole)
    expressions: str = "auto"  # how the engine runs the disturbance expressions (sim/codegen.py compiled_text)


@dataclass(frozen=True)
class PlantSection:
    """``[plant]`` as written (the plant model itself is :attr:`Scenario.plant`); ``x0`` in state order."""

    model: str
    x0: tuple
    mismatched_channels: tuple  # 1-based, as written
    nominal: Mapping  # every declared parameter
    params: Mapping  # the parameters the scenario sets for the simulated plant (the rest: nominal)
    variance: Mapping
    param_units: Mapping
    variation: str
    variation_signs: tuple
    variation_seed: int
    state_names: tuple
    state_units: tuple
    input_unit: str
    file: "str | None" = None
    n: "int | None" = None
    f: str = "f"
    g: str = "g"
    input_name: str = "u"

    @property
    def channels(self) -> tuple:
        """The observed mismatched channels, 0-based."""
        return tuple(i - 1 for i in self.mismatched_channels)


@dataclass(frozen=True)
class DisturbanceSection:
    """``[disturbance]``: each input's expression text and its switch-on time, in the plant's input order."""

    expressions: Mapping
    on: Mapping

    @property
    def switch_on(self) -> tuple:
        return tuple(self.on[name] for name in self.expressions)


@dataclass(frozen=True)
class ReferenceSection:
    """``[reference]``: ``kind`` ``"none"`` (regulation), ``"expression"`` (``r`` and the texts of
    ``r, r', ..., r^(n)``), ``"table"`` (``table`` a CSV file, its values ``table_data``,
    :mod:`dobtsmc.scenario.reftable`), or a command through the prefilter of ``bandwidth``: ``"steps"`` (``steps``
    as ``(t, v)`` pairs), ``"profile"`` (``profile``'s points, piecewise linear) or ``"filtered"`` (the expression
    ``r`` sampled, no derivative texts).  ``source``: where the exported controller gets ``r..r^(n)``:
    ``"scenario"`` (computed inside) or ``"input"`` (passed in)."""

    kind: str = "none"
    r: "str | None" = None
    texts: tuple = ()
    steps: tuple = ()
    bandwidth: float = 0.0
    profile: tuple = ()
    source: str = "scenario"
    table: "str | None" = None
    table_data: object = field(default=None, compare=False, repr=False)

    @property
    def external(self) -> bool:
        """``r..r^(n)`` is an input of the exported controller (``reference.source = "input"``)."""
        return self.source == "input"

    @property
    def prefiltered(self) -> bool:
        """The command runs through the kernel's prefilter (steps, a profile, a filtered expression)."""
        return self.kind in PREFILTERED

    @property
    def mode(self) -> str:
        """The controllers' reference mode (``ControllerSpec.reference``): ``"steps"`` for every prefiltered
        command (the kernel holds the prefilter and reads the command per sample), else ``kind``."""
        return "steps" if self.prefiltered else self.kind


PREFILTERED = ("steps", "profile", "filtered")  # the reference kinds whose command runs through the prefilter


@dataclass(frozen=True)
class NoiseSection:
    """``[noise]``: ``level`` as written (``kind``: a standard deviation or a variance), ``std`` the standard
    deviation per measured signal, the seed and the resolution ``quantum``."""

    level: tuple
    kind: str
    seed: int
    quantum: tuple

    @property
    def std(self) -> tuple:
        return tuple(math.sqrt(v) for v in self.level) if self.kind == "variance" else self.level


@dataclass(frozen=True)
class ControllerSection:
    """``[controller]``, ``[observer]``, ``[sensors]``: the controllers to run and every controller row's value
    as written (TOML types: a list stays a list; the checked values are the specs', ``scenario.spec(kind)``)."""

    run: tuple
    values: Mapping  # shared value of each key of controllers/params.py (and observer.*.z0)
    own: Mapping = field(default_factory=lambda: MappingProxyType({}))  # kind -> {name: value}

    def value(self, key: str, kind: "str | None" = None) -> Any:
        """Key ``key``'s value for controller ``kind`` (its own ``controller.<kind>.<name>`` if it sets one,
        else the shared one); ``kind=None``: the shared value."""
        name = key.rsplit(".", 1)[1]
        own = self.own.get(kind, {}) if kind else {}
        row = next((p for p in PARAMS if p.key == key), None)
        if row is not None and row.override and name in own:
            return own[name]
        return self.values[key]


@dataclass(frozen=True)
class MetricsSection:
    """``[metrics]``: the band window (``()``: the last half of the run), the settle band, dwell and end
    (``None``: the first disturbance switch-on after 0, else the run's end)."""

    window: tuple
    settle_band: float
    settle_dwell: float
    settle_until: "float | None"
    step_settle_fraction: float = 0.0
    tracking_bound: float = 0.0  # 0: the run status's own (dobtsmc.status.tracking_bound)


@dataclass(frozen=True)
class DesignSection:
    """``[design]``: the design bandwidth (0: auto) or settle time (0: none) the defaults of a user or physical
    plant scale with, and the robustness set of ``dobtsmc check`` and ``dobtsmc design`` (``robust_samples``
    random plants over ``plant.variance``: ``None`` = auto, from ``robust_seed``)."""

    bandwidth: float = 0.0
    settle_time: float = 0.0
    robust_samples: "int | None" = None
    robust_seed: int = 0


@dataclass(frozen=True)
class Sections:
    """Every section of one scenario, typed (``scenario.sections``, ``result.sections``)."""

    name: str
    description: str
    base: str
    plant: PlantSection
    disturbance: DisturbanceSection
    reference: ReferenceSection
    noise: NoiseSection
    sim: SimSection
    controller: ControllerSection
    metrics: MetricsSection
    design: DesignSection = DesignSection()


# ----------------------------------------------------------------------------- readers
def read_sim(sim: dict) -> SimSection:
    """``[sim]``: the sample time, the length, and the number of samples (checked here, once)."""
    dt = number("sim.dt", sim["dt"], positive=True)
    t_end = number("sim.t_end", sim["t_end"], positive=True)
    if t_end < dt:
        raise ConfigError("sim.t_end", sim["t_end"], f"must be at least sim.dt = {dt}")
    substeps = number("sim.substeps", sim["substeps"], positive=True, integer=True)
    every = number("sim.record_every", sim["record_every"], positive=True, integer=True)
    observer = choice("sim.observer", sim["observer"], OBSERVER_MODES)
    integral = choice("sim.integral", sim["integral"], INTEGRALS)
    delay = number("sim.delay", sim["delay"], nonneg=True, integer=True)
    nsteps = run_samples(t_end, dt, substeps)
    if every > nsteps:  # the record would hold t = 0 alone
        raise ConfigError(
            "sim.record_every",
            sim["record_every"],
            f"must be at most the run's {nsteps} samples (sim.t_end / sim.dt): a larger value records t = 0 alone",
        )
    if delay >= nsteps:  # the control would never reach the plant
        raise ConfigError(
            "sim.delay",
            sim["delay"],
            f"must be less than the run's {nsteps} samples (sim.t_end / sim.dt): "
            "a delay as long as the run means the control never reaches the plant",
        )
    expressions = choice("sim.expressions", sim.get("expressions", "auto"), EXPRESSION_MODES)
    return SimSection(dt, t_end, substeps, observer, integral, every, delay, nsteps, expressions)


def run_samples(t_end: float, dt: float, substeps: int) -> int:
    """Samples of the run: ``t_end / dt``, which must be whole and within :data:`MAX_STEPS` RK4 steps.

    A ``t_end`` that is not a whole number of samples is refused (not rounded): the run
    would end at another time than the scenario says.
    """
    ratio = t_end / dt
    if not math.isfinite(ratio) or ratio * substeps > MAX_STEPS:
        work = f"{ratio * substeps:.3g}" if math.isfinite(ratio * substeps) else "too many"
        raise ConfigError(
            "sim.t_end",
            t_end,
            f"with sim.dt = {dt:g} and sim.substeps = {substeps} gives {work} "
            f"RK4 steps per controller; at most {MAX_STEPS:.0e}: use a shorter sim.t_end, "
            "a larger sim.dt or fewer sim.substeps",
        )
    nsteps = int(round(ratio))
    if abs(ratio - nsteps) > 1e-6:
        lo, hi = math.floor(ratio), math.ceil(ratio)
        options = " or ".join(f"{k * dt:.10g}" for k in (lo, hi) if k >= 1)
        raise ConfigError(
            "sim.t_end",
            t_end,
            f"is not a whole number of samples of sim.dt = {dt:g} ({ratio:.6g} samples); use {options}",
        )
    return nsteps


def initial_state(plant, x0: object) -> tuple:
    """``plant.x0``: a list in state order, or a table by state name (every state given)."""
    if isinstance(x0, dict):
        names = plant.state_names
        if set(x0) != set(names):
            raise ConfigError(
                "plant.x0",
                x0,
                f"must be a list of {plant.nphys} numbers or a table of every state ({', '.join(names)})",
            )
        x0 = [x0[name] for name in names]
    return tuple(number_list("plant.x0", x0, plant.nphys))


def read_plant(plant, pl: dict) -> PlantSection:
    """``[plant]`` (the parameter tables' values are checked with the arrays, :func:`~dobtsmc.plants.arrays.plant_params`)."""
    x0 = initial_state(plant, pl["x0"])
    mis = pl.get("mismatched_channels", [i + 1 for i in plant.mismatched])
    if not isinstance(mis, list):  # a file's value is a TOML array
        raise ConfigError(
            "plant.mismatched_channels", mis, f"must be a list of distinct integers in [1, {plant.n - 1}]"
        )
    channels = channel_list("plant.mismatched_channels", mis, plant.n, base=1)
    user = plant.file is not None
    canonical = user and plant.kind == "canonical"
    return PlantSection(
        model=pl["model"],
        x0=x0,
        mismatched_channels=tuple(i + 1 for i in channels),
        nominal=_frozen(pl.get("nominal") or {}),
        params=_frozen(pl.get("params") or {}),
        variance=_frozen(pl.get("variance") or {}),
        param_units=_frozen({q.name: q.unit for q in plant.params}),
        variation=pl.get("variation", "nominal"),
        variation_signs=tuple(pl.get("variation_signs") or ()),
        variation_seed=pl.get("variation_seed", 0),
        state_names=tuple(plant.state_labels or plant.state_names),
        state_units=tuple(plant.state_units),
        input_unit=plant.input_unit,
        input_name=plant.input_name,
        file=plant.file if user else None,
        n=plant.n if canonical else None,
        f=plant.f,
        g=plant.g,
    )


def read_disturbance(plant, dist: dict) -> DisturbanceSection:
    """``[disturbance]``: each input's expression (checked by :mod:`dobtsmc.expr`) and its switch-on time."""
    expressions, on = {}, {}
    for name in plant.input_names:
        expr = dist.get(name, "0")
        compile_expression(f"disturbance.{name}", expr, names=plant.expression_names())  # validates
        expressions[name] = str(expr)
        on[name] = number(f"disturbance.{name}_on", dist.get(f"{name}_on", 0.0))
    return DisturbanceSection(_frozen(expressions), _frozen(on))


def read_reference(plant, ref: dict, dt: float, t_end: float = math.inf) -> ReferenceSection:
    """``[reference]``.  ``reference.r`` alone: the texts of ``r, r', ..., r^(n)`` (:func:`dobtsmc.expr.derivatives`),
    each checked by :mod:`dobtsmc.expr` and finite at ``t = 0``; ``reference.r`` with ``reference.bandwidth``: the
    expression sampled as the prefilter's command (any function of the table, ``min``, ``max``, ``clip`` too: the
    filter supplies the derivatives); ``reference.steps`` or ``reference.profile`` with ``reference.bandwidth``
    (``0 < w < pi / dt``): the prefilter's command; ``reference.table``: a CSV file covering ``[0, t_end]``
    (:func:`dobtsmc.scenario.reftable.read_table`); ``reference.source``: ``"scenario"`` or ``"input"`` (an
    unfiltered expression or a table only).  (The plant's limits: :func:`dobtsmc.scenario.validate.check_reference`.)"""
    if not ref:
        return ReferenceSection()
    source = choice("reference.source", ref.get("source", "scenario"), REFERENCE_SOURCES)
    given = [k for k in ("r", "steps", "profile", "table") if k in ref]
    if len(given) != 1:
        if not given and source == "input":
            raise ConfigError(
                "reference.source",
                source,
                "'input' needs the reference simulate and the golden vectors use: reference.r or reference.table",
            )
        raise ConfigError(
            "reference",
            ref,
            "must set exactly one of reference.r (an expression), reference.steps, reference.profile, reference.table",
        )
    if "bandwidth" in ref and "table" in ref:
        raise ConfigError(
            "reference.bandwidth",
            ref["bandwidth"],
            "is for the prefilter only (reference.steps, reference.profile or reference.r to filter)",
        )
    if given == ["r"] and "bandwidth" not in ref:
        texts = tuple(derivatives("reference.r", ref["r"], plant.n))
        for k, text in enumerate(texts):
            compile_expression("reference.r", text, plant.n)  # validates (t only: no state in a reference)
            value = value_at(text, 0.0)
            if value is None or not math.isfinite(value):
                raise ConfigError("reference.r", ref["r"], f"must be finite at t = 0 with its derivatives (r^({k}))")
        return ReferenceSection("expression", str(ref["r"]), texts, source=source)
    if "table" in ref:
        table = read_table(ref["table"], plant.n, t_end)
        return ReferenceSection("table", source=source, table=str(ref["table"]), table_data=table)
    if source == "input":
        raise ConfigError(
            "reference.source",
            source,
            f"is for reference.r or reference.table (an unfiltered r): reference.{given[0]} with reference.bandwidth is the "
            "filtered form, whose command is already an input (P_set_command, the FMU's r_cmd)",
        )
    return _prefiltered(ref, given[0], dt)


def _prefiltered(ref: dict, given: str, dt: float) -> ReferenceSection:
    """The prefiltered ``[reference]``: ``reference.<given>`` (``r``, ``profile`` or ``steps``) as the command of the
    prefilter of ``reference.bandwidth`` (``0 < w < pi / dt``)."""
    if "bandwidth" not in ref:
        raise ConfigError("reference.bandwidth", None, f"must be given with reference.{given} (rad/s, the prefilter's)")
    bandwidth = check_bandwidth(ref["bandwidth"], dt)
    if given == "r":
        compile_expression("reference.r", ref["r"], names=time_names())  # validates (t only: a command of time)
        value = value_at(str(ref["r"]), 0.0)
        if value is None or not math.isfinite(value):
            raise ConfigError("reference.r", ref["r"], "must be finite at t = 0 (the prefilter's command)")
        return ReferenceSection("filtered", str(ref["r"]), bandwidth=bandwidth)
    if given == "profile":
        points = check_profile(ref["profile"])
        return ReferenceSection("profile", profile=tuple((float(t), float(v)) for t, v in points), bandwidth=bandwidth)
    steps = check_steps(ref["steps"])
    return ReferenceSection("steps", steps=tuple((float(t), float(v)) for t, v in steps), bandwidth=bandwidth)


def read_noise(plant, noise: dict) -> NoiseSection:
    """``[noise]``: the level per measured signal, how it is read, the seed and the quantum."""
    level = number_list("noise.level", noise["level"], plant.nphys, nonneg=True)
    kind = choice("noise.kind", noise["kind"], NOISE_KINDS)
    seed = number("noise.seed", noise["seed"], nonneg=True, integer=True)
    quantum = number_list("noise.quantum", noise["quantum"], plant.nphys, nonneg=True)
    return NoiseSection(tuple(level), kind, seed, tuple(quantum))


def read_controller(data: dict) -> ControllerSection:
    """``[controller]``, ``[observer]``, ``[sensors]``: ``controller.run`` checked; the rest as written (the
    specs check each value under the key it came from)."""
    from .rows import CONTROLLER_ROWS

    values = {k.name: _get(data, k.name) for k in CONTROLLER_ROWS}
    values.update({k: _get(data, k) for k in ("observer.dob.z0", "observer.eso.z0")})
    run = data["controller"]["run"]
    if not isinstance(run, list) or not run or any(r not in CONTROLLERS for r in run):
        raise ConfigError("controller.run", run, f"must be a non-empty list of {', '.join(CONTROLLERS)}")
    own = {kind: _frozen(data["controller"].get(kind) or {}) for kind in CONTROLLERS}
    return ControllerSection(tuple(run), _frozen(values), _frozen(own))


def read_metrics(met: dict, sim: SimSection) -> MetricsSection:
    """``[metrics]``: the window (inside the run, on recorded samples), the settling band and dwell."""
    w = met["window"]
    if w != []:
        w = number_list("metrics.window", w, 2, nonneg=True)
        if not w[0] < w[1]:
            raise ConfigError("metrics.window", met["window"], "must be [t0, t1] with t0 < t1")
        _check_window(met["window"], w, sim.dt, sim.nsteps, sim.record_every)
    band = number("metrics.settle_band", met["settle_band"], positive=True)
    dwell = number("metrics.settle_dwell", met["settle_dwell"], nonneg=True)
    until = None
    if met["settle_until"] != []:
        until = number("metrics.settle_until", met["settle_until"], positive=True)
    frac = number("metrics.step_settle_fraction", met["step_settle_fraction"], nonneg=True)
    bound = number("metrics.tracking_bound", met["tracking_bound"], nonneg=True)
    return MetricsSection(tuple(w), band, dwell, until, frac, bound)


def read_design(des: dict) -> DesignSection:
    """``[design]``: a bandwidth or a settle time (not both), the robustness set's size and seed."""
    bw = number("design.bandwidth", des["bandwidth"], nonneg=True)
    ts = number("design.settle_time", des["settle_time"], nonneg=True)
    if bw > 0 and ts > 0:
        raise ConfigError("design.settle_time", ts, f"must be 0 when design.bandwidth is given ({bw:g}): give one wish")
    n = des["robust_samples"]
    if n != "auto":
        n = number("design.robust_samples", n, nonneg=True, integer=True)
        if n > 1000:
            raise ConfigError("design.robust_samples", n, "must be an integer in [0, 1000] or 'auto'")
    seed = number("design.robust_seed", des["robust_seed"], nonneg=True, integer=True)
    return DesignSection(bw, ts, None if n == "auto" else int(n), int(seed))


def _check_window(given, w, dt, nsteps, every):
    """The metrics window must hold at least one recorded sample of the run."""
    h = every * dt
    last = nsteps // every
    first = max(0, math.ceil(w[0] / h - 1e-9))
    if first > last or first * h > w[1] * (1 + 1e-12) + 1e-15:
        raise ConfigError(
            "metrics.window",
            given,
            f"holds no recorded sample of the run [0, {last * h:g}] s "
            f"(recorded every {h:g} s); choose [t0, t1] inside the run",
        )


def _get(data: dict, key: str) -> Any:
    """The value at the dotted ``key`` of resolved data (every key of a row is there once resolved)."""
    node = data
    for part in key.split("."):
        node = node[part]
    return node
