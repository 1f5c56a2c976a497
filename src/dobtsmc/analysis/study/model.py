"""The study model: its axes, the validated :class:`Study`, and run index -> parameter values."""

from __future__ import annotations

import copy
import dataclasses
import functools
from dataclasses import dataclass, field

import numpy as np
import tomli_w

from ...errors import ConfigError
from ...scenario import load_scenario, read_sections
from ..metrics import BLOCK_FIELDS, step_columns
from .keys import get_dotted, label

__all__ = [
    "STUDY_KEYS",
    "RANDOM_KEYS",
    "DISTRIBUTIONS",
    "APPLY_MODES",
    "ESTIMATION_OPTIONS",
    "SERIES_FORMATS",
    "SERIES_SUFFIX",
    "MAX_CHUNK",
    "MAX_RUNS",
    "GridAxis",
    "RandomAxis",
    "Study",
    "metric_columns",
]

STUDY_KEYS = (
    "name",
    "description",
    "base",
    "scenario",
    "set",
    "seed",
    "samples",
    "common_draws",
    "controllers",
    "grid",
    "random",
    "metrics",
    "summary",
    "plots",
    "chunk",
    "save_series",
    "series_format",
    "record_plant_params",
)
RANDOM_KEYS = ("key", "index", "distribution", "low", "high", "mean", "std", "integer", "apply")
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std")}
APPLY_MODES = ("set", "add", "scale")
ESTIMATION_OPTIONS = ("t0", "horizon", "conv_band", "band_frac", "smooth_s", "late")
SERIES_FORMATS = ("csv", "netcdf", "parquet")
SERIES_SUFFIX = {"csv": "csv", "netcdf": "nc", "parquet": "parquet"}
MAX_CHUNK = 32
MAX_RUNS = 10**9


@dataclass(frozen=True)
class GridAxis:
    """One grid axis: a scenario key (optionally one element of a list value) and its values."""

    key: str
    index: object
    values: tuple

    @property
    def label(self) -> str:
        return label(self.key, self.index)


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
    def label(self) -> str:
        return label(self.key, self.index)

    def draw(self, rng: np.random.Generator, base_value: object) -> "int | float":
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

    def central(self, base_value: object) -> "int | float":
        """A representative value (middle of the range / the mean) for up-front validation."""
        x = 0.5 * (self.a + self.b) if self.distribution == "uniform" else self.a
        return self._apply(int(round(x)) if self.integer else float(x), base_value)

    def _apply(self, x, base_value):
        if self.apply == "add":
            return base_value + x
        if self.apply == "scale":
            return base_value * x
        return x

    def to_dict(self) -> dict:
        p0, p1 = DISTRIBUTIONS[self.distribution]
        d = {"key": self.key}
        if self.index is not None:
            d["index"] = self.index
        d.update(
            {"distribution": self.distribution, p0: self.a, p1: self.b, "integer": self.integer, "apply": self.apply}
        )
        return d


