"""dobtsmc tune: determinism, resume after SIGKILL, Dask = local, bad recipes, outputs.

Every tuning here is tiny (numerical example, 2 s at 1 ms, 3 runs per trial, <= 8 trials).
"""

import where  # tests/where.py: the tests folder and the repository
import math
import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

optuna = pytest.importorskip("optuna")

from dobtsmc import load_scenario, simulate  # noqa: E402
from dobtsmc.analysis.tune import opened_study, run_tune, stored_trials, run_values, score, statistic  # noqa: E402
from dobtsmc.analysis.tune.output import TIMING_COLUMNS  # noqa: E402
from dobtsmc.analysis.tune import SpaceEntry, Term, init_recipe, load_recipe  # noqa: E402
from dobtsmc.cli import main  # noqa: E402

HERE = where.TESTS
SMALL = os.path.join(HERE, "data", "tune-small.toml")


def _table(out):
    t = pq.read_table(os.path.join(out, "trials.parquet"))
    return t.drop([c for c in TIMING_COLUMNS if c in t.column_names]).to_pylist()


def _complete(rows):
    keys = ("value", "observer.dob.L", "controller.gain")
    return [tuple(r[k] for k in keys) for r in rows if r["state"] == "COMPLETE"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("tune") / "ref")
    res = run_tune(SMALL, out, trials=6, workers=1)
    return out, res


def test_same_seed_same_trials_and_best(reference, tmp_path):
    out, res = reference
    assert res.n_complete == 6
    again = run_tune(SMALL, str(tmp_path / "again"), trials=6, workers=1)
    assert _table(out) == _table(again.out)
    assert open(os.path.join(out, "best.toml")).read() == open(os.path.join(again.out, "best.toml")).read()
    other = run_tune(SMALL, str(tmp_path / "other"), trials=6, workers=1, seed=4)
    assert _complete(_table(other.out)) != _complete(_table(out))


def test_outputs(reference):
    out, res = reference
    for f in ("tune.db", "recipe.toml", "trials.parquet", "best.toml", "history.png", "importance.png", "report.md"):
        assert os.path.isfile(os.path.join(out, f)), f
    rows = _table(out)
    best = min((r for r in rows if r["state"] == "COMPLETE"), key=lambda r: r["value"])
    sc = load_scenario(os.path.join(out, "best.toml"))  # runs as is
    assert sc.data["observer"]["dob"]["L"] == best["observer.dob.L"]
    assert sc.data["controller"]["gain"] == best["controller.gain"]
    simulate(sc, "dobtsmc")
    text = open(os.path.join(out, "report.md")).read()
    assert "best" in text and "trials per minute" in text


def test_dask_local_same_table_as_local(reference, tmp_path):
    pytest.importorskip("distributed")
    out, _ = reference
    res = run_tune(SMALL, str(tmp_path / "dask"), trials=6, dask="local", workers=2)
    assert _table(res.out) == _table(out)


def test_pool_same_table_as_local(reference, tmp_path):
    out, _ = reference
    res = run_tune(SMALL, str(tmp_path / "pool"), trials=6, workers=2)
    assert _table(res.out) == _table(out)


def test_resume_after_sigkill(reference, tmp_path):
    ref_out, _ = reference
    out = str(tmp_path / "killed")
    env = dict(os.environ)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dobtsmc.cli",
            "tune",
            SMALL,
            "--out",
            out,
            "--trials",
            "20",
            "--workers",
            "1",
            "--no-progress",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    trials_dir = os.path.join(out, "trials")
    t0 = time.time()
    while time.time() - t0 < 120:  # kill once a few trials have started
        if os.path.isdir(trials_dir) and len(os.listdir(trials_dir)) >= 3:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = stored_trials(out)
    done_before = {t.number: t.params for t in before if t.state.name == "COMPLETE"}
    assert 2 <= len(done_before) < 20  # 20 trials: the kill always lands before the end
    res = run_tune(SMALL, out, trials=20, workers=1, resume=True)
    trials = stored_trials(out)
    complete = [t for t in trials if t.state.name == "COMPLETE"]
    assert len(complete) == 20 and res.n_complete == 20
    for n, p in done_before.items():  # nothing completed before the kill is lost or re-run
        assert next(t for t in trials if t.number == n).params == p
    params = [tuple(sorted(t.params.items())) for t in complete]
    assert len(set(params)) == 20  # nothing ran twice
    # a resumed tuning proposes what an uninterrupted one does (the sampler is seeded per trial)
    assert _complete(_table(out))[:6] == _complete(_table(ref_out))


