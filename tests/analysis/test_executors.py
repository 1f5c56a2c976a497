"""The study executors as a tuning uses them: one pool for many batches, the same rows as in-process.

A tuning opens one executor (``open_executor``) and runs every trial's robustness set on it; each
batch must give the rows the serial executor gives (the payload is plain data), a pool must keep its
worker processes across batches, and a batch cut short (Ctrl-C) must stop the pool at once.
"""

import where  # tests/where.py: the tests folder and the repository
import os

import pytest

import dobtsmc.analysis.study as study
from dobtsmc.analysis.study.executors import Executor, check_executor, executor, open_executor
from dobtsmc.errors import ConfigError

STUDY = {
    "base": "numerical",
    "controllers": ["tsmc", "dobtsmc"],
    "set": {"sim.t_end": 0.05},
    "grid": {"observer.dob.L": [1.0, 2.0, 3.0, 4.0]},
    "plots": {"enabled": False},
}


def _payload():
    st = study.load_study(STUDY).prepared()
    payload = {
        "study": st.to_toml(),
        "metric_columns": list(st.metric_columns),
        "plant_param_names": [],
        "series_dir": None,
        "return_series": False,
    }
    return st, payload


def _chunks(n_runs):
    return lambda n: [[i] for i in range(n_runs)]


def _rows(results):
    rows = [r for res in results for r in res["rows"]]
    return repr(sorted(rows, key=lambda r: (r["run"], r["controller"])))  # repr: NaN equals NaN


def test_a_pool_keeps_its_workers_across_batches_and_gives_the_serial_rows():
    st, payload = _payload()
    serial = _rows(study.run_serial(payload, _chunks(st.n_runs)))
    with open_executor(2) as ex:
        first = list(ex.run(payload, _chunks(st.n_runs)))
        second = list(ex.run(payload, _chunks(st.n_runs)))
    assert _rows(first) == _rows(second) == serial
    pids = {r["pid"] for r in first}, {r["pid"] for r in second}
    assert pids[0] == pids[1] and len(pids[0]) <= 2  # the same processes: engines compiled once
    assert os.getpid() not in pids[0]  # the pool's, not this process


def test_a_batch_cut_short_stops_the_pool_and_the_next_one_starts_another():
    st, payload = _payload()
    with open_executor(2) as ex:
        it = ex.run(payload, _chunks(st.n_runs))
        first = next(it)
        it.close()  # what Ctrl-C in the sweep's collector does
        assert ex._pool is None  # stopped, not left for the next batch
        again = list(ex.run(payload, _chunks(st.n_runs)))
    assert len(again) == st.n_runs and first["rows"][0]["status"] == "ok"
    assert _rows(again) == _rows(study.run_serial(payload, _chunks(st.n_runs)))


def test_an_open_executor_is_used_as_it_is_and_left_open():
    ex = open_executor(1)
    assert check_executor(ex, None) == (ex, 1)
    with pytest.raises(ConfigError, match="dask"):
        check_executor(ex, "local")
    assert list(executor(ex, {}, _chunks(3), [])) == []  # nothing to do: nothing runs
    assert isinstance(ex, Executor) and not ex.remote


def test_a_tuning_runs_every_trial_on_one_executor(tmp_path, monkeypatch):
    pytest.importorskip("optuna")
    from dobtsmc.analysis.tune import run_tune

    seen = []
    real = study.run_study

    def spy(st, out, **kw):
        seen.append(kw["workers"])
        return real(st, out, **kw)

    monkeypatch.setattr(study, "run_study", spy)
    small = os.path.join(where.TESTS, "data", "tune-small.toml")
    run_tune(small, str(tmp_path / "t"), trials=2, workers=1, report=False)
    assert len(seen) == 3 and all(isinstance(w, Executor) for w in seen)  # the base design and two trials
    assert len({id(w) for w in seen}) == 1