@dataclass(frozen=True)
class Study:
    """A validated study.  Build with :func:`~dobtsmc.analysis.study.load_study`.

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
    def shape(self) -> tuple:
        return tuple(len(a.values) for a in self.grid)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64)) if self.grid else 1

    @property
    def n_runs(self) -> int:
        return self.n_points * self.samples

    @functools.cached_property
    def n_steps(self) -> int:
        """The most steps a run's ``reference.steps`` has (the base's, or a grid's values; 0: no steps
        reference): the per-step metric ``steps`` gets columns for that many (the rest of a shorter run null)."""
        counts = [len(read_sections(self.scenario).reference.steps)]
        counts += [len(v) for a in self.grid if a.key == "reference.steps" and a.index is None for v in a.values]
        return max(counts)

    @functools.cached_property
    def base_scenario(self) -> object:
        """The resolved base scenario (:class:`~dobtsmc.scenario.Scenario`), resolved and checked once: a run
        applies its values to it (:meth:`~dobtsmc.scenario.Scenario.with_values`)."""
        return load_scenario(self.scenario)

    @functools.cached_property
    def n_segments(self) -> int:
        """The most points a run's ``reference.profile`` has (as :attr:`n_steps`): ``segments``' column count."""
        counts = [len(read_sections(self.scenario).reference.profile)]
        counts += [len(v) for a in self.grid if a.key == "reference.profile" and a.index is None for v in a.values]
        return max(counts)

    @property
    def block_counts(self) -> dict:
        """``{block: count}`` of the per-block metrics (:data:`~dobtsmc.analysis.metrics.BLOCK_FIELDS`)."""
        return {"steps": self.n_steps, "segments": self.n_segments}

    @property
    def param_labels(self) -> tuple:
        """Column names of the varied parameters, grid axes first."""
        return tuple(a.label for a in self.grid) + tuple(a.label for a in self.random)

    def run_values(self, index: int) -> tuple:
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
        v = get_dotted(self.scenario, key, key)
        return v if index is None else v[index]

    def _sets(self, values):
        axes = {a.label: a for a in self.grid + self.random}
        sets = {}
        for name, v in values.items():
            ax = axes[name]
            if ax.index is None:
                sets[ax.key] = v
            else:
                lst = sets.setdefault(ax.key, copy.deepcopy(get_dotted(self.scenario, ax.key, ax.key)))
                lst[ax.index] = v
        return list(sets.items())

    # -- serialisation -----------------------------------------------------------
    def to_dict(self) -> dict:
        """The resolved study (round-trips through :func:`~dobtsmc.analysis.study.load_study`)."""
        d = {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "samples": self.samples,
            "common_draws": self.common_draws,
            "controllers": list(self.controllers),
            "save_series": self.save_series,
            "series_format": self.series_format,
            "record_plant_params": self.record_plant_params,
        }
        if self.chunk is not None:
            d["chunk"] = self.chunk
        d["grid"] = {a.label: list(a.values) for a in self.grid}
        d["random"] = [a.to_dict() for a in self.random]
        d["metrics"] = {"keep": list(self.keep), "estimation": dict(self.estimation)}
        d["summary"] = {"by": list(self.summary_by)}
        d["plots"] = copy.deepcopy(self.plots)
        d["scenario"] = copy.deepcopy(self.scenario)
        return d

    def to_toml(self) -> str:
        """The resolved study as TOML, including the full resolved base scenario (written once per study)."""
        return self._toml

    @functools.cached_property
    def _toml(self) -> str:
        d = self.to_dict()
        if not d["random"]:
            del d["random"]  # TOML has no empty array of tables
        return tomli_w.dumps(d)

    def with_design(self, sets) -> "Study":
        """This study over its base scenario with the dotted-key values ``sets`` (``[(key, value), ...]``: a tuning
        trial's design) applied by :meth:`~dobtsmc.scenario.Scenario.with_values` (checked; a
        :class:`~dobtsmc.errors.ConfigError` names a value the scenario refuses): the same study as one loaded
        with ``scenario = load_scenario(self.scenario, sets).data``, its base scenario already resolved."""
        sc = self.base_scenario.with_values(dict(sets))
        study = dataclasses.replace(self, scenario=sc.data)
        study.__dict__["base_scenario"] = sc  # (the cached property's value: resolved here once)
        return study

    def prepared(self) -> "Study":
        """Probe the base scenario (short runs of every controller) to fix the metric columns.

        Also compiles/loads the engine once in this process, so worker processes find it in
        the on-disk cache instead of all compiling at once.  Returns a new :class:`Study`.
        """
        from .checks import check_plot_names, plant_param_columns, probe_metrics
        from ..metrics import ESTIMATION_KEYS

        if self.metric_columns:
            return self
        names, widths = probe_metrics(self)
        for block, count in self.block_counts.items():  # the probe's short run may end before the first step
            if count:  # (the count is the study's)
                names += [] if block in names else [block]
                widths[block] = count
        keep = self.keep or tuple(n for n in names if n != "window_s" and n not in ESTIMATION_KEYS)
        known = tuple(names) + ESTIMATION_KEYS
        for k in keep:
            if k not in known:
                raise ConfigError("metrics.keep", k, f"must be one of {', '.join(known)}")
        pnames = ()
        if self.record_plant_params:
            pnames = plant_param_columns(self.scenario)
        study = dataclasses.replace(
            self, keep=tuple(keep), metric_columns=metric_columns(keep, widths), plant_param_names=pnames
        )
        check_plot_names(study)
        return study


def metric_columns(keep, widths: dict) -> tuple:
    """Table columns of the kept metrics: a list-valued metric of width 2 gives ``_lo``/``_hi``."""
    cols = []
    for k in keep:
        if k in BLOCK_FIELDS:  # per step / segment of a steps / profile reference: <block>_<i>_<field>
            cols += step_columns(widths.get(k, 0), k)
            continue
        w = widths.get(k, 2 if k.endswith(("_band", "_range")) or k == "window_s" else 1)
        cols += [k] if w == 1 else ([f"{k}_lo", f"{k}_hi"] if w == 2 else [f"{k}_{i}" for i in range(w)])
    return tuple(cols)