def test_running_trial_is_recovered(reference, tmp_path):
    ref_out, _ = reference
    out = str(tmp_path / "running")
    run_tune(SMALL, out, trials=2, workers=1)
    ref = [r for r in _table(ref_out) if r["state"] == "COMPLETE"]
    rec = load_recipe(SMALL)
    from dobtsmc.analysis.tune import distributions

    with opened_study(out) as st:
        st.enqueue_trial({"observer.dob.L": ref[2]["observer.dob.L"], "controller.gain": ref[2]["controller.gain"]})
        st.ask(distributions(rec))  # left RUNNING, as by a kill in the middle of a trial
    res = run_tune(SMALL, out, trials=4, workers=1, resume=True)
    states = [t.state.name for t in stored_trials(out)]
    assert states.count("FAIL") == 1 and states.count("COMPLETE") == 4 and res.n_complete == 4
    assert _complete(_table(out)) == _complete(ref)[:4]  # recovered params re-ran as the 3rd; then as uninterrupted


def test_bad_recipes_exit_2_naming_the_entry(tmp_path, capsys):
    base = open(SMALL).read()
    cases = {
        "space[0].step": base.replace('key = "observer.dob.L"', 'key = "observer.dob.L"\nstep = 2'),
        "space[1] (controller.gain).high": base.replace("low = 1.0\nhigh = 10.0", "low = 10.0\nhigh = 10.0"),
        "objective.terms[0].metric": base.replace(
            'metric = "x1_band_abs", stat = "quantile"', 'metric = "x1_bandwidth", stat = "quantile"'
        ),
        "space[0] (observer.dob.Lx).key": base.replace('key = "observer.dob.L"', 'key = "observer.dob.Lx"'),
        "iterations": "iterations = 3\n" + base,
    }
    for entry, text in cases.items():
        p = tmp_path / "bad.toml"
        p.write_text(text)
        assert main(["tune", str(p), "--out", str(tmp_path / "o")]) == 2, entry
        err = capsys.readouterr().err
        assert entry in err and err.count("\n") == 1, (entry, err)
        assert not os.path.exists(tmp_path / "o")


