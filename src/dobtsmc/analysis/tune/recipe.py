"""Tuning recipes (``dobtsmc tune RECIPE``): TOML data -> a validated :class:`Recipe`.

A recipe is a base scenario, a controller, a search space, a robustness set (a study as
``dobtsmc sweep`` runs it) and an objective over that set (see docs/design.md)::

    name = "my-tune"
    base = "numerical"             # built-in scenario or a scenario file (relative to the recipe)
    controller = "dobtsmc"
    trials = 40                    # default number of trials (--trials overrides)
    seed = 0                       # sampler seed (--seed overrides)
    sampler = "tpe"                # or "cmaes"

    [set]                          # fixed overrides of the base
    "sim.t_end" = 10.0

    [[space]]                      # one searched parameter
    key = "observer.dob.L"
    low = 0.5
    high = 20.0
    log = true

    [[space]]
    key = "controller.c"
    kind = "pole"                  # c from (p + omega)^n: one number omega in [low, high]
    low = 0.5
    high = 5.0

    [[space]]
    key = "controller.alpha"
    kind = "alpha"                 # alpha_n = the sampled number in (0, 1), the others by eq. (37)
    low = 0.3
    high = 0.95

    [[start]]                      # optional: designs run first (a known good one), every label
    "observer.dob.L" = 2.0
    "controller.c:pole" = 1.0
    "controller.alpha:alpha" = 0.6

    [robustness]                   # a study: seed, samples, grid, [[robustness.random]], metrics
    seed = 1
    samples = 10

    [objective]
    terms = [{metric = "x1_band_abs", stat = "quantile", q = 0.95}]
    constraints = [{metric = "x1_band_abs", stat = "max", le = 1e-3}]

Configuration is data: nothing is evaluated.  Errors name the entry (exit code 2).
"""

from __future__ import annotations

import copy
import os
import tomllib
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .._io import read_config
from ..controllers.spec import alpha_eq37
from ..errors import ConfigError
from ..scenario import builtin_names, load_scenario, resolve
from ..validate import finite, integer
from .check import controller_keys, pole_c

RECIPE_KEYS = (
    "name",
    "description",
    "base",
    "scenario",
    "set",
    "controller",
    "seed",
    "trials",
    "sampler",
    "startup_trials",
    "space",
    "start",
    "robustness",
    "objective",
    "validate",
)
SPACE_KEYS = ("key", "index", "kind", "low", "high", "log", "int")
SPACE_KINDS = ("value", "pole", "scale", "alpha")
ROBUST_KEYS = ("seed", "samples", "common_draws", "grid", "random", "metrics", "chunk")
STATS = ("quantile", "median", "mean", "max", "min")
TERM_KEYS = ("metric", "stat", "q", "weight", "where")
BOUND_KEYS = ("le", "ge", "le_base", "ge_base")
SAMPLERS = ("tpe", "cmaes")
DEFAULT_PENALTY = 1e6  # choice: value of an infeasible trial (beyond any feasible objective; scaled by the violation)


def builtin_recipes() -> list:
    """Names of the built-in recipes (``src/dobtsmc/tunes/*.toml``)."""
    return sorted(p.name[:-5] for p in resources.files("dobtsmc.tunes").iterdir() if p.name.endswith(".toml"))


def _read(source):
    src = os.fspath(source)
    found = read_config(src, "recipe", "dobtsmc.tunes", builtin_recipes())
    if found is None:
        raise ConfigError("recipe", src, f"is neither a file nor a built-in recipe ({', '.join(builtin_recipes())})")
    text, folder = found
    try:
        return tomllib.loads(text), folder
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("recipe", src, f"is not valid TOML ({exc})") from None
    except ValueError as exc:  # an integer beyond Python's digit limit
        raise ConfigError("recipe", src, f"cannot be read: {str(exc).splitlines()[0]}") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise ConfigError("recipe", src, "cannot be read: arrays or tables nested too deeply") from None


