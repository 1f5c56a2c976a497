"""Scenarios: TOML data -> validated, frozen objects.  Configuration is data only.

A scenario file is TOML.  It may name a built-in ``base`` (``"numerical"``,
``"eha"``) whose values it overrides; every key must exist in that base (see
``dobtsmc show NAME`` for the full list).  ``--set KEY=VALUE`` overrides one dotted
key; VALUE is read as a TOML value, else as a string.  Expressions (disturbances)
are checked by :mod:`dobtsmc.expr`; nothing is ever evaluated as text.
"""

from __future__ import annotations

import copy
import difflib
import functools
import math
import os
import sys
import tomllib
import types
from dataclasses import dataclass
from importlib import resources

import numpy as np
import tomli_w

from .controllers.params import ESTIMATORS, KEEPS, OVERRIDES, PARAMS, fill_defaults, kalman_q, lookup
from .controllers.signals import record_signals
from .controllers.spec import CONTROLLERS, ControllerSpec
from .errors import ConfigError
from .expr import compile_expression, derivatives, expression_code, value_at
from .controllers.prefilter import check_bandwidth, check_steps
from .plants import registry
from .validate import channels as channel_list, choice, number, number_list, str_list

# [reference]: r = "expression of t", or steps = [[t0, v0], ...] with bandwidth (rad/s) through the prefilter;
# absent: regulation (r = 0)
REFERENCE_KEYS = ("r", "steps", "bandwidth")
OVERRIDE_KEYS = OVERRIDES  # the keys of a controller's own table controller.<kind> (controllers/params.py)
MAX_STEPS = 2 * 10**8  # RK4 steps per run (sim.t_end / sim.dt x sim.substeps): minutes per controller
OBSERVER_MODES = ("continuous", "discrete")
INTEGRALS = ("sample", "rk4")
NOISE_KINDS = ("std", "variance")


@functools.lru_cache(maxsize=None)
def _builtin_names():
    return tuple(
        sorted(p.name[:-5] for p in resources.files("dobtsmc.scenarios").iterdir() if p.name.endswith(".toml"))
    )


def builtin_names() -> list:
    """Names of the built-in scenarios."""
    return list(_builtin_names())


def suggest(word: object, choices) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices`` (difflib), else ``""``."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def read_builtin(name: str) -> dict:
    """A fresh copy of the built-in scenario ``name`` as read (before any override)."""
    return copy.deepcopy(_parse_builtin(name))


@functools.lru_cache(maxsize=None)
def _parse_builtin(name):
    path = resources.files("dobtsmc.scenarios") / f"{name}.toml"
    if not path.is_file():
        raise ConfigError("scenario", name, f"is neither a file nor a built-in scenario ({', '.join(builtin_names())})")
    data = tomllib.loads(path.read_text())
    if "base" in data:  # a built-in variant (numerical-tracking): its keys over another built-in's
        data = _overlay(read_builtin(data.pop("base")), data)
    return fill_defaults(data)  # a controller key the file leaves out: its row's default


def _overlay(base: dict, over: dict) -> dict:
    """``base`` with ``over``'s keys set (tables merged key by key), in place."""
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _overlay(base[k], v)
        else:
            base[k] = v
    return base


_BODIES: dict = {}


def builtin_bodies(plant) -> set:
    """The engine's ``disturbances`` bodies of the built-in scenarios of ``plant``'s model (from their files)."""
    if plant.model_id not in _BODIES:
        bodies = set()
        for name in builtin_names():
            data = _parse_builtin(name)
            if data.get("plant", {}).get("model") == plant.model_id:
                dist = data.get("disturbance", {})
                bodies.add(expression_code(plant, {k: str(dist.get(k, "0")) for k in plant.input_names})[0])
        _BODIES[plant.model_id] = bodies
    return _BODIES[plant.model_id]


NESTED = "arrays or tables nested too deeply (Python's recursion limit)"


def parse_toml_text(text, where) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("scenario", where, f"is not valid TOML ({exc})") from None
    except ValueError as exc:  # an integer beyond Python's digit limit (sys.get_int_max_str_digits)
        raise ConfigError("scenario", where, f"cannot be read: {str(exc).splitlines()[0]}") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise ConfigError("scenario", where, f"cannot be read: {NESTED}") from None


