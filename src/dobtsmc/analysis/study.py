"""Studies: parameter sweeps and Monte Carlo runs over a scenario (``dobtsmc sweep``).

A study file (TOML) is a base scenario plus axes (see docs/studies.md)::

    name = "example"
    base = "numerical"              # built-in scenario, or a scenario file (relative to this file)
    seed = 1                        # study seed: every random number derives from it and the run index
    samples = 20                    # random draws per grid point
    controllers = ["esosmc", "dobtsmc"]

    [set]                           # fixed overrides of the base (any scenario key)
    "sim.t_end" = 10.0

    [grid]                          # cartesian product of every listed value
    "observer.dob.L" = [1.0, 3.0, 5.0]

    [[random]]                      # one draw per sample
    key = "noise.seed"
    distribution = "uniform"
    low = 0
    high = 2147483647
    integer = true

    [metrics]
    keep = ["settle_time_s", "x1_band", "u_tv_per_s"]

Run ``i`` is grid point ``i // samples`` (last grid axis fastest) with sample
``s = i % samples``.  Random axis ``j`` of run ``i`` draws from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(s, j)))`` -- the same stream as
``SeedSequence(seed).spawn(...)[s].spawn(...)[j]`` -- so the numbers depend on the study
seed and the run index only, never on the worker or the chunk that ran it, and (with
``common_draws = true``, the default) every grid point sees the same draws: comparisons
across grid values are paired.  With ``common_draws = false`` the stream is ``(i, j)``.

Every controller of ``controllers`` is simulated on every run (paired comparison): the
result table has one row per (run, controller).
"""
from __future__ import annotations

import copy
import csv
import dataclasses
import functools
import io
import json
import math
import os
import re
import shutil
import signal
import sys
import threading
import time
import tomllib
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import tomli_w

from .._io import atomic_write, atomic_write_text, read_config
from ..controllers.spec import CONTROLLERS
from ..errors import ConfigError, SimulationDiverged
from ..outdir import check_path
from ..scenario import builtin_names, load_scenario, resolve, suggest
from ..sim.engine import simulate
from .metrics import ESTIMATION_KEYS, compute_metrics, estimation_error_metrics

STUDY_KEYS = ("name", "description", "base", "scenario", "set", "seed", "samples", "common_draws", "controllers",
              "grid", "random", "metrics", "summary", "plots", "chunk", "save_series", "series_format",
              "record_plant_params")
RANDOM_KEYS = ("key", "index", "distribution", "low", "high", "mean", "std", "integer", "apply")
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std")}
APPLY_MODES = ("set", "add", "scale")
ESTIMATION_OPTIONS = ("t0", "horizon", "conv_band", "band_frac", "smooth_s", "late")
SERIES_FORMATS = ("csv", "netcdf", "parquet")
_SERIES_SUFFIX = {"csv": "csv", "netcdf": "nc", "parquet": "parquet"}
MAX_CHUNK = 32
MAX_RUNS = 10**9
_KEY_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)(?:\[(\d+)\])?$")


# ----------------------------------------------------------------------------- reading
def builtin_studies():
    """Names of the built-in studies (``src/dobtsmc/studies/*.toml``)."""
    return sorted(p.name[:-5] for p in resources.files("dobtsmc.studies").iterdir() if p.name.endswith(".toml"))


def read_study_data(source):
    """Raw study data and the folder relative paths resolve against.

    Parameters
    ----------
    source : str or path
        A built-in study name (:func:`builtin_studies`) or a study TOML file.

    Returns
    -------
    (dict, str)
    """
    src = os.fspath(source)
    found = read_config(src, "study", "dobtsmc.studies", builtin_studies())
    if found is not None:
        return _parse(found[0], src), found[1]
    if src.endswith(".toml") or os.sep in src:
        raise ConfigError("study", src, "no such file")
    raise ConfigError("study", src, f"is neither a file nor a built-in study ({', '.join(builtin_studies())})"
                                    f"{suggest(src, builtin_studies())}")


def _parse(text, where):
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(where, "<file>", f"is not valid TOML: {exc}") from None


def _flatten(tree, where, prefix=""):
    """``{"a": {"b": 1}, "c.d": 2}`` -> ``[("a.b", 1), ("c.d", 2)]`` (tables or quoted dotted keys)."""
    if not isinstance(tree, dict):
        raise ConfigError(where, tree, "must be a table of dotted scenario keys")
    out = []
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.extend(_flatten(v, where, key + "."))
        else:
            out.append((key, v))
    return out


def _split_key(where, key):
    m = _KEY_RE.match(key) if isinstance(key, str) else None
    if not m:
        raise ConfigError(where, key, "must be a dotted scenario key, optionally with an element index, "
                                      "e.g. 'observer.dob.L' or 'plant.x0[0]'")
    return m.group(1), (int(m.group(2)) if m.group(2) is not None else None)


def _get_dotted(data, key, where):
    node = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            hint = suggest(part, node) if isinstance(node, dict) else ""
            raise ConfigError(where, key, f"is not a key of the base scenario{hint}; see `dobtsmc show <base>` "
                                          "for the keys")
        node = node[part]
    if isinstance(node, dict):
        raise ConfigError(where, key, "is a table of the base scenario, not a value")
    return node


def _label(key, index):
    return key if index is None else f"{key}[{index}]"


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _int(where, v, *, minimum=None):
    if isinstance(v, bool) or not (isinstance(v, int) or (isinstance(v, float) and v.is_integer())):
        raise ConfigError(where, v, "must be an integer")
    v = int(v)
    if minimum is not None and v < minimum:
        raise ConfigError(where, v, f"must be an integer >= {minimum}")
    return v


def _finite(where, v):
    if not _is_num(v) or not math.isfinite(v):
        raise ConfigError(where, v, "must be a finite number")
    return v


def _bool(where, v):
    if not isinstance(v, bool):
        raise ConfigError(where, v, "must be true or false")
    return v


def _strlist(where, v, allowed=None):
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise ConfigError(where, v, "must be a list of strings")
    if allowed is not None:
        for x in v:
            if x not in allowed:
                raise ConfigError(where, x, f"must be one of {', '.join(allowed)}")
    if len(set(v)) != len(v):
        raise ConfigError(where, v, "must not repeat a name")
    return list(v)


# ----------------------------------------------------------------------------- axes
@dataclass(frozen=True)
class GridAxis:
    """One grid axis: a scenario key (optionally one element of a list value) and its values."""

    key: str
    index: object
    values: tuple

    @property
    def label(self):
        return _label(self.key, self.index)