# ----------------------------------------------------------------------------- the space
@dataclass(frozen=True)
class SpaceEntry:
    """One searched parameter: ``value`` sets the key, ``scale`` multiplies the base value,
    ``pole`` sets ``c`` from ``(p + omega)^n`` (one number ``omega``), ``alpha`` sets the
    exponents from ``alpha_n`` by eq. (37) (eq. (8) for ``n = 2``)."""

    key: str
    index: int | None
    kind: str
    low: float
    high: float
    log: bool
    integer: bool

    @property
    def label(self) -> str:
        lab = self.key if self.index is None else f"{self.key}[{self.index}]"
        return lab if self.kind == "value" else f"{lab}:{self.kind}"

    def sets(self, x, data: dict) -> list:
        """The ``(key, value)`` override for the sampled number ``x`` on resolved scenario ``data``."""
        base = get_key(data, self.key)
        if self.kind == "pole":
            return [(self.key, pole_c(float(x), len(base)))]
        if self.kind == "alpha":
            return [(self.key, [float(a) for a in alpha_eq37(float(x), len(base))])]  # eq. (37)
        if self.kind == "scale":
            v = [float(b) * float(x) for b in base] if isinstance(base, list) else float(base) * float(x)
        else:
            v = int(round(x)) if self.integer else float(x)
        if self.index is not None:
            lst = copy.deepcopy(base)
            lst[self.index] = v if self.kind == "value" else v[self.index]
            v = lst
        return [(self.key, v)]

    def to_dict(self) -> dict:
        d = {
            "key": self.key,
            "kind": self.kind,
            "low": self.low,
            "high": self.high,
            "log": self.log,
            "int": self.integer,
        }
        if self.index is not None:
            d["index"] = self.index
        return d


def get_key(data, key) -> object:
    """The value at dotted ``key`` (``plant.params.NAME`` not set: the nominal value it defaults to;
    ``reference.*`` not set: ``None``)."""
    from .study.keys import effective_data

    node = effective_data(data, key)
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError("key", key, "is not a key of the base scenario; see `dobtsmc show <base>`")
        node = node[part]
    return node


def _put(data, key, value):
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = copy.deepcopy(value)


def _num(where, v):
    return float(finite(where, v))


def _space_entry(j, e, data, controller):
    where = f"space[{j}]"
    if not isinstance(e, dict):
        raise ConfigError(where, e, "must be a table ([[space]] entry)")
    for k in e:
        if k not in SPACE_KEYS:
            raise ConfigError(f"{where}.{k}", e[k], f"is not a space key; allowed: {', '.join(SPACE_KEYS)}")
    key = e.get("key")
    if not isinstance(key, str) or not key:
        raise ConfigError(f"{where}.key", key, "is required: a dotted scenario key, e.g. 'observer.dob.L'")
    where = f"space[{j}] ({key})"
    kind = e.get("kind", "value")
    if kind not in SPACE_KINDS:
        raise ConfigError(f"{where}.kind", kind, f"must be one of {', '.join(SPACE_KINDS)}")
    for k in ("low", "high"):
        if k not in e:
            raise ConfigError(f"{where}.{k}", None, "is required")
    low, high = _num(f"{where}.low", e["low"]), _num(f"{where}.high", e["high"])
    if not low < high:
        raise ConfigError(f"{where}.high", e["high"], f"must be > low = {e['low']} (the range is empty)")
    log, integer = e.get("log", False), e.get("int", False)
    if not isinstance(log, bool) or not isinstance(integer, bool):
        raise ConfigError(f"{where}.log", log, "log and int must be true or false")
    if log and low <= 0:
        raise ConfigError(f"{where}.low", e["low"], "must be > 0 with log = true")
    if kind == "pole" and low <= 0:
        raise ConfigError(f"{where}.low", e["low"], "must be > 0: omega of (p + omega)^n")
    index = e.get("index")
    if index is not None and (isinstance(index, bool) or not isinstance(index, int) or index < 0):
        raise ConfigError(f"{where}.index", index, "must be an integer >= 0")
    try:
        base = get_key(data, key)
    except ConfigError as exc:
        raise ConfigError(f"{where}.key", key, exc.allowed) from None
    _check_target(where, key, kind, index, base, low, high)
    entry = SpaceEntry(key, index, kind, low, high, log, integer)
    ends = []
    for x in (low, high):  # both ends must give a valid scenario
        try:
            ends.append(load_scenario(data, entry.sets(x, data)))
        except ConfigError as exc:
            raise ConfigError(where, x, f"is not valid for the base scenario ({exc})") from None
    _check_effect(where, entry, ends, controller)
    return entry