def parse_value(text) -> object:
    """A ``--set`` value: TOML if it parses as one, else the raw string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):  # not TOML (or nested thousands deep): the raw string
        return text
    except ValueError:  # an integer of more digits than Python converts (4300 by default)
        raise ConfigError(
            "--set",
            text,
            f"holds a number of {len(text)} characters; at most {sys.get_int_max_str_digits() or 'any'} digits are read",
        ) from None


def parse_set(item) -> tuple:
    """Split ``KEY=VALUE`` into ``(key, value)``."""
    if "=" not in item:
        raise ConfigError("--set", item, "must be KEY=VALUE with a dotted KEY, e.g. sim.dt=1e-4")
    key, _, val = item.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError("--set", item, "must be KEY=VALUE with a dotted KEY, e.g. sim.dt=1e-4")
    return key, parse_value(val.strip())


def _merge(base, over, schema, prefix=""):
    """Recursively override ``base`` with ``over``; unknown keys are errors."""
    for k, v in over.items():
        key = f"{prefix}{k}"
        if k not in schema and prefix in tuple(f"plant.{t}." for t in registry.param_tables()):
            raise ConfigError(key, v, _not_a_parameter(schema))
        if k not in schema:
            allowed = (", ".join(sorted(schema)) if isinstance(schema, dict) else "") or "none"
            hint = suggest(k, schema) if isinstance(schema, dict) else ""
            raise ConfigError(key, v, f"is not a known key here{hint} (allowed keys: {allowed})")
        if isinstance(schema[k], dict):
            if not isinstance(v, dict):
                raise ConfigError(key, v, "must be a table")
            base.setdefault(k, {})
            _merge(base[k], v, schema[k], key + ".")
        else:
            base[k] = v


def _schema_for(base):
    """Allowed keys: those of the base, plus the free per-controller override tables."""
    schema = copy.deepcopy(base)
    names = list(base["plant"].get("nominal", {}))  # the plant's declared parameters
    for table in registry.param_tables():
        schema["plant"][table] = {k: None for k in names}
    for name in CONTROLLERS:
        schema["controller"][name] = {k: None for k in OVERRIDE_KEYS}
    schema.setdefault("reference", {k: None for k in REFERENCE_KEYS})  # absent: regulation (r = 0)
    return schema


def _set_dotted(tree, key, value, schema):
    parts = key.split(".")
    node, sch = tree, schema
    for i, part in enumerate(parts[:-1]):
        if not isinstance(sch, dict) or part not in sch or not isinstance(sch[part], dict):
            hint = suggest(part, [k for k, v in sch.items() if isinstance(v, dict)]) if isinstance(sch, dict) else ""
            raise ConfigError(
                key,
                value,
                f"is not a known key ('{'.'.join(parts[: i + 1])}' is not a table){hint}; "
                "see `dobtsmc show` for the keys",
            )
        node = node.setdefault(part, {})
        sch = sch[part]
    last = parts[-1]
    if isinstance(sch, dict) and last not in sch and parts[:-1] in (["plant", t] for t in registry.param_tables()):
        raise ConfigError(key, value, _not_a_parameter(sch))
    if not isinstance(sch, dict) or last not in sch:
        hint = suggest(last, sch) if isinstance(sch, dict) else ""
        if hint:
            hint = hint.replace("'", f"'{'.'.join(parts[:-1])}.", 1) if len(parts) > 1 else hint
        raise ConfigError(key, value, f"is not a known key{hint}; see `dobtsmc show` for the keys")
    if isinstance(sch[last], dict):
        raise ConfigError(key, value, "is a table, not a value")
    node[last] = value


def _not_a_parameter(names) -> str:
    """The rule for an unknown parameter name: the plant's parameters, in their order."""
    return f"is not a parameter of this plant; its parameters: {', '.join(names) or 'none'}"


