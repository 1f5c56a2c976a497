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

The package, one job per module: :mod:`.model` (the study, its axes, run index ->
values), :mod:`.keys` (dotted scenario keys), :mod:`.loading` (file -> validated study),
:mod:`.checks` (checks against the base scenario, the metric probe), :mod:`.worker` (one
chunk of runs), :mod:`.executors` (where chunks run), :mod:`.storage` (Parquet parts,
folder lock, resume), :mod:`.run` (the run loop), :mod:`.summary` (median / worst).
Plots are in :mod:`dobtsmc.plotting.study`; the command line in :mod:`dobtsmc.cli`.
"""

from __future__ import annotations

from .executors import (
    POOL_STOP_S,
    Executor,
    check_executor,
    cores,
    mp_context,
    open_executor,
    run_map,
    run_pool,
    run_serial,
)
from .keys import flatten, get_dotted, label, split_key
from .loading import builtin_studies, load_study, read_study_data
from .model import (
    APPLY_MODES,
    DISTRIBUTIONS,
    ESTIMATION_OPTIONS,
    MAX_CHUNK,
    MAX_RUNS,
    RANDOM_KEYS,
    SERIES_FORMATS,
    STUDY_KEYS,
    GridAxis,
    RandomAxis,
    Study,
)
from .run import SweepProgress, SweepResult, TqdmProgress, auto_chunk, run_study
from ...outdir import LOCK_NAME
from .storage import table_schema
from .summary import summarize, summary_markdown, write_summary
from .worker import run_chunk, run_one, write_series

__all__ = [
    "APPLY_MODES",
    "DISTRIBUTIONS",
    "ESTIMATION_OPTIONS",
    "Executor",
    "LOCK_NAME",
    "MAX_CHUNK",
    "MAX_RUNS",
    "POOL_STOP_S",
    "RANDOM_KEYS",
    "SERIES_FORMATS",
    "STUDY_KEYS",
    "GridAxis",
    "RandomAxis",
    "Study",
    "SweepProgress",
    "SweepResult",
    "TqdmProgress",
    "auto_chunk",
    "builtin_studies",
    "check_executor",
    "cores",
    "flatten",
    "get_dotted",
    "label",
    "load_study",
    "mp_context",
    "open_executor",
    "read_study_data",
    "run_chunk",
    "run_map",
    "run_one",
    "run_pool",
    "run_serial",
    "run_study",
    "split_key",
    "summarize",
    "summary_markdown",
    "table_schema",
    "write_series",
    "write_summary",
]