def _check_target(where: str, key: str, kind: str, index, base, low: float, high: float) -> None:
    """A kind that applies to a whole list, alpha's range, and an index into the key's list value."""
    if kind == "pole" and not (isinstance(base, list) and index is None):
        raise ConfigError(f"{where}.kind", kind, "pole applies to a whole list of gains c (e.g. controller.c)")
    if kind == "alpha" and not (isinstance(base, list) and index is None):
        raise ConfigError(f"{where}.kind", kind, "alpha applies to a whole list of exponents (e.g. controller.alpha)")
    if kind == "alpha" and not (0 < low and high < 1):
        raise ConfigError(
            f"{where}.{'low' if low <= 0 else 'high'}",
            low if low <= 0 else high,
            "must lie in (0, 1): alpha_n of eq. (37)",
        )
    if index is not None and isinstance(base, list) and not base:
        raise ConfigError(
            f"{where}.index",
            index,
            f"indexes {key} = [] (its default): give the whole list in [set] first, e.g. observer.kalman.q "
            "with one number per channel d_1..d_n",
        )
    if index is not None and not (isinstance(base, list) and index < len(base)):
        raise ConfigError(f"{where}.index", index, "must index an element of the key's list value")


def _check_effect(where, entry, ends, controller):
    """A controller or estimator key whose two ends give the same kernel parameters is a dead dimension:
    another controller's key, or an ``observer.kalman.q`` entry of a channel the estimator does not model
    (folded, or no disturbance state there; ``dobtsmc.sensors``)."""
    if not entry.key.startswith(("controller.", "observer.", "sensors.")):
        return
    a, b = (sc.spec(controller) for sc in ends)
    if a.layout == b.layout and np.array_equal(a.params(), b.params(), equal_nan=True):
        raise ConfigError(
            where,
            [entry.low, entry.high],
            f"changes nothing that {controller} runs between low and high (another controller's key, or a "
            "process noise of a disturbance the estimator does not model)",
        )


# ----------------------------------------------------------------------------- objective
@dataclass(frozen=True)
class Term:
    """A statistic of one metric over the robustness set; ``bound`` for constraints.

    ``bound`` is ``(op, value)`` with op ``le``/``ge`` (absolute) or ``le_base``/``ge_base``
    (a factor times the base design's statistic on the same runs).
    """

    metric: str
    stat: str
    q: float
    weight: float
    bound: tuple = ()
    where: tuple = ()  # ((parameter column, value), ...): only the runs with these values

    @property
    def label(self) -> str:
        s = f"q{self.q:g}" if self.stat == "quantile" else self.stat
        cond = "".join(f" | {k} = {v}" for k, v in self.where)
        return f"{s}({self.metric}{cond})"