@dataclass(frozen=True)
class RandomAxis:
    """One random axis: a value drawn per sample and applied to a scenario key.

    ``apply``: ``"set"`` (value = draw), ``"add"`` (base value + draw) or ``"scale"``
    (base value * draw), where the base value is that of the resolved base scenario.
    """

    key: str
    index: object
    distribution: str
    a: float  # low or mean
    b: float  # high or std
    integer: bool
    apply: str

    @property
    def label(self):
        return _label(self.key, self.index)

    def draw(self, rng, base_value):
        if self.distribution == "uniform":
            if self.integer:
                x = int(rng.integers(int(self.a), int(self.b), endpoint=True))
            else:
                x = float(rng.uniform(self.a, self.b))
        else:
            x = float(rng.normal(self.a, self.b))
            if self.integer:
                x = int(round(x))
        return self._apply(x, base_value)

    def central(self, base_value):
        """A representative value (middle of the range / the mean) for up-front validation."""
        x = 0.5 * (self.a + self.b) if self.distribution == "uniform" else self.a
        return self._apply(int(round(x)) if self.integer else float(x), base_value)

    def _apply(self, x, base_value):
        if self.apply == "add":
            return base_value + x
        if self.apply == "scale":
            return base_value * x
        return x

    def to_dict(self):
        p0, p1 = DISTRIBUTIONS[self.distribution]
        d = {"key": self.key}
        if self.index is not None:
            d["index"] = self.index
        d.update({"distribution": self.distribution, p0: self.a, p1: self.b, "integer": self.integer,
                  "apply": self.apply})
        return d


# ----------------------------------------------------------------------------- the study
@dataclass(frozen=True)
class Study:
    """A validated study.  Build with :func:`load_study`.

    Attributes
    ----------
    scenario : dict
        The resolved base scenario (``[set]`` applied).
    grid, random : tuple of GridAxis / RandomAxis
    n_points, samples, n_runs : int
        Grid points, draws per point, and their product.
    controllers : tuple of str
    keep : tuple of str
        Metric names kept (empty until :meth:`prepared`: then every metric of
        :func:`~dobtsmc.analysis.metrics.compute_metrics` but ``window_s``).
    """

    name: str
    description: str
    scenario: dict
    seed: int
    samples: int
    common_draws: bool
    controllers: tuple
    grid: tuple
    random: tuple
    keep: tuple
    estimation: dict
    summary_by: tuple
    plots: dict
    chunk: object
    save_series: bool
    series_format: str
    record_plant_params: bool
    metric_columns: tuple = field(default=(), compare=False)
    plant_param_names: tuple = field(default=(), compare=False)

    # -- size and expansion ----------------------------------------------------
    @property
    def shape(self):
        return tuple(len(a.values) for a in self.grid)

    @property
    def n_points(self):
        return int(np.prod(self.shape, dtype=np.int64)) if self.grid else 1

    @property
    def n_runs(self):
        return self.n_points * self.samples

    @property
    def param_labels(self):
        """Column names of the varied parameters, grid axes first."""
        return tuple(a.label for a in self.grid) + tuple(a.label for a in self.random)

    def run_values(self, index):
        """Parameter values of run ``index``: ``({label: value}, [(key, value), ...])``.

        The second item is what :func:`~dobtsmc.load_scenario` applies to the base.
        """
        if not 0 <= index < self.n_runs:
            raise IndexError(f"run index {index} outside [0, {self.n_runs})")
        g, s = divmod(int(index), self.samples)
        values = {}
        gi = np.unravel_index(g, self.shape) if self.grid else ()
        for ax, k in zip(self.grid, gi):
            values[ax.label] = ax.values[int(k)]
        stream = s if self.common_draws else int(index)
        for j, ax in enumerate(self.random):
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(stream, j)))
            values[ax.label] = ax.draw(rng, self._base_value(ax.key, ax.index))
        return values, self._sets(values)

    def _base_value(self, key, index):
        v = _get_dotted(self.scenario, key, key)
        return v if index is None else v[index]

    def _sets(self, values):
        axes = {a.label: a for a in self.grid + self.random}
        sets = {}
        for label, v in values.items():
            ax = axes[label]
            if ax.index is None:
                sets[ax.key] = v
            else:
                lst = sets.setdefault(ax.key, copy.deepcopy(_get_dotted(self.scenario, ax.key, ax.key)))
                lst[ax.index] = v
        return list(sets.items())

    # -- serialisation -----------------------------------------------------------
    def to_dict(self):
        """The resolved study (round-trips through :func:`load_study`)."""
        d = {"name": self.name, "description": self.description, "seed": self.seed, "samples": self.samples,
             "common_draws": self.common_draws, "controllers": list(self.controllers),
             "save_series": self.save_series, "series_format": self.series_format,
             "record_plant_params": self.record_plant_params}
        if self.chunk is not None:
            d["chunk"] = self.chunk
        d["grid"] = {a.label: list(a.values) for a in self.grid}
        d["random"] = [a.to_dict() for a in self.random]
        d["metrics"] = {"keep": list(self.keep), "estimation": dict(self.estimation)}
        d["summary"] = {"by": list(self.summary_by)}
        d["plots"] = copy.deepcopy(self.plots)
        d["scenario"] = copy.deepcopy(self.scenario)
        return d

    def to_toml(self):
        """The resolved study as TOML, including the full resolved base scenario."""
        d = self.to_dict()
        if not d["random"]:
            del d["random"]  # TOML has no empty array of tables
        return tomli_w.dumps(d)

    def prepared(self):
        """Probe the base scenario (short runs of every controller) to fix the metric columns.

        Also compiles/loads the engine once in this process, so worker processes find it in
        the on-disk cache instead of all compiling at once.  Returns a new :class:`Study`.
        """
        if self.metric_columns:
            return self
        names, widths = _probe_metrics(self)
        keep = self.keep or tuple(n for n in names if n != "window_s" and n not in ESTIMATION_KEYS)
        known = tuple(names) + ESTIMATION_KEYS
        for k in keep:
            if k not in known:
                raise ConfigError("metrics.keep", k, f"must be one of {', '.join(known)}")
        cols = []
        for k in keep:
            w = widths.get(k, 2 if k.endswith(("_band", "_range")) or k == "window_s" else 1)
            cols += [k] if w == 1 else ([f"{k}_lo", f"{k}_hi"] if w == 2 else [f"{k}_{i}" for i in range(w)])
        pnames = ()
        if self.record_plant_params:
            pnames = tuple(f"plant_dev.{n}" for n in _plant_param_names(self.scenario))
        study = dataclasses.replace(self, keep=tuple(keep), metric_columns=tuple(cols), plant_param_names=pnames)
        _check_plot_names(study)
        return study