def _user_data(source) -> tuple:
    """The user's own data (before the base is merged in) and where it came from (for messages, the name)."""
    if isinstance(source, dict):
        return copy.deepcopy(source), "scenario"
    if isinstance(source, (str, os.PathLike)) and os.path.isfile(source):
        try:
            with open(source, "rb") as fh:
                text = fh.read().decode()
        except OSError as exc:
            raise ConfigError("scenario", str(source), f"cannot be read ({exc.strerror})") from None
        except UnicodeDecodeError as exc:
            raise ConfigError(
                "scenario",
                str(source),
                f"is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at position {exc.start}); save it as UTF-8",
            ) from None
        user = parse_toml_text(text, str(source))
        pf = user.get("plant", {}).get("file") if isinstance(user.get("plant"), dict) else None
        if isinstance(pf, str) and pf and not os.path.isabs(pf):  # relative to the scenario file
            user["plant"]["file"] = os.path.join(os.path.dirname(os.path.abspath(source)), pf)
        return user, str(source)
    if isinstance(source, str) and source in builtin_names():
        return {"base": source}, source
    if isinstance(source, (str, os.PathLike)) and os.path.exists(source):  # a folder, a device, a pipe
        raise ConfigError("scenario", str(source), "is not a regular file: give a TOML file or a built-in name")
    if isinstance(source, str) and (source.endswith(".toml") or os.sep in source):
        raise ConfigError("scenario", str(source), "no such file")
    raise ConfigError(
        "scenario",
        str(source),
        f"is neither a file nor a built-in scenario "
        f"({', '.join(builtin_names())}){suggest(str(source), builtin_names())}",
    )


def resolve(source, sets=()) -> dict:
    """Resolved scenario data (nested dict) from a built-in name or a TOML file.

    Parameters
    ----------
    source : str, path or dict
        Built-in name (:func:`builtin_names`), path to a TOML file, or a dict with
        the same content.
    sets : iterable of (key, value) or "KEY=VALUE"
        Dotted-key overrides applied last.
    """
    user, where = _user_data(source)
    base_name = user.pop("base", None)
    if base_name is None:
        model = user.get("plant", {}).get("model", "numerical-v1")
        base_name = registry.base_scenario_for(model)
    if not isinstance(base_name, str) or base_name not in builtin_names():
        raise ConfigError("base", base_name, f"must be a built-in scenario ({', '.join(builtin_names())})")
    data = read_builtin(base_name)
    data["base"] = base_name
    model = user.get("plant", {}).get("model", data["plant"]["model"])
    registry.adapt_defaults(data, model, user.get("plant", {}))
    schema = _schema_for(data)
    schema["base"] = None
    _merge(data, user, schema)
    for item in sets:
        key, value = parse_set(item) if isinstance(item, str) else item
        if key == "base" and value != base_name:  # the base was merged in already: it cannot change now
            raise ConfigError(
                key, value, f"is the scenario's base ({base_name!r}); choose another in the file, not with --set"
            )
        _set_dotted(data, key, value, schema)
    if where != "scenario" and "name" not in user:
        data["name"] = os.path.splitext(os.path.basename(where))[0] if os.path.isfile(where) else where
    return data


@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario.  Build with :func:`load_scenario`.

    Attributes
    ----------
    data : dict
        The full resolved scenario (what ``dobtsmc show`` prints).
    plant : PlantModel
    controllers : tuple of str
        The controllers to run by default.
    """

    data: dict
    plant: object
    controllers: tuple
    specs: dict
    x0: np.ndarray
    p: np.ndarray
    pn: np.ndarray
    expressions: dict
    switch_on: np.ndarray
    noise_std: np.ndarray
    quantum: np.ndarray
    dt: float
    t_end: float
    nsteps: int
    reference: tuple = ()

    @property
    def name(self) -> str:
        return self.data.get("name", "scenario")

    @property
    def builtin_expressions(self) -> bool:
        """Whether the disturbance expressions have the structure of a built-in scenario's of this plant
        (numbers aside): the engine compiles those into the loop as text, any other through its small machine."""
        body = expression_code(self.plant, self.expressions)[0]
        return self.plant.file is None and body in builtin_bodies(self.plant)

    def spec(self, controller) -> ControllerSpec:
        """The :class:`ControllerSpec` of one controller."""
        if controller not in self.specs:
            raise ConfigError("--controller", controller, f"must be one of {', '.join(CONTROLLERS)}")
        return self.specs[controller]

    def to_toml(self) -> str:
        """The full resolved scenario as TOML text (round-trips through :func:`load_scenario`)."""
        return tomli_w.dumps(self.data)

    def parameter_table(self) -> str:
        """The plant's parameters as TOML comment lines: name, nominal value (the controller's model),
        the simulated plant's value and the unit (what ``dobtsmc show`` prints first)."""
        params = self.plant.params
        if not params:
            return "# the plant declares no parameters\n"
        w = max(len(q.name) for q in params)
        lines = [
            f"# plant parameters ({len(params)}, in their fixed order): nominal = plant.nominal (the controller's "
            "model), plant = the simulated plant (plant.params, plant.variation)"
        ]
        for i, q in enumerate(params):
            mark = "" if float(self.p[i]) == float(self.pn[i]) else "  (differs)"
            lines.append(
                f"#   {q.name:{w}s}  nominal {float(self.pn[i]):<12.6g} plant {float(self.p[i]):<12.6g} {q.unit}{mark}"
            )
        return "\n".join(lines) + "\n"

    def replace(self, sets) -> "Scenario":
        """A new scenario with dotted-key overrides applied (e.g. for sweeps)."""
        return load_scenario(self.data, sets)