def _term(where, t, constraint):
    if not isinstance(t, dict):
        raise ConfigError(where, t, "must be a table {metric = ..., stat = ...}")
    allowed = TERM_KEYS + (BOUND_KEYS if constraint else ())
    for k in t:
        if k not in allowed or (constraint and k == "weight"):
            raise ConfigError(f"{where}.{k}", t[k], f"is not allowed here; allowed: {', '.join(allowed)}")
    metric = t.get("metric")
    if not isinstance(metric, str):
        raise ConfigError(f"{where}.metric", metric, "is required: a metric column name")
    stat = t.get("stat", "median")
    if stat not in STATS:
        raise ConfigError(f"{where}.stat", stat, f"must be one of {', '.join(STATS)}")
    q = _num(f"{where}.q", t.get("q", 0.5))
    if not 0 <= q <= 1:
        raise ConfigError(f"{where}.q", q, "must lie in [0, 1]")
    weight = _num(f"{where}.weight", t.get("weight", 1.0))
    bound = ()
    if constraint:
        ops = [k for k in BOUND_KEYS if k in t]
        if len(ops) != 1:
            raise ConfigError(where, t, f"a constraint needs exactly one of {', '.join(BOUND_KEYS)}")
        bound = (ops[0], _num(f"{where}.{ops[0]}", t[ops[0]]))
    cond = t.get("where", {})
    if not isinstance(cond, dict) or not all(isinstance(v, (str, int, float, bool)) for v in cond.values()):
        raise ConfigError(f"{where}.where", cond, "must be a table {parameter = value} of varied parameters")
    return Term(metric, stat, q, weight, bound, tuple(sorted(cond.items())))


def metric_names(columns) -> list:
    """Metric columns plus the derived ``<m>_width = hi - lo`` and ``<m>_abs = max(|lo|, |hi|)``."""
    cols = list(columns)
    for c in columns:
        if c.endswith("_lo") and c[:-3] + "_hi" in columns:
            cols += [c[:-3] + "_width", c[:-3] + "_abs"]
    return cols


# ----------------------------------------------------------------------------- the recipe
@dataclass(frozen=True)
class Recipe:
    """A validated recipe (build with :func:`load_recipe`)."""

    name: str
    description: str
    scenario: dict
    controller: str
    seed: int
    trials: int
    sampler: str
    startup_trials: int
    space: tuple
    robustness: dict
    study: object
    terms: tuple
    constraints: tuple
    penalty: float
    validate: dict
    start: tuple = ()  # designs run first ({label: value}), e.g. a known good one (Optuna enqueue_trial)

    def sets(self, params: dict) -> list:
        """Scenario overrides for Optuna ``params`` (by :attr:`SpaceEntry.label`).

        Entries apply in order, each to the scenario as the previous ones left it, so
        several ``index`` entries of one list (``controller.c`` [0], [1], [2]) all take
        effect; the result has one override per key.
        """
        data, out = copy.deepcopy(self.scenario), {}
        for e in self.space:
            for key, value in e.sets(params[e.label], data):
                _put(data, key, value)
                out[key] = value
        return list(out.items())

    def to_dict(self) -> dict:
        """The resolved recipe (round-trips through :func:`load_recipe`)."""
        obj = {"terms": [_term_dict(t) for t in self.terms], "penalty": self.penalty}
        if self.constraints:
            obj["constraints"] = [_term_dict(t) for t in self.constraints]
        d = {
            "name": self.name,
            "description": self.description,
            "controller": self.controller,
            "seed": self.seed,
            "trials": self.trials,
            "sampler": self.sampler,
            "startup_trials": self.startup_trials,
            "space": [e.to_dict() for e in self.space],
            "robustness": copy.deepcopy(self.robustness),
            "objective": obj,
            "scenario": copy.deepcopy(self.scenario),
        }
        if self.validate:
            d["validate"] = dict(self.validate)
        if self.start:
            d["start"] = [dict(p) for p in self.start]
        return d


def _term_dict(t):
    d = {"metric": t.metric, "stat": t.stat, "q": t.q, "weight": t.weight}
    if t.where:
        d["where"] = dict(t.where)
    if t.bound:
        d[t.bound[0]] = t.bound[1]
    return d


def _int(where, v, minimum):
    return integer(where, v, minimum=minimum, strict=True)