def load_study(source, *, base_dir=None, check=True):
    """Load and validate a study.

    Parameters
    ----------
    source : str, path, dict or Study
        A built-in study name, a study TOML file, or the same content as a dict.
    base_dir : path, optional
        Folder that a relative ``base`` scenario file resolves against when ``source`` is a
        dict (default: the current directory; for a file: the file's folder).
    check : bool
        Check every grid value and a representative draw of every random axis against
        the base scenario (default).  ``False`` skips these scenario loads; workers use it
        for a study that was already checked.

    Returns
    -------
    Study

    Raises
    ------
    ConfigError
        Naming the key, the value and what is allowed, for any invalid entry -- including
        every grid value and a representative draw of every random axis, each checked by
        loading the base scenario with it.
    """
    if isinstance(source, Study):
        return source
    if isinstance(source, dict):
        raw, folder = copy.deepcopy(source), os.path.abspath(base_dir or os.getcwd())
    else:
        raw, folder = read_study_data(source)
    for k in raw:
        if k not in STUDY_KEYS:
            raise ConfigError(k, raw[k], f"is not a study key{suggest(k, STUDY_KEYS)}; "
                                         f"allowed: {', '.join(STUDY_KEYS)}")

    # the base scenario
    if "scenario" in raw:
        if "base" in raw or "set" in raw:
            raise ConfigError("scenario", "<table>", "is a full resolved scenario; do not combine it with base or set")
        if not isinstance(raw["scenario"], dict):
            raise ConfigError("scenario", raw["scenario"], "must be a table (a resolved scenario)")
        base_src = raw["scenario"]
    else:
        base = raw.get("base")
        if not isinstance(base, str) or not base:
            raise ConfigError("base", base, f"must name a built-in scenario ({', '.join(builtin_names())}) "
                                            "or a scenario file (relative to the study file)")
        if base.endswith(".toml") or "/" in base or os.sep in base:
            base_src = base if os.path.isabs(base) else os.path.join(folder, base)
            if not os.path.isfile(base_src):
                raise ConfigError("base", base, f"no such scenario file ({base_src})")
        elif base in builtin_names():
            base_src = base
        else:
            raise ConfigError("base", base, f"must name a built-in scenario ({', '.join(builtin_names())}) "
                                            "or a scenario file ending in .toml")
    sets = _flatten(raw.get("set", {}), "set")
    for key, _ in sets:
        _split_key("set", key)
    try:
        scenario_data = resolve(base_src, sets)
        sc = load_scenario(scenario_data)
    except ConfigError as exc:
        where = "set" if sets else ("scenario" if "scenario" in raw else "base")
        raise ConfigError(f"{where}: {exc.key}", exc.value, exc.allowed) from None
    scenario_data = sc.data

    name = raw.get("name", os.path.splitext(os.path.basename(os.fspath(source)))[0]
                   if not isinstance(source, dict) else "study")
    if not isinstance(name, str) or not name:
        raise ConfigError("name", name, "must be a non-empty string")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", description, "must be a string")
    seed = _int("seed", raw.get("seed", 0), minimum=0)
    common = _bool("common_draws", raw.get("common_draws", True))
    ctrl = tuple(_strlist("controllers", raw.get("controllers", list(sc.controllers)), CONTROLLERS))
    if not ctrl:
        raise ConfigError("controllers", [], f"must name at least one of {', '.join(CONTROLLERS)}")

    # grid: its size first (a 2e9-run grid is refused before any value is checked)
    grid_items = _flatten(raw.get("grid", {}), "grid")
    _check_size(grid_items, raw.get("samples", 1))
    grid = []
    used = {}
    for label, values in grid_items:
        key, index = _split_key(f"grid.{label}", label)
        where = f"grid.{_label(key, index)}"
        if not isinstance(values, list) or not values:
            raise ConfigError(where, values, "must be a non-empty list of values (the grid points)")
        base_v = _get_dotted(scenario_data, key, where)
        _check_index(where, base_v, index)
        _claim(used, key, index, where)
        for v in values if check else ():
            _check_value(scenario_data, key, index, v, where)
        grid.append(GridAxis(key, index, tuple(values)))

    # random axes
    rnd = raw.get("random", [])
    if isinstance(rnd, dict):
        rnd = [rnd]
    if not isinstance(rnd, list) or not all(isinstance(r, dict) for r in rnd):
        raise ConfigError("random", rnd, "must be an array of tables ([[random]] entries)")
    axes = []
    for j, r in enumerate(rnd):
        where = f"random[{j}]"
        for k in r:
            if k not in RANDOM_KEYS:
                raise ConfigError(f"{where}.{k}", r[k], f"is not a random-axis key{suggest(k, RANDOM_KEYS)}; "
                                                        f"allowed: {', '.join(RANDOM_KEYS)}")
        if "key" not in r:
            raise ConfigError(f"{where}.key", None, "is required: the scenario key to draw, e.g. 'noise.seed'")
        key, index = _split_key(f"{where}.key", r["key"])
        if "index" in r:
            if index is not None:
                raise ConfigError(f"{where}.index", r["index"], "given twice (also as [i] in key)")
            index = _int(f"{where}.index", r["index"], minimum=0)
        where = f"{where} ({_label(key, index)})"
        dist = r.get("distribution")
        if dist not in DISTRIBUTIONS:
            raise ConfigError(f"{where}.distribution", dist, f"must be one of {', '.join(DISTRIBUTIONS)}")
        p0, p1 = DISTRIBUTIONS[dist]
        for k in RANDOM_KEYS[3:7]:
            if k in r and k not in (p0, p1):
                raise ConfigError(f"{where}.{k}", r[k], f"does not apply to distribution {dist!r} ({p0}, {p1})")
        for k in (p0, p1):
            if k not in r:
                raise ConfigError(f"{where}.{k}", None, f"is required for distribution {dist!r}")
        a, b = _finite(f"{where}.{p0}", r[p0]), _finite(f"{where}.{p1}", r[p1])
        integer = _bool(f"{where}.integer", r.get("integer", False))
        if dist == "uniform":
            if integer:
                a, b = _int(f"{where}.low", a), _int(f"{where}.high", b)
                if not a <= b:
                    raise ConfigError(f"{where}.high", b, f"must be >= low = {a}")
            elif not a < b:
                raise ConfigError(f"{where}.high", b, f"must be > low = {a}")
        elif b < 0:
            raise ConfigError(f"{where}.std", b, "must be >= 0")
        apply = r.get("apply", "set")
        if apply not in APPLY_MODES:
            raise ConfigError(f"{where}.apply", apply, f"must be one of {', '.join(APPLY_MODES)}")
        base_v = _get_dotted(scenario_data, key, f"{where}.key")
        _check_index(f"{where}.key", base_v, index)
        elem = base_v if index is None else base_v[index]
        if not _is_num(elem):
            raise ConfigError(f"{where}.key", r["key"], f"must hold a number in the base scenario (it holds {elem!r}); "
                                                        "use index for one element of a list")
        _claim(used, key, index, where)
        ax = RandomAxis(key, index, dist, float(a) if not integer else a, float(b) if not integer else b,
                        integer, apply)
        if check:
            _check_value(scenario_data, key, index, ax.central(elem), where)
        axes.append(ax)

    if axes and "samples" not in raw:
        raise ConfigError("samples", None, "is required with [[random]] axes: the number of draws per grid point")
    samples = _int("samples", raw.get("samples", 1), minimum=1)

    # metrics
    met = raw.get("metrics", {})
    if not isinstance(met, dict):
        raise ConfigError("metrics", met, "must be a table with keep = [...] and optionally [metrics.estimation]")
    for k in met:
        if k not in ("keep", "estimation"):
            raise ConfigError(f"metrics.{k}", met[k], "is not a metrics key; allowed: keep, estimation")
    keep = tuple(_strlist("metrics.keep", met.get("keep", [])))
    est = met.get("estimation", {})
    if not isinstance(est, dict):
        raise ConfigError("metrics.estimation", est, "must be a table of options")
    est = dict(est)
    for k, v in est.items():
        w = f"metrics.estimation.{k}"
        if k not in ESTIMATION_OPTIONS:
            raise ConfigError(w, v, f"is not an option; allowed: {', '.join(ESTIMATION_OPTIONS)}")
        if k == "late":
            if not (isinstance(v, list) and len(v) == 2 and all(_is_num(x) for x in v) and v[0] < v[1]):
                raise ConfigError(w, v, "must be [t0, t1] with t0 < t1 (s)")
        else:
            _finite(w, v)
            if k in ("horizon", "conv_band") and not v > 0:
                raise ConfigError(w, v, "must be > 0")
            if k in ("band_frac", "smooth_s", "t0") and v < 0:
                raise ConfigError(w, v, "must be >= 0")

    # summary, plots, output options
    summ = raw.get("summary", {})
    if not isinstance(summ, dict) or any(k != "by" for k in summ):
        raise ConfigError("summary", summ, "must be a table with by = [parameter names]")
    labels = [a.label for a in grid] + [a.label for a in axes]
    by = tuple(_strlist("summary.by", summ.get("by", [])))
    for b in by:
        if b not in labels:
            raise ConfigError("summary.by", b, f"must be a varied parameter ({', '.join(labels) or 'none'})")
    plots = raw.get("plots", {})
    if not isinstance(plots, dict):
        raise ConfigError("plots", plots, "must be a table (enabled, metrics, params)")
    for k in plots:
        if k not in ("enabled", "metrics", "params"):
            raise ConfigError(f"plots.{k}", plots[k], "is not a plots key; allowed: enabled, metrics, params")
    plots = {"enabled": _bool("plots.enabled", plots.get("enabled", True)),
             "metrics": _strlist("plots.metrics", plots.get("metrics", [])),
             "params": _strlist("plots.params", plots.get("params", []))}
    chunk = raw.get("chunk")
    if chunk is not None:
        chunk = _int("chunk", chunk, minimum=1)
    save_series = _bool("save_series", raw.get("save_series", False))
    fmt = raw.get("series_format", "csv")
    if fmt not in SERIES_FORMATS:
        raise ConfigError("series_format", fmt, f"must be one of {', '.join(SERIES_FORMATS)}")
    rec = _bool("record_plant_params", raw.get("record_plant_params", False))
    if rec and not _plant_param_names(scenario_data):
        raise ConfigError("record_plant_params", True, f"the plant {scenario_data['plant']['model']!r} has no parameters")

    study = Study(name=name, description=description, scenario=scenario_data, seed=seed, samples=samples,
                  common_draws=common, controllers=ctrl, grid=tuple(grid), random=tuple(axes), keep=keep,
                  estimation=est, summary_by=by, plots=plots, chunk=chunk, save_series=save_series,
                  series_format=fmt, record_plant_params=rec)
    if study.n_runs > MAX_RUNS:
        raise ConfigError("grid", study.shape, f"gives {study.n_runs} runs; at most {MAX_RUNS:.0e}")
    # a whole first run's values together (axes were checked one at a time above)
    values, sets = study.run_values(0)
    if check and not study.random:
        _check_sets(scenario_data, sets, "grid (first point)")
    return study