def load_scenario(source, sets=()) -> Scenario:
    """Load, resolve and validate a scenario.

    Parameters
    ----------
    source : str, path or dict
        Built-in name (``"numerical"``, ``"eha"``), a TOML file, or resolved data.
    sets : iterable
        ``"KEY=VALUE"`` strings or ``(key, value)`` pairs.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        For any value that is not allowed (the message names key, value and rule).

    Examples
    --------
    >>> sc = load_scenario("numerical", ["sim.t_end=2"])
    >>> sc.t_end, sc.controllers
    (2.0, ('tsmc', 'esosmc', 'dobtsmc'))
    """
    data = resolve(source, sets)
    plant = registry.plant_model(data["plant"])
    dt, t_end, nsteps = _sim_section(data["sim"])
    x0, p, pn, channels = _plant_section(plant, data["plant"])
    expressions, on = _disturbance_section(plant, data["disturbance"])
    ref_kind, reference, bandwidth = _reference_section(plant, data.get("reference", {}), dt, t_end)
    std, quantum = _noise_section(plant, data["noise"])
    run = data["controller"]["run"]
    if not isinstance(run, list) or not run or any(r not in CONTROLLERS for r in run):
        raise ConfigError("controller.run", run, f"must be a non-empty list of {', '.join(CONTROLLERS)}")
    sensing = (plant, x0, pn, std)
    specs = {
        kind: _controller_spec(data, kind, plant.n, dt, channels, plant.nphys, (ref_kind, bandwidth), sensing)
        for kind in CONTROLLERS
    }
    _metrics_section(data["metrics"], dt, nsteps, int(data["sim"]["record_every"]))
    sc = Scenario(
        data=data,
        plant=plant,
        controllers=tuple(run),
        specs=specs,
        x0=x0,
        p=p,
        pn=pn,
        expressions=expressions,
        switch_on=np.array(on, dtype=np.float64),
        noise_std=std,
        quantum=quantum,
        dt=dt,
        t_end=t_end,
        nsteps=nsteps,
        reference=reference,
    )
    check_memory(sc)
    return sc


def _sim_section(sim: dict) -> tuple:
    """``[sim]``: the sample time, the length, and the number of samples (checked here, once)."""
    dt = number("sim.dt", sim["dt"], positive=True)
    t_end = number("sim.t_end", sim["t_end"], positive=True)
    if t_end < dt:
        raise ConfigError("sim.t_end", sim["t_end"], f"must be at least sim.dt = {dt}")
    substeps = number("sim.substeps", sim["substeps"], positive=True, integer=True)
    every = number("sim.record_every", sim["record_every"], positive=True, integer=True)
    choice("sim.observer", sim["observer"], OBSERVER_MODES)
    choice("sim.integral", sim["integral"], INTEGRALS)
    delay = number("sim.delay", sim["delay"], nonneg=True, integer=True)
    nsteps = _steps(t_end, dt, substeps)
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
    return dt, t_end, nsteps


def _plant_section(plant, plant_sec: dict) -> tuple:
    """``[plant]``: the initial state, the physical and nominal parameters, the observed channels (0-based)."""
    x0 = np.array(number_list("plant.x0", plant_sec["x0"], plant.nphys), dtype=np.float64)
    p, pn = registry.plant_params(plant, plant_sec)
    registry.check_user_plant(plant, x0, p, pn)
    registry.check_x0(plant, x0, p)
    mis = plant_sec.get("mismatched_channels", [i + 1 for i in plant.mismatched])
    if not isinstance(mis, list):  # a file's value is a TOML array
        raise ConfigError(
            "plant.mismatched_channels", mis, f"must be a list of distinct integers in [1, {plant.n - 1}]"
        )
    return x0, p, pn, channel_list("plant.mismatched_channels", mis, plant.n, base=1)


