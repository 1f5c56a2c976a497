"""A study's kept metrics as reductions (one compiled pass over the record) equal the full-series metrics."""

import math
import os

import numpy as np
import pytest

import where  # tests/where.py: the tests folder and the repository

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis import reduced
from dobtsmc.analysis.metrics import compute_metrics
from dobtsmc.analysis.study import load_study, run_one
from dobtsmc.analysis.study import worker
from dobtsmc.sim import engine

EXAMPLES = os.path.join(where.ROOT, "docs", "examples")
SUMS = {"u_tv_per_s", "e1_rms"}  # sums: numpy adds pairwise, the pass in row order (the last bits differ)
CASES = [
    ("numerical", ["sim.t_end=2", "noise.level=[1e-3, 1e-3]", "noise.seed=4", "metrics.window=[1, 2]"]),
    ("numerical", ["sim.t_end=2", "sim.record_every=3", "metrics.settle_band=0.2"]),  # rows every 3rd sample
    ("numerical-tracking", ["sim.t_end=2"]),  # e1 = x1 - r
    ("eha", ["sim.t_end=1"]),  # a physical plant: the states' ranges
    (os.path.join(EXAMPLES, "servo.toml"), ["sim.t_end=3", "metrics.window=[1, 3]", "metrics.settle_dwell=0.2"]),
]


def _keep(res):
    full = compute_metrics(res)
    return [k for k in full if k in reduced.REDUCIBLE or (k.endswith("_range") and k != "window_s")], full


def _same(key, a, b):
    a, b = (a, b) if isinstance(a, list) else ([a], [b])
    for x, y in zip(a, b, strict=True):
        if x is None or y is None:
            assert x is None and y is None, key
        elif key in SUMS:
            assert x == pytest.approx(y, rel=1e-12, abs=0.0), key
        elif isinstance(x, float) and math.isnan(x):
            assert math.isnan(y), key
        else:
            assert x == y, key  # a band, a peak, a range, a settle time, a count: the same number


@pytest.mark.parametrize("name,sets", CASES)
def test_the_reductions_are_the_full_series_metrics(name, sets):
    sc = load_scenario(name, sets)
    for c in ("tsmc", "esosmc", "dobtsmc"):
        res = simulate(sc, c)
        keep, full = _keep(res)
        assert {"x1_band", "u_tv_per_s", "settle_time_s"} <= set(keep)
        got = reduced.reduced_metrics(keep, res)
        assert set(got) == set(keep)  # only what is kept, and every kept metric
        for k in keep:
            _same(k, got[k], full[k])


@pytest.mark.parametrize("name,sets", CASES[:3])
def test_a_run_that_keeps_no_series_records_one_piece_and_gives_the_same_metrics(name, sets, monkeypatch):
    sc = load_scenario(name, sets)
    rows = []
    real = engine._loop
    monkeypatch.setattr(engine, "_loop", lambda plan, *a: rows.append(a[2]) or real(plan, *a))
    monkeypatch.setattr(engine, "CHUNK_SUBSTEPS", 1000)  # pieces of 1000 samples
    for c in ("tsmc", "dobtsmc"):
        res = simulate(sc, c)
        keep, _ = _keep(res)
        got = reduced.run_metrics(sc, c, keep)
        want = reduced.reduced_metrics(keep, res)
        for k in keep:
            _same(k, got[k], want[k])
        assert rows[-1] <= 1000 // sc.sections.sim.record_every + 3 < res.data.shape[0]  # the record: one piece


def test_a_window_without_samples_fails_as_the_full_series_path_does():
    res = simulate(load_scenario("numerical", ["sim.t_end=1", "metrics.window=[0.5, 1]"]), "tsmc")
    res.data[:, 0] += 5.0  # (no sample in the window [0.5, 1] any more: the record's times moved)
    with pytest.raises(ValueError) as full:
        compute_metrics(res)
    with pytest.raises(ValueError) as red:
        reduced.reduced_metrics(["x1_band"], res)
    assert str(full.value) == str(red.value)


STUDY = {
    "name": "r",
    "base": os.path.join(EXAMPLES, "servo.toml"),
    "seed": 3,
    "samples": 4,
    "controllers": ["tsmc", "esosmc", "dobtsmc"],
    "set": {"sim.t_end": 3.0, "metrics.window": [1.0, 3.0], "plant.variation": "random", "plant.variance.J": "30%"},
    "random": [
        {"key": "plant.variation_seed", "distribution": "uniform", "low": 0, "high": 1000, "integer": True},
        {"key": "controller.gain", "distribution": "uniform", "low": 0.5, "high": 80.0},
    ],
    "metrics": {"keep": ["x1_band", "x1_peak", "u_peak", "u_tv_per_s", "settle_time_s", "d1_error_band"]},
}


def test_a_study_table_is_the_full_series_paths(monkeypatch):
    study = load_study(STUDY).prepared()
    fast = [r for i in range(study.n_runs) for r in run_one(study, i)[0]]
    full = [r for i in range(study.n_runs) for r in run_one(study, i, reduce=False)[0]]
    assert len(fast) == len(full) == 3 * study.n_runs
    for a, b in zip(fast, full):
        assert a.keys() == b.keys() and a["status"] == b["status"] and a["reason"] == b["reason"]
        for k in study.metric_columns:
            _same(k.rsplit("_", 1)[0] if k.endswith(("_lo", "_hi")) else k, a.get(k), b.get(k))
    # the reduced path computes only the kept metrics: compute_metrics is never called
    monkeypatch.setattr(worker, "compute_metrics", lambda res: pytest.fail("the full-series metrics were computed"))
    assert repr([r for i in range(study.n_runs) for r in run_one(study, i)[0]]) == repr(fast)  # (NaN: its text)


def test_what_is_not_a_reduction_takes_the_full_series_path():
    sec = load_scenario("numerical").sections
    assert reduced.reducible(("x1_band", "P1_range", "sign_agreement"), sec)
    assert not reduced.reducible(("x1_band", "x1_iae"), sec)
    assert not reduced.reducible(("x1_band",), load_scenario("eha-steps").sections)  # per-step metrics come along
    assert not reduced.reducible((), sec)
    np.testing.assert_array_equal(reduced._plan(("x1_band",), ("x1", "u"))[0][:, 0], [3, 0])  # the window count


def test_failed_rows_stay_what_they_are():
    raw = {
        "name": "div",
        "base": "numerical",
        "controllers": ["tsmc", "dobtsmc"],
        "set": {"sim.t_end": 0.5},
        "grid": {"plant.x0": [[1.0, -1.0], [800.0, 0.0], [0.5, 0.0]], "controller.gain": [3.0, 1e308]},
        "metrics": {"keep": ["x1_band", "u_peak"]},
    }
    study = load_study(raw).prepared()
    fast = [r for i in range(study.n_runs) for r in run_one(study, i)[0]]
    full = [r for i in range(study.n_runs) for r in run_one(study, i, reduce=False)[0]]
    assert sum(r["status"] == "failed" for r in fast) >= 2  # a NaN (exp(800)) and a bound (gain 1e308)
    assert repr(fast) == repr(full)