def _check_size(grid_items, samples):
    """Refuse a study of more than :data:`MAX_RUNS` runs from the lengths alone (before any value check)."""
    shape = [len(v) if isinstance(v, list) else 1 for _, v in grid_items]
    n = math.prod(shape) * (samples if isinstance(samples, int) and not isinstance(samples, bool) and samples > 0
                            else 1)
    if n > MAX_RUNS:
        raise ConfigError("grid", shape, f"with samples = {samples} gives {n:.3g} runs; at most {MAX_RUNS:.0e}: "
                                         "use fewer grid values or samples")


def _check_index(where, base_v, index):
    if index is None:
        return
    if not isinstance(base_v, list):
        raise ConfigError(where, base_v, f"has no elements (the base value is not a list), so [{index}] does not apply")
    if not index < len(base_v):
        raise ConfigError(where, index, f"must be an element index in [0, {len(base_v) - 1}]")


def _claim(used, key, index, where):
    prev = used.get(key)
    if prev is not None and (index is None or None in prev or index in prev):
        raise ConfigError(where, _label(key, index), "is varied twice (by two axes)")
    used.setdefault(key, set()).add(index)


def _check_value(data, key, index, value, where):
    if index is None:
        sets = [(key, value)]
    else:
        lst = copy.deepcopy(_get_dotted(data, key, where))
        lst[index] = value
        sets = [(key, lst)]
    _check_sets(data, sets, where, value)


def _check_sets(data, sets, where, value=None):
    try:
        load_scenario(data, sets)
    except ConfigError as exc:
        shown = value if value is not None else dict(sets)
        raise ConfigError(where, shown, f"is not valid for the base scenario ({exc})") from None


def _plant_param_names(scenario_data):
    import importlib

    from ..plants import registry
    plant = registry.plant_model(scenario_data["plant"])
    if not plant.module:
        return ()
    return tuple(getattr(importlib.import_module(plant.module), "PARAM_NAMES", ()))


def _probe_metrics(study):
    """Metric names and list widths from very short runs of the base scenario (every controller)."""
    names, widths = [], {}
    data = study.scenario
    dt = float(data["sim"]["dt"])
    probe_sets = [("sim.t_end", min(float(data["sim"]["t_end"]), 20 * dt)), ("sim.record_every", 1),
                  ("metrics.window", []), ("metrics.settle_until", [])]
    variants = [[]]
    for ax in study.grid:  # every disturbance expression gets its engine compiled once, here
        if ax.key.startswith("disturbance.") and isinstance(ax.values[0], str):
            variants = [v + [(ax.key, x)] for v in variants for x in ax.values]
    for extra in variants:
        sc = load_scenario(data, probe_sets + extra)
        for c in study.controllers:
            try:
                m = compute_metrics(simulate(sc, c))
            except SimulationDiverged:
                continue
            except Exception as exc:  # numba cannot compile a user plant: one line naming file and line
                from ..plants.registry import explain_compile_error
                err = explain_compile_error(exc, sc.plant)
                if err is None:
                    raise
                raise err from None
            for k, v in m.items():
                if k not in names:
                    names.append(k)
                if isinstance(v, list):
                    widths[k] = len(v)
    return names, widths


def _check_plot_names(study):
    for m in study.plots["metrics"]:
        if m not in study.metric_columns:
            raise ConfigError("plots.metrics", m, f"must be a metric column ({', '.join(study.metric_columns)})")
    labels = study.param_labels + study.plant_param_names
    for p in study.plots["params"]:
        if p not in labels:
            raise ConfigError("plots.params", p, f"must be a varied parameter ({', '.join(labels) or 'none'})")


# ----------------------------------------------------------------------------- running one chunk (workers)
_STUDY_CACHE = {}
_CACHE_LOCK = threading.Lock()


def _study_from_payload(payload):
    text = payload["study"]
    with _CACHE_LOCK:
        st = _STUDY_CACHE.get(text)
    if st is None:
        st = load_study(tomllib.loads(text), check=False)
        st = dataclasses.replace(st, metric_columns=tuple(payload["metric_columns"]),
                                 plant_param_names=tuple(payload["plant_param_names"]))
        with _CACHE_LOCK:
            _STUDY_CACHE.clear()
            _STUDY_CACHE[text] = st
    return st