def _disturbance_section(plant, dist: dict) -> tuple:
    """``[disturbance]``: each input's expression (checked by :mod:`dobtsmc.expr`) and its switch-on time."""
    expressions, on = {}, []
    for name in plant.input_names:
        expr = dist.get(name, "0")
        compile_expression(f"disturbance.{name}", expr, names=plant.expression_names())  # validates
        expressions[name] = str(expr)
        on.append(number(f"disturbance.{name}_on", dist.get(f"{name}_on", 0.0)))
    return expressions, on


def _reference_section(plant, ref: dict, dt: float, t_end: float) -> tuple:
    """``[reference]``: ``(kind, texts, bandwidth)``.  ``reference.r``: the texts of ``r, r', ..., r^(n)``
    (:func:`dobtsmc.expr.derivatives`), each checked by :mod:`dobtsmc.expr` and finite at ``t = 0``;
    ``reference.steps`` with ``reference.bandwidth`` (``0 < w < pi / dt``): the prefilter's command.
    A plant with a stroke (the EHA) refuses a reference that leaves it."""
    if not ref:
        return "none", (), 0.0
    if ("r" in ref) == ("steps" in ref):
        raise ConfigError("reference", ref, "must set exactly one of reference.r (an expression) and reference.steps")
    if "r" in ref:
        if "bandwidth" in ref:
            raise ConfigError("reference.bandwidth", ref["bandwidth"], "is for reference.steps (the prefilter) only")
        texts = tuple(derivatives("reference.r", ref["r"], plant.n))
        for k, text in enumerate(texts):
            compile_expression("reference.r", text, plant.n)  # validates (t only: no state in a reference)
            value = value_at(text, 0.0)
            if value is None or not math.isfinite(value):
                raise ConfigError("reference.r", ref["r"], f"must be finite at t = 0 with its derivatives (r^({k}))")
        _check_stroke(plant, "reference.r", ref["r"], _sampled(texts[0], t_end))
        return "expression", texts, 0.0
    steps = check_steps(ref["steps"])
    if "bandwidth" not in ref:
        raise ConfigError("reference.bandwidth", None, "must be given with reference.steps (rad/s, the prefilter's)")
    bandwidth = check_bandwidth(ref["bandwidth"], dt)
    _check_stroke(plant, "reference.steps", ref["steps"], [v for _, v in steps])
    return "steps", (), bandwidth


def _sampled(text: str, t_end: float, count: int = 4001) -> list:
    """``text`` at ``count`` evenly spaced times of ``[0, t_end]`` (``nan`` where it cannot be computed)."""
    return [value_at(text, t) for t in np.linspace(0.0, t_end, count)]


def _check_stroke(plant, key: str, given, values) -> None:
    """A reference for ``x1`` within the plant's stroke (``PlantModel.x1_limit``; none: any).  The prefilter
    has no overshoot (every pole at ``-w``), so a step reference stays within its commands and 0."""
    limit = stroke_of(plant)
    if limit is None:
        return
    if any(v is None or not abs(v) <= limit for v in values):
        raise ConfigError(key, given, f"must stay within the stroke +-{limit:g} of x1 (plants/eha.py STROKE)")


def stroke_of(plant) -> "float | None":
    """The end stops of ``x1`` of a built-in plant (the EHA's ``STROKE``), else ``None``."""
    if plant.model_id == "eha-v1":
        from .plants.eha import STROKE

        return float(STROKE)
    return None


def _noise_section(plant, noise: dict) -> tuple:
    """``[noise]``: the standard deviation per measured signal and the quantum."""
    level = np.array(number_list("noise.level", noise["level"], plant.nphys, nonneg=True))
    kind = choice("noise.kind", noise["kind"], NOISE_KINDS)
    number("noise.seed", noise["seed"], nonneg=True, integer=True)
    quantum = np.array(number_list("noise.quantum", noise["quantum"], plant.nphys, nonneg=True))
    return (np.sqrt(level) if kind == "variance" else level), quantum