def test_refuses_existing_folder_and_other_recipe(reference, tmp_path, capsys):
    out, _ = reference
    assert main(["tune", SMALL, "--out", out, "--trials", "6"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["tune", SMALL, "--out", out, "--trials", "6", "--resume", "--seed", "9"]) == 2
    assert "another recipe" in capsys.readouterr().err


def test_init_writes_a_loadable_recipe(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the recipe is saved in the current folder (base is relative to it)
    assert main(["tune", "--init", os.path.join(HERE, "data", "myplant.toml")]) == 0
    text = capsys.readouterr().out
    p = tmp_path / "mine.toml"
    p.write_text(text)
    rec = load_recipe(str(p))
    assert {e.label for e in rec.space} >= {"controller.gain", "controller.c:pole", "observer.dob.L"}
    assert init_recipe("numerical").startswith("#")


@pytest.mark.parametrize("name", ["numerical", "eha", "eha-position", "eha-steps"])
def test_init_recipe_of_a_builtin_scenario_loads(name):
    """Every searched key changes what the controller runs: where the scenario sets a key per controller (the
    EHA's [controller.dobtsmc] gain), the recipe searches that key, not the shared one it would not change."""
    import tomllib

    text = init_recipe(name)
    recipe = load_recipe(tomllib.loads(text))  # refuses a dead dimension (_check_effect)
    want = "controller.gain" if name == "numerical" else "controller.dobtsmc.gain"
    assert recipe.space[0].key == want


def test_statistics_and_space():
    q = Term("m", "quantile", 0.95, 1.0)
    assert statistic(q, [1.0, 2.0, 3.0, 4.0]) == 4.0  # empirical: smallest x with F(x) >= 0.95
    assert statistic(Term("m", "quantile", 0.5, 1.0), [1.0, 2.0, 3.0, 4.0]) == 2.0
    assert statistic(Term("m", "max", 0.5, 1.0), [1.0, None]) == math.inf  # a failed run is the worst
    assert statistic(Term("m", "median", 0.5, 1.0), [1.0, float("nan"), 2.0]) == 2.0
    data = load_scenario("numerical").data
    pole = SpaceEntry("controller.c", None, "pole", 1.0, 5.0, False, False)
    assert pole.sets(2.0, data) == [("controller.c", [4.0, 4.0])]  # (p + 2)^2 = p^2 + 4 p + 4
    scale = SpaceEntry("observer.dob.lambda", None, "scale", 0.5, 2.0, True, False)
    assert scale.sets(2.0, data) == [("observer.dob.lambda", [12.0, 22.0, 12.0])]
    alpha = SpaceEntry("controller.alpha", None, "alpha", 0.3, 0.9, False, False)
    ((key, a),) = alpha.sets(3 / 5, data)  # eq. (8): alpha1 = alpha/(2 - alpha)
    assert key == "controller.alpha" and a == pytest.approx([3 / 7, 3 / 5])
    a3 = alpha.sets(1 / 3, load_scenario("eha").data)[0][1]
    assert a3 == pytest.approx([1 / 7, 1 / 5, 1 / 3])  # eq. (37), n = 3: the EHA's exponents


def test_index_entries_of_one_list_all_apply():
    # c[0] and c[1] searched separately: both sampled values reach the design (one override of the key)
    rec = load_recipe(
        {
            "base": "numerical",
            "space": [
                {"key": "controller.c", "index": 0, "low": 1.0, "high": 20.0},
                {"key": "controller.c", "index": 1, "low": 1.0, "high": 20.0},
                {"key": "controller.alpha", "kind": "alpha", "low": 0.2, "high": 0.9},
            ],
            "robustness": {},
            "objective": {"terms": [{"metric": "x1_band_abs", "stat": "max"}]},
        }
    )
    sets = rec.sets({"controller.c[0]": 7.0, "controller.c[1]": 9.0, "controller.alpha:alpha": 0.5})
    assert sets == [("controller.c", [7.0, 9.0]), ("controller.alpha", pytest.approx([1 / 3, 0.5]))]
    assert load_scenario(rec.scenario, sets).data["controller"]["c"] == [7.0, 9.0]


def test_alpha_kind_refuses_a_range_outside_0_1(tmp_path, capsys):
    with open(SMALL) as fh:
        text = fh.read()
    text = text.replace(
        'key = "controller.gain"\nlow = 1.0\nhigh = 10.0',
        'key = "controller.alpha"\nkind = "alpha"\nlow = 0.5\nhigh = 1.0',
    )
    p = tmp_path / "alpha.toml"
    p.write_text(text)
    assert main(["tune", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "space[1] (controller.alpha).high" in err and "(0, 1)" in err


def test_eha_robust_tunes_the_deployable_dobtsmc():
    # the recipe sets the deployable design itself (Remark 3 over 10 samples, gain 15000, |u| <= 10 V),
    # whatever eha.toml holds, and searches DOBTSMC's own keys
    rec = load_recipe("eha-robust")
    spec = load_scenario(rec.scenario).spec("dobtsmc")  # what the engine runs
    d = rec.scenario
    assert d["controller"]["dobtsmc"]["sign"] == "remark3" and d["controller"]["dobtsmc"]["sign_lag"] == 10
    assert d["controller"]["dobtsmc"]["gain"] == 15000.0 and d["plant"]["u_limit"] == 10.0
    assert all(e.key.startswith(("controller.dobtsmc.", "observer.")) for e in rec.space)
    assert (spec.sign, spec.sign_lag, spec.gain, spec.u_limit) == ("remark3", 10, 15000.0, 10.0)


def test_cmaes_sampler_is_deterministic(tmp_path):
    pytest.importorskip("cmaes")
    text = (
        open(SMALL)
        .read()
        .replace("seed = 3\n", 'seed = 3\nsampler = "cmaes"\n')
        .replace("startup_trials = 3", "startup_trials = 1")
    )
    p = tmp_path / "cma.toml"
    p.write_text(text)
    a = run_tune(str(p), str(tmp_path / "a"), trials=4, workers=1)
    b = run_tune(str(p), str(tmp_path / "b"), trials=4, workers=1)
    assert _table(a.out) == _table(b.out) and a.n_complete == 4


@pytest.mark.parametrize("name", ["numerical-noise", "eha-robust", "eha-sensors"])
def test_builtin_recipes_load(name):
    rec = load_recipe(name)
    assert rec.study.n_runs >= 20 and rec.terms and rec.constraints
    assert all(e.low < e.high for e in rec.space)


def test_where_selects_runs():
    from dobtsmc.analysis.tune import selected

    values = {"m": [1.0, 5.0, 2.0, None], "_params": {"g": ["a", "b", "a", "b"], "h": [1, 1, 2, 1]}}
    assert selected(Term("m", "max", 0.5, 1.0, where=(("g", "a"),)), values) == [1.0, 2.0]
    assert selected(Term("m", "max", 0.5, 1.0, where=(("g", "b"), ("h", 1))), values) == [5.0, None]


def test_where_on_a_grid_of_the_set(tmp_path):
    # the set: 2 grid values of the initial angle x 2 noise seeds; the term sees only x0 = 0.5
    text = open(SMALL).read().replace("samples = 3\n", 'samples = 2\n\n[robustness.grid]\n"plant.x0[0]" = [0.5, 1.0]\n')
    text = text.replace(
        'terms = [{metric = "x1_band_abs", stat = "quantile", q = 0.95},',
        'terms = [{metric = "x1_peak", stat = "max", where = {"plant.x0[0]" = 0.5}},',
    )
    p = tmp_path / "where.toml"
    p.write_text(text)
    res = run_tune(str(p), str(tmp_path / "w"), trials=1, workers=1)
    t = pq.read_table(os.path.join(res.out, "base", "results.parquet")).to_pylist()
    want = max(r["x1_peak"] for r in t if r["plant.x0[0]"] == 0.5)
    assert len(t) == 4 and want != max(r["x1_peak"] for r in t)
    assert res.base["terms"]["max(x1_peak | plant.x0[0] = 0.5)"] == want


def test_start_designs_run_first_and_once(tmp_path, capsys):
    # [[start]]: trial 0 is the given design (a warm start), the sampler takes over after it;
    # a resumed tuning does not enqueue it again
    with open(SMALL) as fh:
        text = fh.read() + '\n[[start]]\n"observer.dob.L" = 2.5\n"controller.gain" = 4.0\n'
    p = tmp_path / "start.toml"
    p.write_text(text)
    out = str(tmp_path / "s")
    run_tune(str(p), out, trials=2, workers=1)
    run_tune(str(p), out, trials=3, workers=1, resume=True)
    trials = stored_trials(out)
    assert [t.state.name for t in trials] == ["COMPLETE"] * 3
    assert trials[0].params == {"observer.dob.L": 2.5, "controller.gain": 4.0}
    assert all(t.params != trials[0].params for t in trials[1:])
    bad = {
        "start[0].controller.gain": text.replace('"controller.gain" = 4.0', '"controller.gain" = 40.0'),
        "start[0].observer.dob.Lx": text.replace('"observer.dob.L" = 2.5', '"observer.dob.Lx" = 2.5'),
    }
    for entry, t in bad.items():
        p.write_text(t)
        assert main(["tune", str(p), "--out", str(tmp_path / "o")]) == 2, entry
        err = capsys.readouterr().err
        assert entry in err and err.count("\n") == 1, (entry, err)


def test_committed_eha_tuned_design():
    # docs/examples/eha-tuned.toml is eha-robust's best.toml: the deployable DOBTSMC (Remark 3 sign,
    # |u| <= 10 V) with the tuned values of its header; on the listed Table-4 plant it holds the issue's
    # 0.1 mm over the metrics window [15, 30] s
    import numpy as np

    path = os.path.join(HERE, "..", "docs", "examples", "eha-tuned.toml")
    sc = load_scenario(path)
    spec = sc.spec("dobtsmc")
    with open(path) as fh:
        head = dict(line[1:].strip().split(" = ") for line in fh if line.startswith("#   controller.dobtsmc.gain"))
    assert spec.sign == "remark3" and spec.u_limit == 10.0 and spec.gain == float(head["controller.dobtsmc.gain"])
    res = simulate(sc, "dobtsmc")
    x1 = res.data[:, 1 + res.names.index("x1")]
    assert np.abs(x1[res.t >= 15.0]).max() <= 1e-4


BAD_START = '\n[[start]]\n"observer.dob.L" = 10.0\n"controller.gain" = 1.0\n'


def test_one_trial_never_hands_back_a_worse_design(tmp_path):
    # with --trials 1 the only trial (a poor start design here) scores worse than
    # the base on the same runs; best.toml is then the base design and the report says so
    p = tmp_path / "one.toml"
    p.write_text(open(SMALL).read() + BAD_START)
    lines = []
    res = run_tune(str(p), str(tmp_path / "o"), trials=1, workers=1, progress=lines.append)
    rec = load_recipe(str(p))
    best_sc = load_scenario(os.path.join(res.out, "best.toml"))
    base_sc = load_scenario(rec.scenario)
    assert res.best["value"] >= res.base["value"]  # the trial is worse: the case of the issue
    assert best_sc.data == base_sc.data
    text = open(os.path.join(res.out, "report.md")).read()
    assert "No trial beat the base design" in text and "best.toml is the base design" in text
    assert "no trial beat the base design" in open(os.path.join(res.out, "best.toml")).read()
    assert f"recommends at least {2 * load_recipe(str(p)).startup_trials}" in text  # also with --no-progress
    warn = [m for m in lines if m.startswith("warning:")]
    assert len(warn) == 1 and f"at least {2 * rec.startup_trials}" in warn[0]


def test_a_better_trial_is_what_best_toml_holds(reference):
    out, res = reference
    assert res.best["value"] < res.base["value"] and not res.best["base_wins"]
    assert "better than the base" in open(os.path.join(out, "report.md")).read()


def test_progress_for_every_stage_and_interrupt_counts_trials(tmp_path, monkeypatch):
    # the base set, each trial, the validation and the outputs each report
    # through the progress callable; Ctrl-C in the middle of a trial says how many trials are complete
    p = tmp_path / "v.toml"
    p.write_text(open(SMALL).read() + "\n[validate]\nseed = 9\nsamples = 2\n")
    lines = []
    run_tune(str(p), str(tmp_path / "v"), trials=2, workers=1, progress=lines.append)
    stages = [m.split(":")[0].split(" (")[0] for m in lines]
    for want in (
        "base design",
        "trial 0",
        "trial 1",
        "validation",
        "writing trials.parquet, best.toml, history.png, importance.png and report.md",
    ):
        assert want in stages, (want, lines)
    assert [m for m in lines if m.startswith("validation")][-1].startswith("validation: best design done")

    import dobtsmc.analysis.tune.run as tune_mod

    calls = {"n": 0}
    real = tune_mod.evaluate

    def cut(*a, **k):  # base, trial 0, trial 1 run; Ctrl-C during trial 2, as run_study reports it
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt("interrupted after 1 of 3 runs; the finished ones are in x/parts")
        return real(*a, **k)

    monkeypatch.setattr(tune_mod, "evaluate", cut)
    with pytest.raises(KeyboardInterrupt) as exc:
        run_tune(SMALL, str(tmp_path / "cut"), trials=4, workers=1)
    msg = exc.value.args[0]
    assert "2 of 4 trials complete" in msg and "--resume" in msg and "of 3 runs" not in msg
    monkeypatch.setattr(tune_mod, "evaluate", real)
    res = run_tune(SMALL, str(tmp_path / "cut"), trials=4, workers=1, resume=True)
    assert res.n_complete == 4


def test_init_and_show_write_relative_paths_and_the_users_description(tmp_path, monkeypatch, capsys):
    # `tune --init` and `show` print paths relative to the current folder (where their
    # output is saved), and `show` keeps the user's own description (not the numerical example's)
    import shutil

    for f in ("myplant.toml", "myplant.py"):
        shutil.copy(os.path.join(HERE, "data", f), tmp_path / f)
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "--init", str(tmp_path / "myplant.toml")]) == 0
    text = capsys.readouterr().out
    assert 'base = "myplant.toml"' in text and str(tmp_path) not in text
    (tmp_path / "mine.toml").write_text(text)
    assert load_recipe("mine.toml").scenario["plant"]["model"] == "user"
    numerical = load_scenario("numerical").data["description"]
    for own in ("", 'description = "my own pendulum, 2 states"\n'):
        (tmp_path / "own.toml").write_text(own + open("myplant.toml").read())
        assert main(["show", "own.toml"]) == 0
        shown = capsys.readouterr().out
        assert 'file = "myplant.py"' in shown and str(tmp_path) not in shown
        (tmp_path / "shown.toml").write_text(shown)
        desc = load_scenario("shown.toml").data["description"]
        assert desc != numerical and (not own or desc == "my own pendulum, 2 states")
        assert load_scenario("shown.toml").plant.n == 2 and load_scenario("shown.toml").data["plant"]["model"] == "user"


def test_cli_one_trial_on_a_user_recipe_is_the_base_or_better(tmp_path, monkeypatch, capsys):
    # `tune --trials 1` on a user's recipe (here `tune --init` of a user
    # plant): best.toml equals the base design or beats it on the tuning set
    import shutil

    for f in ("myplant.toml", "myplant.py"):
        shutil.copy(os.path.join(HERE, "data", f), tmp_path / f)
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "--init", "myplant.toml"]) == 0
    text = capsys.readouterr().out
    assert "samples = 20" in text
    (tmp_path / "mine-tune.toml").write_text(text.replace("samples = 20", "samples = 4"))  # a small set
    assert main(["tune", "mine-tune.toml", "--out", "t1", "--trials", "1", "--workers", "1"]) == 0
    cap = capsys.readouterr()
    assert "recommends at least 20" in cap.err and "base design: done" in cap.err
    rec = load_recipe("mine-tune.toml")
    best = load_scenario(os.path.join("t1", "best.toml")).data
    rows = [r for r in _table("t1") if r["state"] == "COMPLETE"]
    base_vals = run_values(pq.read_table(os.path.join("t1", "base", "results.parquet")), rec.controller)
    base_value = score(rec, base_vals, base_vals)["value"]
    if best == load_scenario(rec.scenario).data:
        assert "No trial beat the base design" in cap.out and not rows[0]["value"] < base_value
    else:
        assert rows[0]["value"] < base_value and "better than the base" in cap.out