def _table_value(v):
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def _flat_metrics(keep, values):
    out = {}
    for k in keep:
        v = values.get(k)
        if v is None:
            continue
        if isinstance(v, list):
            sfx = ("_lo", "_hi") if len(v) == 2 else [f"_{i}" for i in range(len(v))]
            for s, x in zip(sfx, v):
                out[k + s] = None if x is None else float(x)
        else:
            out[k] = float(v)
    return out


def run_one(study, index, *, series_dir=None, return_series=False):
    """Run one study point with every controller: the table rows (and series if asked).

    Failures (:class:`SimulationDiverged`, an invalid draw's :class:`ConfigError`, a
    metric that cannot be computed) become rows with ``status = "failed"`` and the reason.
    """
    values, sets = study.run_values(index)
    base = {"run": int(index)}
    base.update({k: _table_value(v) for k, v in values.items()})
    rows, series = [], []
    try:
        sc = load_scenario(study.scenario, sets)
    except ConfigError as exc:
        return [dict(base, controller=c, status="failed", reason=f"invalid draw: {exc}")
                for c in study.controllers], series
    if study.plant_param_names:
        dev = sc.p / sc.pn - 1.0
        base.update({n: float(x) for n, x in zip(study.plant_param_names, dev)})
    need_std = any(k not in ESTIMATION_KEYS for k in study.keep)
    need_est = any(k in ESTIMATION_KEYS for k in study.keep)
    for c in study.controllers:
        row = dict(base, controller=c)
        try:
            res = simulate(sc, c)
            m = compute_metrics(res) if need_std else {}
            if need_est:
                m.update(estimation_error_metrics(res, **study.estimation))
        except SimulationDiverged as exc:
            rows.append(dict(row, status="failed", reason=str(exc)))
            continue
        except (ConfigError, ValueError, ArithmeticError) as exc:
            rows.append(dict(row, status="failed", reason=f"{type(exc).__name__}: {exc}"))
            continue
        row.update(_flat_metrics(study.keep, m))
        rows.append(dict(row, status="ok", reason=""))
        if study.save_series:
            fname = f"run{int(index):07d}-{c}.{_SERIES_SUFFIX[study.series_format]}"
            if series_dir is not None:
                _write_series(res, os.path.join(series_dir, fname), study.series_format)
            elif return_series:
                series.append((fname, res))
        # drop the result before the next simulation allocates its own: holding two big
        # record arrays makes the allocator hand out fresh pages (page faults, ~1 ms each)
        del res
    return rows, series


def _write_series(res, path, fmt):
    if fmt == "netcdf":
        res.to_netcdf(path)
    elif fmt == "parquet":
        res.to_parquet(path)
    else:
        res.to_csv(path)


def run_chunk(payload, indices):
    """Worker entry point: run the study points ``indices``; returns rows, series and timing."""
    t0 = time.perf_counter()
    study = _study_from_payload(payload)
    rows, series = [], []
    for i in indices:
        r, s = run_one(study, i, series_dir=payload.get("series_dir"), return_series=payload.get("return_series"))
        rows += r
        series += s
    return {"indices": list(indices), "rows": rows, "series": series, "busy_s": time.perf_counter() - t0,
            "pid": os.getpid()}


def _worker_init():
    """Pool workers: leave Ctrl-C to the parent; exit when the parent dies (e.g. SIGKILL).

    A forkserver worker's OS parent is the fork server, which itself waits for its
    children, so the worker watches the sweep process through multiprocessing's parent
    sentinel instead of ``getppid``.
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = mp.parent_process()
    if parent is None or parent.sentinel is None:  # pragma: no cover - not started by multiprocessing
        return

    def watch():
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="dobtsmc-parent-watch").start()


# ----------------------------------------------------------------------------- executors
def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _mp_context():
    """forkserver (preloading the package, so a worker starts in ~0.1 s) where available, else spawn.

    Plain fork is avoided: the parent may hold threads (numba, matplotlib, tqdm).
    """
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["dobtsmc.analysis.study"])
        return ctx
    return mp.get_context("spawn")


def _run_serial(payload, make_chunks):
    for c in make_chunks(1):
        yield run_chunk(payload, c)


def _run_pool(payload, make_chunks, n):
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    chunks = make_chunks(n)
    ex = ProcessPoolExecutor(max_workers=min(n, len(chunks)), mp_context=_mp_context(), initializer=_worker_init)
    finished = False
    try:
        pending = {ex.submit(run_chunk, payload, c) for c in chunks}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield f.result()
        finished = True
    finally:
        if finished:
            ex.shutdown(wait=True)
        else:  # Ctrl-C or an error: never wait on busy workers (a shutdown could hang)
            _stop_pool(ex)


POOL_STOP_S = 5.0  # at most this long to stop the workers of an interrupted sweep


def _stop_pool(ex):
    """Cancel what has not started, terminate the workers, join them within :data:`POOL_STOP_S`."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.terminate()
        except (OSError, AttributeError):
            pass
    deadline = time.monotonic() + POOL_STOP_S
    for p in procs:
        try:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
        except (OSError, AttributeError, AssertionError, ValueError):
            pass


def _run_map(payload, make_chunks, mapper):
    yield from mapper(functools.partial(run_chunk, payload), make_chunks(_cores()))


