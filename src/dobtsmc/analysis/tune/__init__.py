"""Robust tuning of a design over a robustness set (``dobtsmc tune RECIPE --out DIR``).

Each trial is one design (Optuna proposes the parameters of the recipe's ``[[space]]``);
it is scored over the recipe's robustness set, a study run through
:func:`dobtsmc.analysis.study.run_study` -- the same runs, draws and executors as
``dobtsmc sweep`` -- and the objective is a weighted sum of statistics of the per-run
metrics, with constraints.  Choices (documented in docs/design.md):

* trials run one after another; the runs *inside* a trial go to the executor (1 worker
  in-process, a local process pool kept for the whole tuning, or Dask);
* the sampler is re-seeded per trial from ``(seed, number of complete trials)``, so a
  resumed tuning proposes what an uninterrupted one would;
* storage is SQLite in ``DIR/tune.db`` (study name :data:`STUDY_NAME`); a trial left
  RUNNING by a kill is marked FAIL and its parameters are re-enqueued, and only COMPLETE
  trials count towards ``--trials``: none is lost, none counted twice;
* a failed or diverged run, or a NaN metric (e.g. a settle time never reached), counts
  as the worst value (+inf for terms and ``le`` bounds, -inf for ``ge`` bounds);
  quantiles are empirical (``numpy.quantile(method="inverted_cdf")``);
* an infeasible trial (a violated constraint or an infinite term) gets
  ``penalty * (1 + sum of relative violations, each capped at 1e3)``.

The library never prints: pass ``progress=callable`` to get one line per trial.

The package, one job per module: :mod:`.recipe` (TOML -> a validated :class:`Recipe`),
:mod:`.space` (the ``[[space]]`` entries), :mod:`.objective` (the ``[objective]`` terms and
constraints), :mod:`.score` (what a design scores over the set), :mod:`.trials` (Optuna: the
storage ``tune.db``, the sampler, the recovery), :mod:`.run` (the tuning loop, on the sweep's
executors), :mod:`.output` (trials.parquet, best.toml, plots, report.md), :mod:`.starter`
(``dobtsmc tune --init``).
"""

from __future__ import annotations

from .objective import Term
from .recipe import Recipe, budget_warning, builtin_recipes, load_recipe, recommended_trials
from .run import TuneResult, evaluate, interrupt_message, run_tune
from .score import VIOLATION_CAP, run_values, score, selected, statistic
from .space import SpaceEntry, get_key
from .starter import init_recipe
from .trials import (
    STUDY_NAME,
    check_database,
    distributions,
    make_sampler,
    n_complete,
    opened_study,
    recover,
    stored_trials,
)

__all__ = [
    "STUDY_NAME",
    "VIOLATION_CAP",
    "Recipe",
    "SpaceEntry",
    "Term",
    "TuneResult",
    "budget_warning",
    "builtin_recipes",
    "check_database",
    "distributions",
    "evaluate",
    "get_key",
    "init_recipe",
    "interrupt_message",
    "load_recipe",
    "make_sampler",
    "n_complete",
    "opened_study",
    "recommended_trials",
    "recover",
    "run_tune",
    "run_values",
    "score",
    "selected",
    "statistic",
    "stored_trials",
]
