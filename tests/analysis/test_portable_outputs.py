"""What a command writes can be moved and read: best.toml names its plant file relative to itself, the drawn
plant's columns are never inf, and the tuner searches a per-controller key the base leaves unset.

The plant is the held-out buck converter (tests/data/buck.py): its line drop dVin has the nominal 0.
"""

import where  # tests/where.py: the tests folder and the repository
import os
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.study import load_study, run_study
from dobtsmc.analysis.study.checks import plant_deviations

DATA = where.DATA


def _buck(tmp_path, name="buck.toml"):
    for f in ("buck.toml", "buck.py"):
        shutil.copy(os.path.join(DATA, f), tmp_path / f)
    return str(tmp_path / name)


def test_a_parameter_of_nominal_0_gets_an_absolute_column_never_inf(tmp_path):
    base = _buck(tmp_path)
    study = {
        "name": "line",
        "base": base,
        "samples": 3,
        "seed": 4,
        "controllers": ["dobtsmc", "pid"],  # (the PID baseline in a sweep of the held-out converter too)
        "record_plant_params": True,
        "plots": {"enabled": False},  # (the table is what is checked; the figures took 29 s of 50)
        "set": {"sim.t_end": 0.002, "controller.run": ["dobtsmc", "pid"], "plant.u_limit": [0.0, 1.0]},
        "random": [
            {"key": "plant.params.dVin", "distribution": "uniform", "low": -4.8, "high": 0.0},
            {"key": "plant.params.C", "distribution": "uniform", "low": 90e-6, "high": 110e-6},
        ],
    }
    res = run_study(load_study(study), str(tmp_path / "out"), workers=1, progress=False, report=False)
    tab = pq.read_table(os.path.join(res.out, "results.parquet"))
    assert sorted(tab["controller"].to_pylist()) == ["dobtsmc"] * 3 + ["pid"] * 3
    assert set(tab["status"].to_pylist()) == {"ok"}
    assert "plant_abs.dVin" in tab.column_names and "plant_dev.dVin" not in tab.column_names
    line = tab["plant_abs.dVin"].to_numpy()
    assert np.all((line >= -4.8) & (line <= 0.0)) and np.unique(line).size == 3  # true - nominal(0), in V
    dev = tab["plant_dev.C"].to_numpy()
    assert np.all(np.abs(dev) <= 0.1 + 1e-12) and np.all(np.isfinite(dev))
    for name in ("L", "R", "Vin"):
        assert np.array_equal(tab[f"plant_dev.{name}"].to_numpy(), np.zeros(6))


def test_a_relative_deviation_of_a_nominal_0_in_one_run_is_null_not_inf():
    cols = ("plant_dev.a", "plant_abs.b")
    assert plant_deviations(cols, [1.0, 2.0], [0.0, 0.0]) == {"plant_dev.a": None, "plant_abs.b": 2.0}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    pytest.importorskip("optuna")
    from dobtsmc.analysis.tune import run_tune

    folder = tmp_path_factory.mktemp("tuned")
    base = _buck(folder)
    recipe = folder / "tune.toml"
    recipe.write_text(
        f"""name = "buck-gain"
base = "{os.path.basename(base)}"
controller = "dobtsmc"
trials = 2
seed = 1
startup_trials = 2

[set]
"sim.t_end" = 0.004
"controller.run" = ["dobtsmc"]

[[space]]
key = "controller.dobtsmc.gain"   # a per-controller key the base leaves unset: starts from controller.gain
low = 5e10
high = 2e11
log = true

[robustness]
seed = 1
samples = 2

[[robustness.random]]
key = "plant.params.C"
distribution = "uniform"
low = 9e-5
high = 1.1e-4

[objective]
terms = [{{metric = "e1_rms", stat = "median"}}]
"""
    )
    res = run_tune(str(recipe), str(folder / "out"), trials=2, workers=1, report=False)  # (no report.html)
    return folder, res


def test_the_tuner_searches_a_per_controller_key_the_base_leaves_unset(tuned):
    from dobtsmc.analysis.tune import load_recipe
    from dobtsmc.analysis.tune.space import get_key

    folder, res = tuned
    rec = load_recipe(str(folder / "tune.toml"))
    assert "gain" not in (rec.scenario["controller"].get("dobtsmc") or {})
    assert get_key(rec.scenario, "controller.dobtsmc.gain") == rec.scenario["controller"]["gain"] == 1e11
    assert res.n_complete == 2


def test_best_toml_moved_with_its_plant_file_still_runs(tuned, tmp_path):
    folder, res = tuned
    text = open(os.path.join(res.out, "best.toml")).read()
    assert str(folder) not in text and 'file = "../buck.py"' in text  # relative to best.toml's folder
    moved = tmp_path / "elsewhere" / "design"
    moved.mkdir(parents=True)
    shutil.copy(os.path.join(res.out, "best.toml"), moved / "best.toml")
    shutil.copy(folder / "buck.py", tmp_path / "elsewhere" / "buck.py")  # the plant file beside, as it was
    shutil.rmtree(folder / "out")
    os.remove(folder / "buck.py")  # the original is gone: only the moved copy can be read
    sc = load_scenario(str(moved / "best.toml"))
    assert sc.data["plant"]["file"] == str(tmp_path / "elsewhere" / "buck.py")
    res = simulate(sc, "dobtsmc")
    assert np.all(np.isfinite(res["x1"]))