def _run_dask(payload, make_chunks, address, n):
    try:
        import distributed
    except ImportError:
        raise ConfigError("--dask", address, "needs dask.distributed: pip install 'dobtsmc[dask]'") from None
    import logging

    cluster = None
    if address == "local":
        n = min(n, len(make_chunks(n)))
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                           dashboard_address=None, silence_logs=logging.WARNING)
        target = cluster
    else:
        target = address
    try:
        try:
            client = distributed.Client(target, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError("--dask", address, f"cannot connect to the scheduler ({exc})") from None
        try:
            # chunks sized for the workers the scheduler actually has (a running cluster brings its own)
            chunks = make_chunks(sum(client.nthreads().values()) or 1)
            pl = client.scatter(payload, broadcast=True)
            futs = [client.submit(run_chunk, pl, c, pure=False) for c in chunks]
            try:
                for f in distributed.as_completed(futs):
                    yield f.result()
            finally:
                client.cancel(futs)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


# ----------------------------------------------------------------------------- the sweep
@dataclass
class SweepResult:
    """What :func:`run_study` returns.

    Attributes
    ----------
    out : str
        The output folder.
    table : pyarrow.Table
        The tidy result table (``results.parquet``), sorted by run and controller.
    summary : list of dict
        ``summary.csv`` rows (group, metric, n_ok, n_failed, n_nan, median, worst).
    n_runs, n_ran, n_failed : int
        Study points in total, points computed by this call, failed rows.
    elapsed_s, busy_s : float
        Wall time of this call and the summed worker time of its chunks.
    """

    out: str
    table: object
    summary: list
    n_runs: int
    n_ran: int
    n_failed: int
    elapsed_s: float
    busy_s: float
    study: Study = None

    def to_pandas(self):
        return self.table.to_pandas()


def table_schema(study):
    """The pyarrow schema of the result table."""
    import pyarrow as pa

    fields = [pa.field("run", pa.int64()), pa.field("controller", pa.string())]
    for ax in study.grid:
        fields.append(pa.field(ax.label, _grid_type(ax.values)))
    for ax in study.random:
        fields.append(pa.field(ax.label, pa.int64() if ax.integer else pa.float64()))
    fields += [pa.field(n, pa.float64()) for n in study.plant_param_names]
    fields += [pa.field(m, pa.float64()) for m in study.metric_columns]
    fields += [pa.field("status", pa.string()), pa.field("reason", pa.string())]
    return pa.schema(fields)


def _grid_type(values):
    import pyarrow as pa

    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(_is_num(v) for v in values):
        return pa.float64()
    return pa.string()  # strings, and lists as JSON text


def _write_parquet(table, path):
    import pyarrow.parquet as pq

    atomic_write(path, lambda tmp: pq.write_table(table, tmp), suffix=".tmp")


def _read_parts(parts_dir, schema):
    import pyarrow.parquet as pq

    tables = []
    if not os.path.isdir(parts_dir):
        return tables
    for name in sorted(os.listdir(parts_dir)):
        path = os.path.join(parts_dir, name)
        if name.startswith("."):  # an unfinished temporary of a killed sweep
            os.unlink(path)
            continue
        if not name.endswith(".parquet"):
            continue
        try:
            t = pq.read_table(path)
        except (OSError, ValueError) as exc:  # pyarrow.ArrowInvalid is a ValueError
            raise ConfigError("--resume", path, f"is not a readable Parquet part ({str(exc)[:120]}); delete it "
                                                "and --resume again to recompute its runs") from None
        if not t.schema.equals(schema):
            raise ConfigError("--resume", path, "was written with other columns than this study gives; "
                                                "use another --out")
        tables.append(t)
    return tables


def _combine(tables, schema, controllers):
    import pyarrow as pa

    if not tables:
        return schema.empty_table()
    t = pa.concat_tables(tables)
    run = t.column("run").to_numpy()
    corder = {c: i for i, c in enumerate(controllers)}
    ctl = np.array([corder.get(c, len(corder)) for c in t.column("controller").to_pylist()])
    order = np.lexsort((ctl, run))
    t = t.take(pa.array(order))
    run, ctl = run[order], ctl[order]
    dup = np.zeros(len(run), bool)
    dup[1:] = (run[1:] == run[:-1]) & (ctl[1:] == ctl[:-1])
    if dup.any():
        print(f"dobtsmc: warning: {int(dup.sum())} duplicate rows in the part files (dropped)", file=sys.stderr)
        t = t.filter(pa.array(~dup))
    return t


def _preload_pyarrow():
    """pyarrow imports pandas (when installed) on its first conversion: ~0.6 s, paid off the critical path."""
    try:
        import pyarrow as pa

        pa.array([0.0])
    except Exception:  # pragma: no cover - the real use reports it
        pass


def _auto_chunk(n_todo, n_workers):
    return max(1, min(MAX_CHUNK, math.ceil(n_todo / (4 * max(1, n_workers)))))


def run_study(study, out, *, workers=None, dask=None, resume=False, progress=True):
    """Run a study into the folder ``out``.

    Parameters
    ----------
    study : Study, dict, str or path
        A :class:`Study` or anything :func:`load_study` takes.
    out : path
        Output folder: ``study.toml`` (written before the first run), ``parts/`` (one
        Parquet file per finished chunk, written atomically), ``results.parquet`` (all
        rows), ``summary.csv``, ``summary.md``, ``dist_<metric>.png``, ``vs_<param>.png``
        and, with ``save_series = true``, ``series/run<index>-<controller>.csv``.
    workers : int or callable, optional
        Local processes (default: the usable cores; 1 runs in this process), the number of
        Dask LocalCluster workers with ``dask="local"``, or a map-like callable
        ``workers(func, iterable)`` (scipy style, e.g. ``pool.map``) that runs the chunks.
    dask : {None, "local", "tcp://host:port"}
        Run on a Dask LocalCluster on 127.0.0.1, or on a running scheduler.
    resume : bool
        Continue a sweep in ``out``: runs found in ``out/parts`` are kept, only the
        missing run indices are computed (each exactly once).
    progress : bool
        A tqdm progress bar (rate and ETA) on stderr.

    Returns
    -------
    SweepResult
    """
    t_start = time.perf_counter()
    threading.Thread(target=_preload_pyarrow, daemon=True).start()  # overlaps the probe below
    study = load_study(study).prepared()
    mapper, n_workers = _check_executor(workers, dask)
    out = check_path(out)
    created = not os.path.exists(out)
    os.makedirs(out, exist_ok=True)
    lock = _lock_folder(out)
    try:
        return _run_in_folder(study, out, mapper, dask, n_workers, resume, progress, t_start)
    except BaseException:
        if created and not _has_parts(os.path.join(out, "parts")):  # nothing to resume: leave no folder
            lock.close()
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        lock.close()


def _check_executor(workers, dask):
    """``(mapper, n_workers)`` from the ``workers`` / ``dask`` arguments (checked)."""
    mapper = None
    if callable(workers):
        mapper, workers = workers, None
        if dask is not None:
            raise ConfigError("workers", "<callable>", "cannot be combined with dask")
    elif workers is not None:
        workers = _int("--workers", workers, minimum=1)
    if dask is not None:
        if not isinstance(dask, str) or not (dask == "local" or re.match(r"^[a-z+]+://\S+$", dask)
                                             or re.match(r"^[\w.\-]+:\d+$", dask)):
            raise ConfigError("--dask", dask, "must be 'local' or a scheduler address such as tcp://host:8786")
        if dask != "local" and workers is not None:
            raise ConfigError("--workers", workers, "applies to the local pool and --dask local; "
                                                    "a running scheduler brings its own workers")
    return mapper, workers or _cores()


LOCK_NAME = ".lock"


def _lock_folder(out):
    """An exclusive lock on ``out/.lock`` for the whole sweep (released when the process ends, even
    by SIGKILL): a second sweep or ``--resume`` of the same folder is refused while one runs."""
    fh = open(os.path.join(out, LOCK_NAME), "a+")
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return fh
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        owner = fh.read().strip() or "?"
        fh.close()
        raise ConfigError("--out", out, f"is in use by another sweep (process {owner}); wait for it to finish "
                                        "or choose another --out") from None
    fh.seek(0)
    fh.truncate()
    fh.write(str(os.getpid()))
    fh.flush()
    return fh


def _has_parts(parts_dir):
    return os.path.isdir(parts_dir) and any(n.endswith(".parquet") for n in os.listdir(parts_dir))


def _saved_study(study_path, out):
    """The study recorded in ``out/study.toml`` (one line if it is corrupt)."""
    try:
        with open(study_path, "rb") as fh:
            raw = tomllib.loads(fh.read().decode())
        return load_study(raw).prepared()
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, ConfigError, KeyError, TypeError, ValueError) as exc:
        raise ConfigError("--resume", study_path, f"is not a readable study ({str(exc)[:150]}); it records "
                                                  "the sweep of this folder: restore it, or start over in "
                                                  "another --out") from None