def _metrics_section(met: dict, dt: float, nsteps: int, every: int) -> None:
    """``[metrics]``: the window (inside the run, on recorded samples), the settling band and dwell."""
    w = met["window"]
    if w != []:
        w = number_list("metrics.window", w, 2, nonneg=True)
        if not w[0] < w[1]:
            raise ConfigError("metrics.window", met["window"], "must be [t0, t1] with t0 < t1")
        _check_window(met["window"], w, dt, nsteps, every)
    number("metrics.settle_band", met["settle_band"], positive=True)
    number("metrics.settle_dwell", met["settle_dwell"], nonneg=True)
    if met["settle_until"] != []:
        number("metrics.settle_until", met["settle_until"], positive=True)


def _controller_spec(data, kind, n, dt, channels, nphys, reference=("none", 0.0), sensing=None):
    """The :class:`ControllerSpec` of ``kind``: one value per row of ``controllers/params.py``
    (``controller.<kind>.<name>`` wins over ``controller.<name>``, :func:`~dobtsmc.controllers.params.lookup`);
    the spec checks every value once, under the key it came from.  ``sensing = (plant, x0, pn, std)``: the
    sensor set (:mod:`dobtsmc.sensors`) and, when it leaves states out, the estimator's design."""
    obs = data["observer"]
    values, keys = {}, {}
    for p in PARAMS:
        if p.scenario:
            keys[p.field], values[p.field] = lookup(data, kind, p)
    values.update(_estimator(values, n, dt, channels, sensing))
    return ControllerSpec(
        kind=kind,
        n=n,
        Ts=dt,
        channels=channels,
        **values,
        dob_z0=_z0list("observer.dob.z0", obs["dob"]["z0"], n + 1, len(channels)),
        eso_z0=_z0list("observer.eso.z0", obs["eso"]["z0"], 2, len(channels)),
        ny=nphys,
        reference=reference[0],
        ref_bandwidth=reference[1],
        keys=tuple(keys.items()),
    )


def _estimator(values: dict, n: int, dt: float, channels, sensing) -> dict:
    """The spec's sensor-set fields: the output chain for ``levant``; the Kalman design's ``kf_*`` for ``kalman``."""
    from . import sensors

    names = tuple(str_list("sensors.measured", values["measured"]))
    estimator = choice("observer.estimator", values["estimator"], ESTIMATORS)
    q = kalman_q("observer.kalman.q", values["kalman_q"], n)
    if sensing is None or (not names and values["feedback"] != "output"):
        if estimator == "kalman":
            raise ConfigError("observer.estimator", estimator, "needs sensors.measured to leave a state out")
        return {}
    plant, x0, pn, std = sensing
    if values["feedback"] == "output" and not names:  # today's output feedback: the Levant chain, nothing to design
        if estimator == "kalman":
            raise ConfigError(
                "observer.estimator", estimator, "is not for controller.feedback = 'output' (the Levant chain)"
            )
        return {}
    model = _nominal_model(plant, n, channels)
    sset = sensors.resolve(plant, names, estimator, values["feedback"], x0, pn, model)
    if sset.estimator == "levant":
        return {"feedback": "output"}
    if sset.complete:
        if estimator == "kalman":
            raise ConfigError("observer.estimator", estimator, "needs sensors.measured to leave a state out")
        return {}
    kq = tuple(float(x) for x in q)
    like = types.SimpleNamespace(
        n=n,
        Ts=dt,
        channels=channels,
        kalman_r=values["kalman_r"],
        kalman_bw=values["kalman_bw"],
        kalman_keep=choice("observer.kalman.keep", values["kalman_keep"], KEEPS),
    )
    est = sensors.kalman(plant, like, sset, np.asarray(std, dtype=np.float64), x0, pn, model, kq)
    return {"kf_meas": est.meas, "kf_chan": est.chan, "kf_gain": est.gain}


def _nominal_model(plant, n: int, channels):
    """The kernel module of a plain state-feedback structure: its ``plant_canonical``, ``plant_f``, ``plant_g``."""
    from .controllers.kernel import load_kernel
    from .controllers.layout import Layout

    return load_kernel(Layout(n, plant.nphys, tuple(channels)), plant)


# ----------------------------------------------------------------------------- size of a run
def _steps(t_end, dt, substeps):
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


def available_memory() -> "int | None":
    """Bytes a new allocation may take: the least of :func:`memory_limits`, or ``None`` if none is known."""
    limits = memory_limits()
    return min(limits.values()) if limits else None


