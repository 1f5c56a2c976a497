"""Reading and validating a study file (or dict) into a :class:`~.model.Study`."""

from __future__ import annotations

import copy
import math
import os
import tomllib
from importlib import resources

from ... import validate as v
from ..._io import read_config
from ...controllers.spec import CONTROLLERS
from ...errors import ConfigError
from ...scenario import builtin_names, load_scenario, read_sections, resolve, suggest
from .checks import check_index, check_sets, check_value, claim, plant_param_names
from .keys import flatten, get_dotted, label, split_key
from .model import (
    APPLY_MODES,
    DISTRIBUTIONS,
    ESTIMATION_OPTIONS,
    MAX_RUNS,
    RANDOM_KEYS,
    SERIES_FORMATS,
    STUDY_KEYS,
    GridAxis,
    RandomAxis,
    Study,
)

__all__ = ["builtin_studies", "read_study_data", "load_study"]


def builtin_studies() -> list:
    """Names of the built-in studies (``src/dobtsmc/studies/*.toml``)."""
    return sorted(p.name[:-5] for p in resources.files("dobtsmc.studies").iterdir() if p.name.endswith(".toml"))


def read_study_data(source) -> tuple:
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
    raise ConfigError(
        "study",
        src,
        f"is neither a file nor a built-in study ({', '.join(builtin_studies())}){suggest(src, builtin_studies())}",
    )


def _parse(text, where):
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(where, "<file>", f"is not valid TOML: {exc}") from None
    except ValueError as exc:  # an integer beyond Python's digit limit
        raise ConfigError(where, "<file>", f"cannot be read: {str(exc).splitlines()[0]}") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise ConfigError(where, "<file>", "cannot be read: arrays or tables nested too deeply") from None


def load_study(source, *, base_dir=None, check: bool = True) -> Study:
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
    _refuse_unknown_keys(raw)
    sc = _base_scenario(raw, folder)
    head = _header(raw, source, sc.controllers)
    used = {}  # key -> indices varied by an axis
    grid = _grid_axes(raw, sc.data, used, check)
    axes = _random_axes(raw, sc.data, used, check)
    if axes and "samples" not in raw:
        raise ConfigError("samples", None, "is required with [[random]] axes: the number of draws per grid point")
    samples = v.integer("samples", raw.get("samples", 1), minimum=1)
    keep, est = _metrics_options(raw.get("metrics", {}))
    labels = [a.label for a in grid] + [a.label for a in axes]
    study = Study(
        **head,
        scenario=sc.data,
        samples=samples,
        grid=tuple(grid),
        random=tuple(axes),
        keep=keep,
        estimation=est,
        summary_by=_summary_by(raw.get("summary", {}), labels),
        plots=_plots(raw.get("plots", {})),
        **_output_options(raw, sc.data),
    )
    _check_whole(study, sc.data, check)
    return study


def _refuse_unknown_keys(raw: dict) -> None:
    for k in raw:
        if k not in STUDY_KEYS:
            raise ConfigError(
                k, raw[k], f"is not a study key{suggest(k, STUDY_KEYS)}; allowed: {', '.join(STUDY_KEYS)}"
            )


def _check_whole(study: Study, scenario: dict, check: bool) -> None:
    """The study as a whole: its size, and (``check``) a whole first run's values together."""
    if study.n_runs > MAX_RUNS:
        raise ConfigError("grid", study.shape, f"gives {study.n_runs} runs; at most {MAX_RUNS:.0e}")
    if check and not study.random:  # the axes were checked one at a time
        _, sets = study.run_values(0)
        check_sets(scenario, sets, "grid (first point)")


def _base_source(raw: dict, folder: str) -> object:
    """What :func:`~dobtsmc.scenario.resolve` reads: a resolved table, a built-in name or a file path."""
    if "scenario" in raw:
        if "base" in raw or "set" in raw:
            raise ConfigError("scenario", "<table>", "is a full resolved scenario; do not combine it with base or set")
        if not isinstance(raw["scenario"], dict):
            raise ConfigError("scenario", raw["scenario"], "must be a table (a resolved scenario)")
        return raw["scenario"]
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        raise ConfigError(
            "base",
            base,
            f"must name a built-in scenario ({', '.join(builtin_names())}) "
            "or a scenario file (relative to the study file)",
        )
    if base.endswith(".toml") or "/" in base or os.sep in base:
        path = base if os.path.isabs(base) else os.path.join(folder, base)
        if not os.path.isfile(path):
            raise ConfigError("base", base, f"no such scenario file ({path})")
        return path
    if base in builtin_names():
        return base
    raise ConfigError(
        "base", base, f"must name a built-in scenario ({', '.join(builtin_names())}) or a scenario file ending in .toml"
    )