def _prepare_folder(study, out, resume, text):
    """Check ``out`` against the study (new sweep or --resume); write study.toml; the finished parts."""
    parts_dir = os.path.join(out, "parts")
    study_path = os.path.join(out, "study.toml")
    existing = os.path.isfile(study_path)
    has_parts = _has_parts(parts_dir)
    if (existing or has_parts) and not resume:
        raise ConfigError("--out", out, "already holds a sweep (study.toml, parts/); continue it with --resume "
                                        "or choose another folder")
    if has_parts and not existing:
        raise ConfigError("--resume", out, "has parts/ but no study.toml to check them against; use another --out")
    if existing:
        saved = _saved_study(study_path, out)
        if saved != study:
            diff = [k for k, v in study.to_dict().items() if saved.to_dict().get(k) != v]
            raise ConfigError("--resume", out, f"out/study.toml holds a different study (differs in: "
                                               f"{', '.join(diff)}); resume with the same study or use another --out")
    else:
        atomic_write_text(study_path, text)
    os.makedirs(parts_dir, exist_ok=True)
    return parts_dir, (_read_parts(parts_dir, table_schema(study)) if resume else [])


def _run_in_folder(study, out, mapper, dask, n_workers, resume, progress, t_start):
    text = study.to_toml()
    schema = table_schema(study)
    parts_dir, tables = _prepare_folder(study, out, resume, text)
    done = set()
    for t in tables:
        done.update(t.column("run").to_pylist())
    todo = [i for i in range(study.n_runs) if i not in done]

    series_dir = None
    remote = mapper is not None or (dask is not None and dask != "local")
    if study.save_series:
        series_dir = os.path.join(out, "series")
        os.makedirs(series_dir, exist_ok=True)
    payload = {"study": text, "metric_columns": list(study.metric_columns),
               "plant_param_names": list(study.plant_param_names),
               "series_dir": None if remote else series_dir, "return_series": remote and study.save_series}

    def make_chunks(n):  # about 4 chunks per worker for balance, at most MAX_CHUNK runs each
        size = study.chunk or _auto_chunk(len(todo), n)
        return [todo[k:k + size] for k in range(0, len(todo), size)]

    if not todo:
        it = iter(())
    elif mapper is not None:
        it = _run_map(payload, make_chunks, mapper)
    elif dask is not None:
        it = _run_dask(payload, make_chunks, dask, n_workers)
    elif n_workers == 1:
        it = _run_serial(payload, make_chunks)
    else:
        it = _run_pool(payload, make_chunks, n_workers)
    busy = _collect(it, study, schema, tables, parts_dir, series_dir, len(done), progress)

    table = _combine(tables, schema, study.controllers)
    _write_parquet(table, os.path.join(out, "results.parquet"))
    summary = summarize(table, study)
    write_summary(summary, study, out)
    if study.plots["enabled"]:
        plot_study(table, study, out)
    n_failed = int(sum(s != "ok" for s in table.column("status").to_pylist()))
    return SweepResult(out=out, table=table, summary=summary, n_runs=study.n_runs, n_ran=len(todo),
                       n_failed=n_failed, elapsed_s=time.perf_counter() - t_start, busy_s=busy, study=study)


def _collect(it, study, schema, tables, parts_dir, series_dir, n_done0, progress):
    """Write each finished chunk as a part file (and its series) as it arrives; returns the busy time.

    Ctrl-C raises :class:`KeyboardInterrupt` with the message to print (the CLI prints it once).
    """
    from tqdm.auto import tqdm

    import pyarrow as pa

    bar = tqdm(total=study.n_runs, initial=n_done0, unit="run", desc=study.name, file=sys.stderr,
               disable=not progress, dynamic_ncols=True, smoothing=0.05)
    busy = 0.0
    n_failed_new = 0
    try:
        for res in it:
            for fname, sres in res["series"]:
                _write_series(sres, os.path.join(series_dir, fname), study.series_format)
            t = pa.Table.from_pylist(res["rows"], schema=schema)
            _write_parquet(t, os.path.join(parts_dir, f"part-{min(res['indices']):07d}.parquet"))
            tables.append(t)
            busy += res["busy_s"]
            n_failed_new += sum(r["status"] != "ok" for r in res["rows"])
            bar.update(len(res["indices"]))
            if n_failed_new:
                bar.set_postfix(failed=n_failed_new, refresh=False)
    except KeyboardInterrupt:
        bar.close()  # (idempotent) so the message starts on its own line
        n_done = sum(t.num_rows for t in tables) // max(1, len(study.controllers))
        if not n_done:
            raise KeyboardInterrupt("interrupted before any run finished") from None
        raise KeyboardInterrupt(f"interrupted after {n_done} of {study.n_runs} runs; the finished ones are in "
                                f"{parts_dir}; continue with --resume") from None
    finally:
        bar.close()
        close = getattr(it, "close", None)
        if close is not None:
            close()
    return busy


# ----------------------------------------------------------------------------- summary
def _worst(metric, v):
    """``min`` for lower band edges (``*_lo``), else ``max``: the direction that is worse."""
    return float(np.min(v)) if metric.endswith("_lo") else float(np.max(v))


def summarize(table, study):
    """Per controller (and ``summary.by`` values): median and worst of each metric column.

    ``n_ok`` counts rows with a value, ``n_nan`` values that are NaN (e.g. a settle time
    never reached; they are left out of median and worst), ``n_failed`` failed rows.
    """
    cols = table.to_pydict()
    status = np.array(cols["status"], dtype=object)
    keys = ["controller"] + list(study.summary_by)
    groups = {}
    for i in range(table.num_rows):
        groups.setdefault(tuple(cols[k][i] for k in keys), []).append(i)
    corder = {c: j for j, c in enumerate(study.controllers)}
    out = []
    for g in sorted(groups, key=lambda g: (corder.get(g[0], 99),) + tuple(_sortable(x) for x in g[1:])):
        idx = np.array(groups[g])
        ok = idx[status[idx] == "ok"]
        n_failed = int(len(idx) - len(ok))
        for m in study.metric_columns:
            vals = [cols[m][i] for i in ok]
            v = np.array([x for x in vals if x is not None], dtype=np.float64)
            if v.size == 0:
                continue
            fin = v[~np.isnan(v)]
            row = dict(zip(keys, g))
            row.update(metric=m, n_ok=int(v.size), n_failed=n_failed, n_nan=int(v.size - fin.size),
                       median=float(np.median(fin)) if fin.size else float("nan"),
                       worst=_worst(m, fin) if fin.size else float("nan"))
            out.append(row)
    return out


def _sortable(x):
    return (0, x, "") if _is_num(x) else (1, 0, str(x))


def _fmt(v):
    return "nan" if isinstance(v, float) and math.isnan(v) else f"{v:.4g}"