@pytest.mark.slow
def test_real_sigint_counts_complete_trials(tmp_path):
    # SIGINT (as from `timeout -s INT`) in the middle of a tuning prints one
    # line with the number of complete trials (what tune.db holds) and that --resume continues
    out = str(tmp_path / "int")
    cmd = [sys.executable, "-m", "dobtsmc.cli", "tune", SMALL, "--out", out, "--trials", "20", "--workers", "1"]
    proc = subprocess.Popen(cmd + ["--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    trials_dir = os.path.join(out, "trials")
    t0 = time.time()
    while time.time() - t0 < 120 and not (os.path.isdir(trials_dir) and len(os.listdir(trials_dir)) >= 4):
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == 130, err
    done = sum(t.state.name == "COMPLETE" for t in stored_trials(out))
    assert err.strip().splitlines()[-1].startswith(f"dobtsmc: interrupted with {done} of 20 trials complete"), err
    assert "--resume" in err and 2 <= done < 20


def test_validate_sets_the_validations_samples_and_a_resume_may_change_it(tmp_path):
    # --validate N: N samples per grid value in place of the recipe's [validate] samples (2 here); a resume
    # with another N is the same tuning (like --trials it sets how long the tuning runs)
    p = tmp_path / "v.toml"
    p.write_text(open(SMALL).read() + "\n[validate]\nseed = 9\nsamples = 2\n")
    out = str(tmp_path / "v")
    run_tune(str(p), out, trials=1, workers=1, validate=4)
    assert pq.read_table(os.path.join(out, "validate", "base", "results.parquet")).num_rows == 4
    run_tune(str(p), out, trials=2, workers=1, resume=True, validate=0)  # accepted: no validation this time
    assert pq.read_table(os.path.join(out, "validate", "base", "results.parquet")).num_rows == 4


@pytest.mark.parametrize(
    "args, words",
    [
        (["--validate", "-1"], ["--validate", "-1", "integer >= 0"]),
        (["--validate", "5"], ["--validate", "5", "[validate]"]),  # SMALL has no [validate] table
    ],
)
def test_a_bad_validate_is_one_line_and_writes_nothing(args, words, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["tune", SMALL, "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err
    assert not out.exists()