def _base_scenario(raw: dict, folder: str):
    """The base scenario with ``[set]`` applied (a :class:`~dobtsmc.scenario.Scenario`)."""
    base_src = _base_source(raw, folder)
    sets = flatten(raw.get("set", {}), "set")
    for key, _ in sets:
        split_key("set", key)
    try:
        return load_scenario(resolve(base_src, sets))
    except ConfigError as exc:
        where = "set" if sets else ("scenario" if "scenario" in raw else "base")
        raise ConfigError(f"{where}: {exc.key}", exc.value, exc.allowed) from None


def _header(raw: dict, source, default_controllers) -> dict:
    """name, description, seed, common_draws and controllers."""
    name = raw.get(
        "name", os.path.splitext(os.path.basename(os.fspath(source)))[0] if not isinstance(source, dict) else "study"
    )
    if not isinstance(name, str) or not name:
        raise ConfigError("name", name, "must be a non-empty string")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", description, "must be a string")
    seed = v.integer("seed", raw.get("seed", 0), minimum=0)
    common = v.boolean("common_draws", raw.get("common_draws", True))
    ctrl = tuple(v.str_list("controllers", raw.get("controllers", list(default_controllers)), CONTROLLERS))
    if not ctrl:
        raise ConfigError("controllers", [], f"must name at least one of {', '.join(CONTROLLERS)}")
    return {"name": name, "description": description, "seed": seed, "common_draws": common, "controllers": ctrl}


def _check_size(grid_items: list, samples: object) -> None:
    """Refuse a study of more than :data:`MAX_RUNS` runs from the lengths alone (before any value check)."""
    shape = [len(v) if isinstance(v, list) else 1 for _, v in grid_items]
    n = math.prod(shape) * (
        samples if isinstance(samples, int) and not isinstance(samples, bool) and samples > 0 else 1
    )
    if n > MAX_RUNS:
        raise ConfigError(
            "grid",
            shape,
            f"with samples = {samples} gives {n:.3g} runs; at most {MAX_RUNS:.0e}: use fewer grid values or samples",
        )


def _grid_axes(raw: dict, data: dict, used: dict, check: bool) -> list:
    """The grid axes; their size first (a 2e9-run grid is refused before any value is checked)."""
    grid_items = flatten(raw.get("grid", {}), "grid")
    _check_size(grid_items, raw.get("samples", 1))
    grid = []
    for name, values in grid_items:
        key, index = split_key(f"grid.{name}", name)
        where = f"grid.{label(key, index)}"
        if not isinstance(values, list) or not values:
            raise ConfigError(where, values, "must be a non-empty list of values (the grid points)")
        check_index(where, get_dotted(data, key, where), index)
        claim(used, key, index, where)
        for x in values if check else ():
            check_value(data, key, index, x, where)
        grid.append(GridAxis(key, index, tuple(values)))
    return grid


def _random_axes(raw: dict, data: dict, used: dict, check: bool) -> list:
    """The ``[[random]]`` axes, each checked with a representative draw (if ``check``)."""
    rnd = raw.get("random", [])
    if isinstance(rnd, dict):
        rnd = [rnd]
    if not isinstance(rnd, list) or not all(isinstance(r, dict) for r in rnd):
        raise ConfigError("random", rnd, "must be an array of tables ([[random]] entries)")
    axes = []
    for j, r in enumerate(rnd):
        ax, elem, where = _random_axis(f"random[{j}]", r, data)
        claim(used, ax.key, ax.index, where)
        if check:
            check_value(data, ax.key, ax.index, ax.central(elem), where)
        axes.append(ax)
    return axes


def _random_key(where: str, r: dict) -> tuple:
    """``(key, index)`` of one random axis (keys checked; ``index`` given at most once)."""
    for k in r:
        if k not in RANDOM_KEYS:
            raise ConfigError(
                f"{where}.{k}",
                r[k],
                f"is not a random-axis key{suggest(k, RANDOM_KEYS)}; allowed: {', '.join(RANDOM_KEYS)}",
            )
    if "key" not in r:
        raise ConfigError(f"{where}.key", None, "is required: the scenario key to draw, e.g. 'noise.seed'")
    key, index = split_key(f"{where}.key", r["key"])
    if "index" in r:
        if index is not None:
            raise ConfigError(f"{where}.index", r["index"], "given twice (also as [i] in key)")
        index = v.integer(f"{where}.index", r["index"], minimum=0)
    return key, index


