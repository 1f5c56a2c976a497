"""Summaries that count: no median, quantile or worst over fewer than half of the runs; thresholds from the
scenario or the recipe; a best value at a search bound flagged; base and best in the same form."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pyarrow as pa
import pytest

from dobtsmc.analysis.study.summary import not_counted, summarize, summary_markdown
from dobtsmc.analysis.tune.output import _parameter_rows, _summary_stats, band_threshold, near_bound
from dobtsmc.analysis.tune.recipe import SpaceEntry, Term


def test_not_counted_says_how_many_are_missing():
    assert not_counted(100, 50, 50, 0) == ""  # half counts
    assert not_counted(100, 7, 93, 0) == "n/a: 93 of 100 NaN"
    assert not_counted(100, 7, 33, 60) == "n/a: 60 of 100 failed, 33 NaN"
    assert not_counted(4, 0, 0, 4) == "n/a: 4 of 4 failed"


def _study(n_nan):
    """A result table of 100 runs of one controller, ``n_nan`` of them with a NaN settle time."""
    from dobtsmc import load_scenario

    n = 100
    settle = [math.nan] * n_nan + [1.0 + 0.01 * i for i in range(n - n_nan)]
    table = pa.table(
        {
            "run": list(range(n)),
            "controller": ["dobtsmc"] * n,
            "status": ["ok"] * n,
            "settle_time_s": settle,
            "x1_band_lo": [-0.001] * n,
        }
    )
    study = SimpleNamespace(
        name="s",
        n_runs=n,
        description="",
        controllers=("dobtsmc",),
        summary_by=(),
        metric_columns=("settle_time_s", "x1_band_lo"),
        scenario=load_scenario("eha").data,
    )
    return table, study


def test_no_median_of_7_finite_values_out_of_100():
    table, study = _study(93)
    rows = {r["metric"]: r for r in summarize(table, study)}
    settle = rows["settle_time_s"]
    assert settle["median"] is None and settle["worst"] is None and settle["na"] == "n/a: 93 of 100 NaN"
    assert rows["x1_band_lo"]["median"] == -0.001 and rows["x1_band_lo"]["unit"] == "m" and not rows["x1_band_lo"]["na"]
    assert settle["unit"] == "s"
    text = summary_markdown(summarize(table, study), study)
    assert "| settle_time_s | s | n/a: 93 of 100 NaN |" in text
    table, study = _study(50)  # half of the runs: counted
    settle = {r["metric"]: r for r in summarize(table, study)}["settle_time_s"]
    assert settle["median"] == pytest.approx(1.245) and settle["na"] == ""


def _entry(low, high, log=True, kind="value", key="controller.T", index=None):
    return SpaceEntry(key, index, kind, low, high, log, False)


def test_a_best_value_at_a_search_bound_is_flagged():
    assert near_bound(_entry(0.01, 10.0), 0.01004) == "at the lower bound 0.01"  # T = 0.01004 in [0.01, 10]
    assert near_bound(_entry(0.01, 10.0), 9.9) == "at the upper bound 10"
    assert near_bound(_entry(0.01, 10.0), 0.3) is None
    assert near_bound(_entry(0.0, 1.0, log=False), 0.019) == "at the lower bound 0"
    assert near_bound(_entry(0.0, 1.0, log=False), 0.03) is None


def test_base_and_best_are_shown_in_the_same_form():
    from dobtsmc import load_scenario
    from dobtsmc.analysis.check import pole_c

    data = load_scenario("numerical").data
    space = (
        _entry(0.5, 50.0, key="controller.c", kind="pole"),
        _entry(0.3, 3.0, key="observer.dob.lambda", kind="scale"),
        _entry(0.5, 30.0, key="controller.gain"),
    )
    recipe = SimpleNamespace(scenario=data, space=space)
    best = SimpleNamespace(params={e.label: x for e, x in zip(space, (2.0, 1.5, 0.51))})
    rows = {r[0]: r for r in _parameter_rows(recipe, best)}
    pole = rows["controller.c:pole"]
    assert pole[1] == "[" + ", ".join(f"{c:.4g}" for c in data["controller"]["c"]) + "]"  # the base's c list
    assert pole[2] == "[" + ", ".join(f"{c:.4g}" for c in pole_c(2.0, 2)) + "]"  # the best's c list, same form
    assert pole[3].startswith("2 in [0.5, 50]") and "bound" not in pole[3]
    lam = rows["observer.dob.lambda:scale"]
    assert lam[1].startswith("[") and lam[2].startswith("[")
    assert "at the lower bound 0.5" in rows["controller.gain"][3]  # 0.51 in [0.5, 30], log


def test_the_too_wide_count_takes_its_threshold_from_the_recipe_or_the_scenario():
    from dobtsmc import load_scenario

    data = load_scenario("eha").data
    cons = (Term("x1_band_abs", "max", 0.5, 1.0, ("le", 2e-3)),)
    recipe = SimpleNamespace(scenario=data, constraints=cons)
    assert band_threshold(recipe, "x1_band_abs") == (2e-3, "the constraint max(x1_band_abs) <= 0.002")
    recipe = SimpleNamespace(scenario=data, constraints=())
    b, source = band_threshold(recipe, "x1_band_abs")
    assert b == data["metrics"]["settle_band"] == 0.0005 and "metrics.settle_band" in source
    values = {"x1_band_abs": [1e-4, 6e-4, None, 2e-4], "_params": {}}
    stats = _summary_stats(values, (), (b, source))
    assert stats["runs with x1_band_abs > 0.0005 (metrics.settle_band = 0.0005) or failed"] == 2
    values = {"x1_band_abs": [None, None, None, 2e-4], "_params": {}}
    assert _summary_stats(values, (), (b, source))["median(x1_band_abs)"] == "n/a: 3 of 4 failed"
