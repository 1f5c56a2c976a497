"""The eha-sensors recipe: the position-only EHA tuned as deployed, its searchable
estimator keys, the committed tuned design and the numbers of docs/design.md ("eha-sensors")."""

import where  # tests/where.py: the tests folder and the repository
import os
import sys

import pytest

pytest.importorskip("optuna")

from dobtsmc import load_scenario  # noqa: E402
from dobtsmc.analysis.tune import run_tune  # noqa: E402
from dobtsmc.analysis.tune import load_recipe  # noqa: E402
from dobtsmc.cli import main  # noqa: E402
from dobtsmc.errors import ConfigError  # noqa: E402

HERE = where.TESTS
EXAMPLES = os.path.join(HERE, "..", "docs", "examples")
TUNED = os.path.join(EXAMPLES, "eha-sensors-tuned.toml")
RECIPE = os.path.join(HERE, "..", "src", "dobtsmc", "tunes", "eha-sensors.toml")


def test_recipe_tunes_the_position_only_design_as_deployed():
    rec = load_recipe("eha-sensors")
    d = rec.scenario
    assert d["sensors"]["measured"] == ["x"] and d["sim"]["observer"] == "discrete"
    assert rec.controller == "dobtsmc" and d["controller"]["run"] == ["dobtsmc"]
    spec = load_scenario(d).spec("dobtsmc")
    # position only: the estimator measures x1 and keeps the matched d_3 as its one disturbance state
    assert spec.kf_meas == (0,) and spec.kf_chan == (2,)
    assert (spec.sign, spec.sign_lag, spec.gain, spec.u_limit) == ("remark3", 10, 15000.0, 10.0)
    labels = [e.label for e in rec.space]
    for want in ("observer.kalman.bandwidth", "controller.dobtsmc.c[0]", "controller.dobtsmc.c[1]"):
        assert want in labels
    assert rec.study.n_runs == 30
    bounds = {t.metric: t.bound for t in rec.constraints}
    assert bounds == {"x1_band_abs": ("le", 3e-4), "x2_band_abs": ("le", 2.7e-3), "u_band_abs": ("le", 0.3)}
    assert rec.start[0]["observer.kalman.bandwidth"] == 18.0  # the untuned default first


def _small_recipe(tmp_path) -> str:
    # the built-in recipe with 1 + 1 runs of 2 s (window: the last half)
    text = open(RECIPE).read()
    text = text.replace("samples = 15\n", "samples = 1\n")
    text = text.replace('"sim.observer" = "discrete"', '"sim.observer" = "discrete"\n"sim.t_end" = 2.0')
    assert text.count('"sim.t_end" = 2.0') == 1 and "samples = 1\n" in text
    p = tmp_path / "eha-sensors-small.toml"
    p.write_text(text)
    return str(p)


def test_one_trial_on_the_recipe_runs(tmp_path):
    # 2 runs of 2 s and the tuner's outputs: 12 s measured (38 s under a load of 4 on 2 cores)
    res = run_tune(_small_recipe(tmp_path), str(tmp_path / "o"), trials=1, workers=1)
    assert res.n_complete == 1
    best = load_scenario(os.path.join(res.out, "best.toml"))
    assert best.spec("dobtsmc").kf_meas == (0,) and best.data["sim"]["observer"] == "discrete"


def _recipe(space, sets=()):
    base = {"controller.run": ["dobtsmc"], "sensors.measured": ["x"], "sim.t_end": 0.1, **dict(sets)}
    return {
        "base": "eha",
        "set": base,
        "space": [space],
        "robustness": {},
        "objective": {"terms": [{"metric": "x1_band_abs", "stat": "max"}]},
    }


def test_kalman_q_is_searchable_by_index():
    q = {"key": "observer.kalman.q", "index": 2, "low": 1e5, "high": 1e7, "log": True}
    rec = load_recipe(_recipe(q, {"observer.kalman.q": [0.0, 0.0, 1e6]}))
    assert rec.sets({"observer.kalman.q[2]": 3e6}) == [("observer.kalman.q", [0.0, 0.0, 3e6])]
    # the default [] has no element to index: one line that says to set the list
    with pytest.raises(ConfigError) as exc:
        load_recipe(_recipe(q))
    assert exc.value.key == "space[0] (observer.kalman.q).index" and "[set]" in str(exc.value)


@pytest.mark.parametrize(
    "space, sets",
    [
        # position only, d_2 is folded (not an estimator state): its q changes nothing
        ({"key": "observer.kalman.q", "index": 1, "low": 1e5, "high": 1e7}, {"observer.kalman.q": [0.0, 0.0, 1e6]}),
        # another controller's key
        ({"key": "controller.esosmc.gain", "low": 1e3, "high": 1e4}, {}),
        # with q given, the bandwidth no longer sets it
        ({"key": "observer.kalman.bandwidth", "low": 10.0, "high": 20.0}, {"observer.kalman.q": [0.0, 0.0, 1e6]}),
    ],
)
def test_a_dimension_that_changes_nothing_is_refused(space, sets, tmp_path, capsys):
    with pytest.raises(ConfigError) as exc:
        load_recipe(_recipe(space, sets))
    assert "changes nothing that dobtsmc runs" in str(exc.value)
    import tomli_w

    p = tmp_path / "dead.toml"
    p.write_text(tomli_w.dumps(_recipe(space, sets)))
    assert main(["tune", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "changes nothing" in err and err.count("\n") == 1


def test_committed_tuned_design_is_the_recipes():
    # docs/examples/eha-sensors-tuned.toml is eha-sensors' best.toml: position only, discrete, the tuned
    # values of its header
    sc = load_scenario(TUNED)
    spec = sc.spec("dobtsmc")
    assert spec.kf_meas == (0,) and sc.data["sim"]["observer"] == "discrete"
    with open(TUNED) as fh:
        head = dict(line[1:].strip().split(" = ") for line in fh if line.startswith("#   ") and " = " in line)
    assert float(head["observer.kalman.bandwidth"]) == sc.data["observer"]["kalman"]["bandwidth"]
    c = sc.data["controller"]["dobtsmc"]["c"]
    assert [float(head[f"controller.dobtsmc.c[{i}]"]) for i in range(3)] == c == list(spec.c)


# the spread of this block's numbers when only the last bits of the runs change (docs/engine.md, "Reproducibility"):
# 0.197 over OpenBLAS's 8 kernels before the design was CPU-independent (the worst seed's x2 of "default, L = 1000":
# 2.32 against 2.90 mm/s), 0.131 with glibc's libm without FMA, 0 with numpy 1.26.4 / scipy 1.11.1 / numba 0.68.0;
# the margin makes it 0.25
REL = 0.25


@pytest.mark.slow
def test_documented_numbers_are_what_the_script_prints(documented_scripts):
    """docs/design.md's eha-sensors block is what docs/examples/eha_sensors_table.py prints (210 runs of 30 s):
    the same numbers under the lock (tests/documented.py), within the measured spread elsewhere.  The script is run
    as docs/engine.md writes it, once for this test and the page's run (tests/test_docs.py; documented_scripts)."""
    sys.path.insert(0, EXAMPLES)
    sys.path.insert(0, HERE)
    try:
        import documented
        import eha_sensors_table as est
    finally:
        sys.path.remove(EXAMPLES)
        sys.path.remove(HERE)
    code, stdout, stderr, _ = documented_scripts.run("python docs/examples/eha_sensors_table.py")
    assert code == 0, stderr[-3000:]
    diff = documented.differences(stdout, est.documented(), rel=REL)
    assert diff == [], "\n".join(diff)