def _base(raw, folder):
    if "scenario" in raw:
        if "base" in raw or "set" in raw:
            raise ConfigError("scenario", "<table>", "is a full resolved scenario; do not combine it with base or set")
        return raw["scenario"], []
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        raise ConfigError("base", base, f"must name a built-in scenario ({', '.join(builtin_names())}) or a file")
    if base not in builtin_names():
        base = base if os.path.isabs(base) else os.path.join(folder, base)
        if not os.path.isfile(base):
            raise ConfigError("base", raw["base"], f"no such scenario file ({base})")
    sets = raw.get("set", {})
    if not isinstance(sets, dict):
        raise ConfigError("set", sets, "must be a table of dotted scenario keys")
    return base, _flatten(sets)


def _flatten(tree, prefix=""):
    out = []
    for k, v in tree.items():
        out += _flatten(v, f"{prefix}{k}.") if isinstance(v, dict) else [(f"{prefix}{k}", v)]
    return out


def load_recipe(source, *, seed: int | None = None) -> Recipe:
    """Load and validate a recipe (a built-in name, a TOML file or a dict).

    Runs a very short probe of the base scenario (as a study does) to learn the metric
    columns, so an objective naming an unknown metric is an error before any trial.
    """
    if isinstance(source, dict):
        raw, folder = copy.deepcopy(source), os.getcwd()
    else:
        raw, folder = _read(source)
    for k in raw:
        if k not in RECIPE_KEYS:
            raise ConfigError(k, raw[k], f"is not a recipe key; allowed: {', '.join(RECIPE_KEYS)}")
    base, sets = _base(raw, folder)
    try:
        data = load_scenario(resolve(base, sets)).data
    except ConfigError as exc:
        raise ConfigError(f"{'set' if sets else 'base'}: {exc.key}", exc.value, exc.allowed) from None
    controller = raw.get("controller", "dobtsmc")
    if controller not in ("tsmc", "esosmc", "dobtsmc"):
        raise ConfigError("controller", controller, "must be one of tsmc, esosmc, dobtsmc")
    space = raw.get("space", [])
    if not isinstance(space, list) or not space:
        raise ConfigError("space", space, "must be a non-empty array of [[space]] entries")
    entries = tuple(_space_entry(j, e, data, controller) for j, e in enumerate(space))
    labels = [e.label for e in entries]
    dup = {x for x in labels if labels.count(x) > 1}
    if dup:
        raise ConfigError("space", sorted(dup)[0], "is searched twice")
    robust, study = _robustness(raw.get("robustness", {}), data, controller, raw.get("name", "tune"))
    terms, constraints, penalty = _objective(raw.get("objective"), study)
    sampler = raw.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise ConfigError("sampler", sampler, f"must be one of {', '.join(SAMPLERS)}")
    validate = _validate(raw.get("validate", {}))
    start = _start(raw.get("start", []), entries)
    name = raw.get("name", "tune" if isinstance(source, dict) else os.path.splitext(os.path.basename(str(source)))[0])
    return Recipe(
        name=str(name),
        description=str(raw.get("description", "")),
        scenario=data,
        controller=controller,
        seed=_int("--seed", seed, 0) if seed is not None else _int("seed", raw.get("seed", 0), 0),
        trials=_int("trials", raw.get("trials", 20), 1),
        sampler=sampler,
        startup_trials=_int("startup_trials", raw.get("startup_trials", 10), 1),
        space=entries,
        robustness=robust,
        study=study,
        terms=terms,
        constraints=constraints,
        penalty=penalty,
        validate=validate,
        start=start,
    )


def _robustness(rob, data, controller, name):
    from .study import load_study

    if not isinstance(rob, dict):
        raise ConfigError("robustness", rob, "must be a table (a study: seed, samples, grid, random, metrics)")
    for k in rob:
        if k not in ROBUST_KEYS:
            raise ConfigError(f"robustness.{k}", rob[k], f"is not a robustness key; allowed: {', '.join(ROBUST_KEYS)}")
    sd = copy.deepcopy(rob)
    sd.update(name=f"{name}-set", scenario=data, controllers=[controller], plots={"enabled": False})
    if "random" in sd and "samples" not in sd:
        raise ConfigError("robustness.samples", None, "is required with [[robustness.random]] axes")
    try:
        study = load_study(sd).prepared()
    except ConfigError as exc:
        raise ConfigError(f"robustness.{exc.key}", exc.value, exc.allowed) from None
    return copy.deepcopy(rob), study