def summary_markdown(summary, study):
    """The summary as Markdown: one table per controller (and ``summary.by`` group)."""
    keys = ["controller"] + list(study.summary_by)
    lines = [f"# {study.name}: {study.n_runs} runs x {len(study.controllers)} controllers", ""]
    if study.description:
        lines += [study.description, ""]
    current = None
    for row in summary:
        g = tuple(row[k] for k in keys)
        if g != current:
            current = g
            head = row["controller"] + "".join(f", {k} = {row[k]}" for k in study.summary_by)
            lines += ["", f"## {head}", "", "| metric | median | worst | n | NaN | failed |",
                      "|---|---:|---:|---:|---:|---:|"]
        lines.append(f"| {row['metric']} | {_fmt(row['median'])} | {_fmt(row['worst'])} | {row['n_ok']} | "
                     f"{row['n_nan']} | {row['n_failed']} |")
    return "\n".join(lines).strip() + "\n"


def write_summary(summary, study, out):
    """``summary.csv`` (long format) and ``summary.md``."""
    keys = ["controller"] + list(study.summary_by) + ["metric", "n_ok", "n_failed", "n_nan", "median", "worst"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for row in summary:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write_text(os.path.join(out, "summary.csv"), buf.getvalue())
    md = summary_markdown(summary, study)
    atomic_write_text(os.path.join(out, "summary.md"), md)


# ----------------------------------------------------------------------------- plots
def _safe(name):
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_")


def plot_study(table, study, out):
    """``dist_<metric>.png`` (box plot per controller [x summary.by]) and ``vs_<param>.png``.

    ``vs_<param>.png`` has one panel per plotted metric: every ok run as a dot and, for
    a grid parameter, the median per grid value as a line, per controller.  Default
    metrics: every metric column; default parameters: the grid axes with numeric values
    and the non-integer random axes.
    """
    from ..report.plots import COLORS, LABELS, _plt

    plt = _plt()
    cols = table.to_pydict()
    ok = np.array([s == "ok" for s in cols["status"]], bool)
    metrics = study.plots["metrics"] or list(study.metric_columns)
    params = study.plots["params"] or ([a.label for a in study.grid if all(_is_num(v) for v in a.values)]
                                       + [a.label for a in study.random if not a.integer])
    ctl = np.array(cols["controller"], dtype=object)
    keys = list(study.summary_by)
    written = []

    def values(m, mask):
        return np.array([np.nan if x is None else x for x in np.array(cols[m], dtype=object)[mask]], dtype=float)

    for m in metrics:
        groups, labels, colors = [], [], []
        gvals = sorted({tuple(cols[k][i] for k in keys) for i in range(table.num_rows)},
                       key=lambda g: tuple(_sortable(x) for x in g)) if keys else [()]
        for c in study.controllers:
            for g in gvals:
                mask = ok & (ctl == c)
                for k, x in zip(keys, g):
                    mask &= np.array([y == x for y in cols[k]])
                v = values(m, mask)
                v = v[np.isfinite(v)]
                if v.size == 0:
                    continue
                groups.append(v)
                labels.append(LABELS.get(c, c) + "".join(f"\n{k.split('.')[-1]}={x}" for k, x in zip(keys, g)))
                colors.append(COLORS.get(c, "tab:gray"))
        if not groups:
            continue
        fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(groups) + 1.5), 3.4), dpi=100)
        bp = ax.boxplot(groups, patch_artist=True, widths=0.6)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
        for patch, col in zip(bp["boxes"], colors):
            patch.set_facecolor(col)
            patch.set_alpha(0.45)
        ax.set_title(f"{study.name}: {m} ({sum(len(g) for g in groups)} runs)", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        fig.tight_layout()
        path = os.path.join(out, f"dist_{_safe(m)}.png")
        fig.savefig(path)
        plt.close(fig)
        written.append(path)

    grid_labels = {a.label for a in study.grid}
    for p in params:
        pv = np.array([np.nan if x is None else x for x in cols[p]], dtype=float) if p in cols else None
        if pv is None:
            continue
        nm = len(metrics)
        ncol = min(3, nm)
        nrow = math.ceil(nm / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.6 * nrow), dpi=90, squeeze=False)
        for ax, m in zip(axes.ravel(), metrics):
            for c in study.controllers:
                mask = ok & (ctl == c)
                x, y = pv[mask], values(m, mask)
                fin = np.isfinite(x) & np.isfinite(y)
                if not fin.any():
                    continue
                col = COLORS.get(c, "tab:gray")
                ax.plot(x[fin], y[fin], ".", ms=3, alpha=0.35, color=col)
                if p in grid_labels:
                    ux = np.unique(x[fin])
                    med = [np.median(y[fin][x[fin] == u]) for u in ux]
                    ax.plot(ux, med, "-o", ms=3, lw=1.2, color=col, label=LABELS.get(c, c))
                else:
                    ax.plot([], [], ".", color=col, label=LABELS.get(c, c))
            ax.set_title(m, fontsize=8)
            ax.set_xlabel(p, fontsize=7)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        for ax in axes.ravel()[nm:]:
            ax.set_visible(False)
        handles, labels = axes.ravel()[0].get_legend_handles_labels()
        if handles:  # below the panels, never over a trace
            fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=7, frameon=False)
        fig.suptitle(f"{study.name}: metrics against {p}", fontsize=9)
        fig.tight_layout(rect=(0, 0.06 if handles else 0, 1, 1))
        path = os.path.join(out, f"vs_{_safe(p)}.png")
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


# ----------------------------------------------------------------------------- command line
def cli_sweep(args):
    """``dobtsmc sweep STUDY --out DIR [--workers N] [--dask local|ADDRESS] [--resume]``.

    Prints the summary (Markdown) on stdout; returns the exit code (0 when every run was
    attempted, even if some are recorded as failed).
    """
    if args.list:
        for name in builtin_studies():
            raw, _ = read_study_data(name)
            print(f"{name:18s} {raw.get('description', '')}")
        return 0
    if args.study is None:
        raise ConfigError("study", None, f"is required: a built-in study ({', '.join(builtin_studies())}) "
                                         "or a study TOML file")
    if args.show:
        read_study_data(args.study)  # checks it exists and parses
        if args.study in builtin_studies() and not os.path.isfile(args.study):
            sys.stdout.write((resources.files("dobtsmc.studies") / f"{args.study}.toml").read_text())
        else:
            with open(args.study, encoding="utf-8") as fh:
                sys.stdout.write(fh.read())
        return 0
    if args.out is None:
        raise ConfigError("--out", None, "is required to run a sweep: the folder for its results")
    res = run_study(args.study, args.out, workers=args.workers, dask=args.dask, resume=args.resume,
                    progress=not args.no_progress)
    sys.stdout.write(summary_markdown(res.summary, res.study))
    msg = (f"\n{res.n_runs} runs x {len(res.study.controllers)} controllers "
           f"({res.n_ran} computed now, {res.n_runs - res.n_ran} resumed) in {res.elapsed_s:.1f} s")
    if res.n_failed:
        msg += f"; {res.n_failed} rows failed (status/reason in results.parquet)"
    print(msg + f"\nwrote {res.out}")
    return 0