def memory_limits() -> dict:
    """What bounds a new allocation, in bytes, by what sets it.

    The machine's ``MemAvailable``; the address-space limit (``ulimit -v``, ``RLIMIT_AS``)
    less what the process already maps; a control group's ``memory.max`` (v2) or
    ``memory.limit_in_bytes`` (v1) less its current use.
    """
    limits = {}
    meminfo = _read_fields("/proc/meminfo")
    if "MemAvailable" in meminfo:
        limits["the machine's available memory"] = meminfo["MemAvailable"] * 1024
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            mapped = _read_fields("/proc/self/status").get("VmSize", 0) * 1024
            limits["the address-space limit (ulimit -v)"] = max(0, soft - mapped)
    except (ImportError, OSError, ValueError):
        pass
    for limit, used in _cgroup_files():
        try:
            with open(limit) as fh:
                cap = fh.read().strip()
            with open(used) as fh:
                now = int(fh.read().strip())
        except (OSError, ValueError):
            continue
        if cap.isdigit() and int(cap) < 2**60:  # "max" or a huge number: no limit
            limits["the container's memory limit (cgroup)"] = max(0, int(cap) - now)
            break
    return limits


def _read_fields(path):
    """``{name: first number}`` of a ``Name: value ...`` file such as /proc/meminfo ({} if unreadable)."""
    out = {}
    try:
        with open(path) as fh:
            for line in fh:
                name, _, rest = line.partition(":")
                parts = rest.split()
                if parts and parts[0].isdigit():
                    out[name.strip()] = int(parts[0])
    except OSError:
        pass
    return out


def _cgroup_files():
    """``(limit, usage)`` file pairs of this process's memory control group (v2, then v1)."""
    rel = ""
    try:
        with open("/proc/self/cgroup") as fh:
            for line in fh:
                fields = line.strip().split(":", 2)
                if len(fields) == 3 and fields[0] == "0":
                    rel = fields[2].lstrip("/")
    except OSError:
        pass
    roots = [os.path.join("/sys/fs/cgroup", rel), "/sys/fs/cgroup"]
    pairs = [(os.path.join(r, "memory.max"), os.path.join(r, "memory.current")) for r in roots]
    v1 = "/sys/fs/cgroup/memory"
    return pairs + [(os.path.join(v1, "memory.limit_in_bytes"), os.path.join(v1, "memory.usage_in_bytes"))]


def run_bytes(scenario: "Scenario") -> tuple:
    """Estimated bytes one run allocates: the record of the widest controller and the noise array."""

    every = int(scenario.data["sim"]["record_every"])
    rows = scenario.nsteps // every + 1
    cols = max(len(record_signals(scenario.plant, scenario.spec(c))) for c in CONTROLLERS)
    noise = (scenario.nsteps + 1) * scenario.plant.nphys * 8 if np.any(scenario.noise_std > 0) else 0
    delayed = (int(scenario.data["sim"]["delay"]) + 1) * 8  # the loop's buffer of delayed controls
    return rows * cols * 8 + noise + delayed, rows, cols


def check_memory(scenario: "Scenario", runs: int = 1) -> None:
    """Refuse, before anything is allocated, a run whose record exceeds the memory available.

    ``runs``: how many results are held at once (``dobtsmc simulate`` holds one per controller).
    """
    need, rows, cols = run_bytes(scenario)
    have = available_memory()
    if have is None or need * runs <= have:
        return
    sim = scenario.data["sim"]
    every = int(sim["record_every"])
    factor = max(2, math.ceil(need * runs / (0.5 * max(have, 1))))
    held = f" x {runs} results held" if runs > 1 else ""
    what = next((k for k, v in memory_limits().items() if v == have), "the memory available")
    raise ConfigError(
        "sim.t_end",
        sim["t_end"],
        f"with sim.dt = {scenario.dt:g} records {rows} samples x {cols} "
        f"signals = {need / 2**30:.3g} GiB{held}; {what} leaves {have / 2**30:.3g} GiB: "
        f"set sim.record_every = {every * factor} (or more) or a shorter sim.t_end",
    )


def _z0list(key, v, N, nch):
    if v == []:
        return None
    if not isinstance(v, list):
        raise ConfigError(key, v, f"must be [] (Remark 4) or a list of {N} numbers")
    rows = v if v and isinstance(v[0], list) else [v]
    if len(rows) != nch:
        raise ConfigError(key, v, f"must hold one list of {N} numbers per observed channel ({nch})")
    return tuple(tuple(number_list(key, r, N)) for r in rows)