def _objective(obj, study):
    if not isinstance(obj, dict) or not obj.get("terms"):
        raise ConfigError("objective", obj, "must be a table with terms = [{metric = ..., stat = ...}, ...]")
    for k in obj:
        if k not in ("terms", "constraints", "penalty"):
            raise ConfigError(f"objective.{k}", obj[k], "is not an objective key; allowed: terms, constraints, penalty")
    known = metric_names(study.metric_columns)
    out = []
    for part, constraint in (("terms", False), ("constraints", True)):
        lst = obj.get(part, [])
        if not isinstance(lst, list):
            raise ConfigError(f"objective.{part}", lst, "must be an array of tables")
        terms = tuple(_term(f"objective.{part}[{j}]", t, constraint) for j, t in enumerate(lst))
        for j, t in enumerate(terms):
            if t.metric not in known:
                raise ConfigError(f"objective.{part}[{j}].metric", t.metric, f"must be one of {', '.join(known)}")
            for k, _ in t.where:
                if k not in study.param_labels:
                    raise ConfigError(
                        f"objective.{part}[{j}].where",
                        k,
                        f"must name a varied parameter of the set ({', '.join(study.param_labels) or 'none'})",
                    )
        out.append(terms)
    penalty = _num("objective.penalty", obj.get("penalty", DEFAULT_PENALTY))
    if not penalty > 0:
        raise ConfigError("objective.penalty", penalty, "must be > 0")
    return out[0], out[1], penalty


def _start(start, entries):
    """``start = [{label = value, ...}, ...]``: designs the tuning runs first (every label of the space)."""
    if not isinstance(start, list) or not all(isinstance(p, dict) for p in start):
        raise ConfigError("start", start, "must be an array of tables {space label = value, ...}")
    by_label = {e.label: e for e in entries}
    out = []
    for j, p in enumerate(start):
        for k in p:
            if k not in by_label:
                raise ConfigError(f"start[{j}].{k}", p[k], f"is not a space label; allowed: {', '.join(by_label)}")
        for label, e in by_label.items():
            if label not in p:
                raise ConfigError(f"start[{j}].{label}", None, "is required (a start gives every searched value)")
            x = p[label]
            ok = (isinstance(x, int) if e.integer else isinstance(x, (int, float))) and not isinstance(x, bool)
            if not ok or not e.low <= x <= e.high:
                raise ConfigError(
                    f"start[{j}].{label}",
                    x,
                    f"must be {'an integer' if e.integer else 'a number'} "
                    f"in [{e.low:g}, {e.high:g}] (the space's range)",
                )
        out.append({label: (int(p[label]) if by_label[label].integer else float(p[label])) for label in by_label})
    return tuple(out)


def _validate(v):
    if not isinstance(v, dict):
        raise ConfigError("validate", v, "must be a table with seed and samples")
    for k in v:
        if k not in ("seed", "samples"):
            raise ConfigError(f"validate.{k}", v[k], "is not a validate key; allowed: seed, samples")
    if not v:
        return {}
    return {
        "seed": _int("validate.seed", v.get("seed", 1), 0),
        "samples": _int("validate.samples", v.get("samples", 100), 1),
    }


