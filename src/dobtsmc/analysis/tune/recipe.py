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

from ..._io import read_config
from ...controllers import registry
from ...errors import ConfigError
from ...scenario import builtin_names, load_scenario, resolve
from ...validate import integer
from .objective import Term, metric_names, objective, term_dict
from .space import SpaceEntry, get_key, put_key, space_entry

__all__ = [  # Term, SpaceEntry, get_key: the recipe's parts, importable from here
    "RECIPE_KEYS",
    "ROBUST_KEYS",
    "SAMPLERS",
    "Recipe",
    "SpaceEntry",
    "Term",
    "budget_warning",
    "builtin_recipes",
    "get_key",
    "load_recipe",
    "metric_names",
    "recommended_trials",
]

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
ROBUST_KEYS = ("seed", "samples", "common_draws", "grid", "random", "metrics", "chunk")
SAMPLERS = ("tpe", "cmaes")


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
                put_key(data, key, value)
                out[key] = value
        return list(out.items())

    def to_dict(self) -> dict:
        """The resolved recipe (round-trips through :func:`load_recipe`)."""
        obj = {"terms": [term_dict(t) for t in self.terms], "penalty": self.penalty}
        if self.constraints:
            obj["constraints"] = [term_dict(t) for t in self.constraints]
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
    registry.kind(controller, "controller")
    space = raw.get("space", [])
    if not isinstance(space, list) or not space:
        raise ConfigError("space", space, "must be a non-empty array of [[space]] entries")
    entries = tuple(space_entry(j, e, data, controller) for j, e in enumerate(space))
    labels = [e.label for e in entries]
    dup = {x for x in labels if labels.count(x) > 1}
    if dup:
        raise ConfigError("space", sorted(dup)[0], "is searched twice")
    robust, study = _robustness(raw.get("robustness", {}), data, controller, raw.get("name", "tune"))
    terms, constraints, penalty = objective(raw.get("objective"), study)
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
    from ..study import load_study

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