def _distribution(where: str, r: dict) -> tuple:
    """``(distribution, a, b, integer)``: the checked parameters of one random axis."""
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
    a, b = v.finite(f"{where}.{p0}", r[p0]), v.finite(f"{where}.{p1}", r[p1])
    integer = v.boolean(f"{where}.integer", r.get("integer", False))
    if dist == "uniform":
        if integer:
            a, b = v.integer(f"{where}.low", a), v.integer(f"{where}.high", b)
            if not a <= b:
                raise ConfigError(f"{where}.high", b, f"must be >= low = {a}")
        elif not a < b:
            raise ConfigError(f"{where}.high", b, f"must be > low = {a}")
    elif b < 0:
        raise ConfigError(f"{where}.std", b, "must be >= 0")
    return dist, (a if integer else float(a)), (b if integer else float(b)), integer


def _random_axis(where: str, r: dict, data: dict) -> tuple:
    """``(RandomAxis, base element, where)`` of the entry ``r``."""
    key, index = _random_key(where, r)
    where = f"{where} ({label(key, index)})"
    dist, a, b, integer = _distribution(where, r)
    apply = r.get("apply", "set")
    if apply not in APPLY_MODES:
        raise ConfigError(f"{where}.apply", apply, f"must be one of {', '.join(APPLY_MODES)}")
    base_v = get_dotted(data, key, f"{where}.key")
    check_index(f"{where}.key", base_v, index)
    elem = base_v if index is None else base_v[index]
    if not v.is_num(elem):
        raise ConfigError(
            f"{where}.key",
            r["key"],
            f"must hold a number in the base scenario (it holds {elem!r}); use index for one element of a list",
        )
    return RandomAxis(key, index, dist, a, b, integer, apply), elem, where


def _metrics_options(met: object) -> tuple:
    """``(keep, estimation)`` from the ``[metrics]`` table."""
    if not isinstance(met, dict):
        raise ConfigError("metrics", met, "must be a table with keep = [...] and optionally [metrics.estimation]")
    for k in met:
        if k not in ("keep", "estimation"):
            raise ConfigError(f"metrics.{k}", met[k], "is not a metrics key; allowed: keep, estimation")
    keep = tuple(v.str_list("metrics.keep", met.get("keep", [])))
    est = met.get("estimation", {})
    if not isinstance(est, dict):
        raise ConfigError("metrics.estimation", est, "must be a table of options")
    est = dict(est)
    for k, x in est.items():
        _estimation_option(f"metrics.estimation.{k}", k, x)
    return keep, est


def _estimation_option(where: str, k: str, x: object) -> None:
    if k not in ESTIMATION_OPTIONS:
        raise ConfigError(where, x, f"is not an option; allowed: {', '.join(ESTIMATION_OPTIONS)}")
    if k == "late":
        if not (isinstance(x, list) and len(x) == 2 and all(v.is_num(y) for y in x) and x[0] < x[1]):
            raise ConfigError(where, x, "must be [t0, t1] with t0 < t1 (s)")
        return
    v.finite(where, x)
    if k in ("horizon", "conv_band") and not x > 0:
        raise ConfigError(where, x, "must be > 0")
    if k in ("band_frac", "smooth_s", "t0") and x < 0:
        raise ConfigError(where, x, "must be >= 0")


def _summary_by(summ: object, labels: list) -> tuple:
    if not isinstance(summ, dict) or any(k != "by" for k in summ):
        raise ConfigError("summary", summ, "must be a table with by = [parameter names]")
    by = tuple(v.str_list("summary.by", summ.get("by", [])))
    for b in by:
        if b not in labels:
            raise ConfigError("summary.by", b, f"must be a varied parameter ({', '.join(labels) or 'none'})")
    return by


def _plots(plots: object) -> dict:
    if not isinstance(plots, dict):
        raise ConfigError("plots", plots, "must be a table (enabled, metrics, params)")
    for k in plots:
        if k not in ("enabled", "metrics", "params"):
            raise ConfigError(f"plots.{k}", plots[k], "is not a plots key; allowed: enabled, metrics, params")
    return {
        "enabled": v.boolean("plots.enabled", plots.get("enabled", True)),
        "metrics": v.str_list("plots.metrics", plots.get("metrics", [])),
        "params": v.str_list("plots.params", plots.get("params", [])),
    }


def _output_options(raw: dict, data: dict) -> dict:
    """chunk, save_series, series_format and record_plant_params."""
    chunk = raw.get("chunk")
    if chunk is not None:
        chunk = v.integer("chunk", chunk, minimum=1)
    save_series = v.boolean("save_series", raw.get("save_series", False))
    fmt = raw.get("series_format", "csv")
    if fmt not in SERIES_FORMATS:
        raise ConfigError("series_format", fmt, f"must be one of {', '.join(SERIES_FORMATS)}")
    rec = v.boolean("record_plant_params", raw.get("record_plant_params", False))
    if rec and not plant_param_names(data):
        raise ConfigError(
            "record_plant_params", True, f"the plant {read_sections(data).plant.model!r} has no parameters"
        )
    return {"chunk": chunk, "save_series": save_series, "series_format": fmt, "record_plant_params": rec}