# ----------------------------------------------------------------------------- --init
def init_recipe(scenario, sets=(), controller: str = "dobtsmc") -> str:
    """A starting recipe (TOML text) for a scenario, with ranges around its current values.

    Ranges (choices): switching gain, ``T`` and ``L`` each a decade either way (log; ``c``, ``T`` and the gain
    under the controller's own key where the scenario sets one, ``controller.<name>.gain``);
    ``lambda`` scaled 0.5-2; ``c`` as ``(p + omega)^n`` with ``omega`` from a fifth to five
    times ``c_1^(1/n)``.  The robustness set draws noise seeds (if there is noise) and
    ``x1(0)`` scaled 0.5-1.5; the objective is the 95th percentile of the x1 band (abs), with a reference
    (``[reference]``, docs/tracking.md) of the tracking error's band ``e1_band`` (abs).
    """
    import tomli_w

    sc = load_scenario(scenario, sets)
    d, n = sc.data, sc.plant.n
    dob = d["observer"]["dob"]
    # the controller's own keys and values: a per-controller table (eha's [controller.dobtsmc] gain) wins
    law = controller_keys(d, controller)
    (c_key, c), (t_key, T), (g_key, gain) = law["c"], law["T"], law["gain"]
    omega = abs(float(c[0])) ** (1.0 / n)
    # relative to the current folder, where the printed recipe is saved (base is relative to the recipe)
    src = _relative(str(scenario)) if os.path.isfile(str(scenario)) else str(scenario)
    space = [
        {"key": g_key, "low": gain / 10, "high": gain * 10, "log": True},
        {"key": t_key, "low": T / 10, "high": T * 10, "log": True},
        {"key": c_key, "kind": "pole", "low": omega / 5, "high": omega * 5, "log": True},
    ]
    if controller == "dobtsmc":
        space += [
            {"key": "observer.dob.L", "low": dob["L"] / 10, "high": dob["L"] * 10, "log": True},
            {"key": "observer.dob.lambda", "kind": "scale", "low": 0.5, "high": 2.0, "log": True},
        ]
    rnd = [{"key": "plant.x0[0]", "distribution": "uniform", "low": 0.5, "high": 1.5, "apply": "scale"}]
    band = "e1_band_abs" if d.get("reference") else "x1_band_abs"  # tracking: the error e1 = x1 - r
    if np.any(sc.noise_std > 0):
        rnd.append({"key": "noise.seed", "distribution": "uniform", "low": 0, "high": 2**31 - 1, "integer": True})
    rec = {
        "name": f"{sc.name}-tune",
        "description": f"starting recipe for {sc.name} (dobtsmc tune --init)",
        "base": src,
        "controller": controller,
        "trials": 40,
        "seed": 0,
        "sampler": "tpe",
        "space": space,
        "robustness": {"seed": 1, "samples": 20, "random": rnd},
        "objective": {"terms": [{"metric": band, "stat": "quantile", "q": 0.95}], "constraints": []},
    }
    text = tomli_w.dumps({k: v for k, v in rec.items()})
    head = (
        "# Starting recipe written by `dobtsmc tune --init`; edit the ranges, the set and the objective.\n"
        "# Run: dobtsmc tune THIS.toml --out tune-out   (docs/design.md)\n"
        "# base is relative to this recipe's folder: save it in the current folder, or edit base.\n"
    )
    return head + text


def _relative(path: str) -> str:
    """``path`` relative to the current folder (absolute if that cannot be, e.g. another drive)."""
    try:
        return os.path.relpath(path)
    except ValueError:  # pragma: no cover - Windows, another drive
        return os.path.abspath(path)


def recommended_trials(recipe: Recipe) -> int:
    """The smallest budget docs/design.md recommends: the random startup trials, then as many
    model-guided ones (``2 x startup_trials``)."""
    return 2 * recipe.startup_trials


def budget_warning(recipe: Recipe, n_trials: int) -> str:
    """Why ``n_trials`` is too small a budget (``""`` when it is not)."""
    want = recommended_trials(recipe)
    if n_trials >= want:
        return ""
    return (
        f"{n_trials} trial(s) is too few to tune anything: the first {recipe.startup_trials} are random "
        f"(startup_trials); docs/design.md recommends at least {want} (2 x startup_trials)"
    )
