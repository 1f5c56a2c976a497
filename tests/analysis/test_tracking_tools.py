"""The tools around tracking: ``dobtsmc check`` with a reference, studies keeping the per-step
metric, tuning over ``reference.*`` keys, and bad reference input on the command line.

Expected numbers come from closed forms, not from the code: the prefilter ``w^N / (s + w)^N`` has the
unit step response ``1 - e^-x sum_(k<N) x^k / k!`` (``x = w tau``), so ``x1`` (which follows ``r`` to far
below the settle band) is within ``band`` of a step ``v`` once ``e^-x sum_(k<N) x^k / k! <= band / |v|``;
``r^(N)`` jumps by ``step x w^N`` at a step; ``0.5 sin t`` and ``0.02 sin(pi t)`` have their derivatives'
maxima in closed form.
"""

from __future__ import annotations

import where  # tests/where.py: the tests folder and the repository
import math
import os

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.optimize import brentq

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.check import (
    check_design,
    expression_on_grid,
    prefilter_derivative,
)
from dobtsmc.analysis.metrics import STEP_FIELDS, compute_metrics, explain_metrics, step_columns
from dobtsmc.analysis.study import load_study, run_study
from dobtsmc.cli import main
from dobtsmc.errors import ConfigError
from dobtsmc.analysis.metric_table import UnitContext, column_unit

HERE = where.TESTS
TRACK_TUNE = os.path.join(HERE, "data", "tune-tracking.toml")


def _item(rep, name):
    return next(i for i in rep.items if i.name == name)


def _rise(size: float, band: float, w: float, N: int) -> float:
    """Seconds until a step of ``size`` through the prefilter is within ``band`` of its command (closed form)."""
    rest = lambda x: math.exp(-x) * sum(x**k / math.factorial(k) for k in range(N)) - band / abs(size)  # noqa: E731
    return brentq(rest, 1e-9, 200.0, xtol=1e-14) / w


# ----------------------------------------------------------------------------- dobtsmc check
def test_check_judges_the_tracking_error_not_x1():
    # numerical example following 0.5 sin t: e(t) is regulation's x(t) from x0 - (r(0), r'(0)) = (1, -1.5)
    # (tests/sim/test_tracking.py, to 4.5e-7), so e1 settles when that regulation's x1 does.  The tree before
    # judged |x1| (0.48 at 5 s: a WARN); x1 follows the sine and never settles.
    rep = check_design("numerical-tracking", ["sim.t_end=6"])
    s = _item(rep, "settle")
    reg = _item(check_design("numerical", ["plant.x0=[1.0, -1.5]", "sim.t_end=6"]), "settle")
    assert s.status == "pass" and s.measured["signal"] == "e1" and "|e1|" in s.summary
    assert reg.status == "pass" and reg.measured["signal"] == "x1"
    assert abs(s.measured["settle_time_s"] - reg.measured["settle_time_s"]) <= 2e-4  # 2 samples
    # not settled by metrics.settle_until = 1 s (it needs about 1.5 s): a warning that names e1
    late = _item(check_design("numerical-tracking", ["sim.t_end=2", "metrics.settle_until=1.0"]), "settle")
    assert late.status == "warn" and "|e1|" in late.summary and "|x1|" not in late.summary


def test_metrics_give_the_settle_time_of_e1_and_explain_a_nan():
    res = simulate(load_scenario("numerical-tracking", ["sim.t_end=2", "metrics.settle_until=1.0"]), "dobtsmc")
    m = compute_metrics(res)
    assert math.isnan(m["e1_settle_time_s"])
    assert math.isnan(m["settle_time_s"])  # x1 follows the sine: not explained (it need not settle)
    notes = explain_metrics(res, m)
    assert len(notes) == 1 and notes[0].startswith("e1_settle_time_s is NaN: |e1|"), notes
    assert "metrics.settle_until = 1" in notes[0]
    assert "e1_settle_time_s" not in compute_metrics(simulate(load_scenario("numerical", ["sim.t_end=2"]), "dobtsmc"))


def test_the_held_reference_term_is_exact_for_an_expression():
    # r = 0.5 sin t (n = 2): sup|r'''| = 0.5 (at t = 0), sup|r''| = 0.5; the tree before took r''' by third
    # differences of the recorded r at h = 1e-4, whose rounding (t's, ~ulp(t) r' / h^3) read 0.5036 over 20 s
    held = _item(check_design("numerical-tracking", ["sim.t_end=4"]), "assumption1").measured["bounds"]["r_held"]
    assert held["rho"] == pytest.approx(0.5, rel=1e-12) and held["phi"] == pytest.approx(0.5e-4, rel=1e-12)
    assert held["r_n"] == pytest.approx(0.5, rel=1e-7)
    # the EHA (n = 3): r = 0.02 sin(pi t): sup|r''''| = 0.02 pi^4 (t = 0.5 s), sup|r'''| = 0.02 pi^3 (t = 0)
    rep = check_design("eha-tracking", ["sim.t_end=2"])
    held = _item(rep, "assumption1").measured["bounds"]["r_held"]
    assert held["rho"] == pytest.approx(0.02 * math.pi**4, rel=1e-12)
    assert held["r_n"] == pytest.approx(0.02 * math.pi**3, rel=1e-12)
    g = _item(rep, "switching_gain")
    assert g.measured["reference"] == held and "held r^(3)" in g.summary


def test_expression_on_grid_is_the_closed_form():
    from dobtsmc.expr import derivatives

    text = derivatives("reference.r", "0.02*sin(pi*t) + 0.01*exp(-t)*cos(3*t)", 4)[4]
    t = np.linspace(0.0, 5.0, 5001)
    # d^4/dt^4 e^-t cos 3t = Re[(-1 + 3i)^4 e^((-1 + 3i) t)] = e^-t (28 cos 3t - 96 sin 3t)
    want = 0.02 * math.pi**4 * np.sin(math.pi * t) + 0.01 * np.exp(-t) * (28 * np.cos(3 * t) - 96 * np.sin(3 * t))
    assert np.abs(expression_on_grid(text, t) - want).max() < 1e-12
    assert np.array_equal(expression_on_grid("0.25", t), np.full_like(t, 0.25))


STEPS = ["reference.steps=[[12.0, 0.4], [15.0, -0.2]]", "reference.bandwidth=4.0"]


def test_the_held_reference_term_of_steps_is_the_prefilter_jump():
    # w = 4, N = 3: r''' jumps by step x w^3 at each step: 0.4 x 64 at 12 s, -0.6 x 64 at 15 s, where the first
    # step's tail adds 0.4 w^3 e^-12 L_2(12) = 0.4 x 64 x e^-12 x 49 (L_2(x) = (x^2 - 4x + 2) / 2)
    rep = check_design("numerical", STEPS)
    held = _item(rep, "assumption1").measured["bounds"]["r_held"]
    assert held["rho"] == pytest.approx(0.6 * 64 - 0.4 * 64 * math.exp(-12) * 49, rel=1e-9)
    # the gain 3 meets d2 alone (2.1) but not with r''' = 38.4: a warning (only the reference breaks it), not
    # a failure; the simulated run follows the steps with |e1| < 1e-8 (tests/sim/test_tracking.py)
    g = _item(rep, "switching_gain")
    assert g.status == "warn" and rep.ok and "only the reference" in g.summary
    assert _item(rep, "settle").measured["steps_settle_time_s"] == [0.0, 0.0]  # e1 in the band at each step
    assert _item(check_design("numerical", [*STEPS, "controller.gain=1"]), "switching_gain").status == "fail"


def test_the_prefilter_derivatives_match_differences_of_the_recorded_r():
    # an independent check of the closed form: central differences of the simulated r (the kernel's prefilter,
    # equal to the continuous step response at the samples) away from the steps, k = 1, 2, 3 at h = 1 ms
    steps = ["reference.steps=[[0.5, 0.4], [3.0, -0.2]]", "reference.bandwidth=4.0", "sim.dt=1e-3", "sim.t_end=6"]
    sc = load_scenario("numerical", steps)
    res = simulate(sc, "dobtsmc")
    t, r, h = res.t, res["r"], 1e-3
    far = (np.abs(t - 0.5) > 5 * h) & (np.abs(t - 3.0) > 5 * h)
    stencils = {1: ([-0.5, 0, 0.5], 1), 2: ([1, -2, 1], 1), 3: ([-0.5, 1, 0, -1, 0.5], 2)}
    for k, (c, half) in stencils.items():
        fd = np.convolve(r, c[::-1], mode="same") / h**k
        exact = prefilter_derivative([[0.5, 0.4], [3.0, -0.2]], 4.0, 2, h, t, k)
        inner = far & (np.arange(t.size) >= half) & (np.arange(t.size) < t.size - half)
        scale = 0.6 * 4.0**k
        assert np.abs(fd - exact)[inner].max() < 1e-4 * scale, k


# ----------------------------------------------------------------------------- studies: the per-step metric
def test_a_study_keeps_the_per_step_metric_as_columns(tmp_path):
    # two steps after the transients (d1 on at 5 s), the prefilter's bandwidth 4 and 8 rad/s, and a grid value
    # with a third step after the run's end (its columns are null)
    two = [[10.0, 0.4], [13.0, -0.2]]
    study = {
        "base": "numerical",
        "controllers": ["dobtsmc"],
        "set": {"sim.t_end": 17.0, "reference.steps": two, "reference.bandwidth": 4.0},
        "grid": {"reference.steps": [two, [*two, [30.0, 0.0]]], "reference.bandwidth": [4.0, 8.0]},
        "metrics": {"keep": ["e1_band", "steps"]},
        "plots": {"enabled": False},
    }
    res = run_study(study, tmp_path / "out", workers=1, progress=False, report=False)
    cols = pq.read_table(tmp_path / "out" / "results.parquet").to_pydict()
    assert list(res.study.metric_columns) == ["e1_band_lo", "e1_band_hi", *step_columns(3)]
    assert len(cols["run"]) == 4 and set(cols["status"]) == {"ok"}
    for i in range(4):
        w = cols["reference.bandwidth"][i]
        for j, size in ((0, 0.4), (1, 0.6)):
            # x1 follows r to below 1e-8: x1 - command settles with the prefilter (one sample of resolution)
            want = _rise(size, 0.01, w, 3)
            assert 0.0 <= cols[f"steps_{j}_settle_command_s"][i] - want <= 1.5e-4, (i, j)
            assert cols[f"steps_{j}_settle_time_s"][i] == 0.0  # e1 within the 0.01 band throughout
            assert 0.0 <= cols[f"steps_{j}_overshoot"][i] < 1e-8  # no overshoot (every pole at -w)
            assert cols[f"steps_{j}_overshoot_pct"][i] == pytest.approx(100 * cols[f"steps_{j}_overshoot"][i] / size)
        assert all(cols[c][i] is None for c in step_columns(3)[2 * len(STEP_FIELDS) :])  # the third: after the run
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "steps_1_settle_command_s" in summary and "steps_2_" not in summary


def test_a_study_keeping_steps_without_a_steps_reference_is_refused():
    with pytest.raises(ConfigError) as err:
        load_study({"base": "numerical", "set": {"sim.t_end": 1.0}, "metrics": {"keep": ["steps"]}}).prepared()
    assert err.value.key == "metrics.keep"


def test_the_per_step_columns_have_units():
    ctx = UnitContext({"x1": "m", "u": "V"})
    assert column_unit("steps_0_overshoot", ctx) == "m"
    assert column_unit("steps_3_overshoot_pct", ctx) == "%"
    assert column_unit("steps_1_settle_time_s", ctx) == "s" == column_unit("steps_1_settle_command_s", ctx)
    assert column_unit("steps_1_iae", ctx) == "m s" and column_unit("steps_1_itae", ctx) == "m s^2"
    assert column_unit("steps_0_ise", ctx) == "m^2 s" and column_unit("steps_0_u_energy", ctx) == "V^2 s"


# ----------------------------------------------------------------------------- tuning over reference.* keys
def test_tuning_the_prefilter_bandwidth_on_e1_metrics(tmp_path):
    pytest.importorskip("optuna")
    from dobtsmc.analysis.tune import run_tune

    res = run_tune(TRACK_TUNE, str(tmp_path / "t"), trials=3, workers=1, report=False)
    assert res.n_complete == 3
    rows = [r for r in pq.read_table(tmp_path / "t" / "trials.parquet").to_pylist() if r["state"] == "COMPLETE"]
    for r in rows:  # each trial's settle time is the closed form of its bandwidth (x1 follows r to ~1e-5)
        w = r["reference.bandwidth"]
        assert 2.0 <= w <= 12.0
        runs = pq.read_table(tmp_path / "t" / "trials" / f"trial-{r['number']:05d}" / "results.parquet").to_pydict()
        for v in runs["steps_0_settle_command_s"]:
            assert 0.0 <= v - _rise(0.4, 0.01, w, 3) <= 1.5e-3
    best = min(rows, key=lambda r: r["value"])
    assert best["reference.bandwidth"] == max(r["reference.bandwidth"] for r in rows)  # faster is better here
    sc = load_scenario(str(tmp_path / "t" / "best.toml"))
    assert sc.data["reference"]["bandwidth"] == best["reference.bandwidth"]
    assert sc.data["reference"]["steps"] == [[0.5, 0.4]]


def test_a_bandwidth_space_beyond_nyquist_is_one_line(tmp_path, capsys):
    text = open(TRACK_TUNE).read().replace("high = 12.0", "high = 5000.0")  # pi / 1 ms = 3141.6 rad/s
    p = tmp_path / "bad.toml"
    p.write_text(text)
    assert main(["tune", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "space[0] (reference.bandwidth)" in err and "Nyquist" in err and err.count("\n") == 1


def test_init_on_a_tracking_scenario_targets_e1():
    import tomllib

    from dobtsmc.analysis.tune import init_recipe, load_recipe

    text = init_recipe("numerical-tracking")
    assert 'metric = "e1_band_abs"' in text and 'metric = "x1_band_abs"' in init_recipe("numerical")
    recipe = load_recipe(tomllib.loads(text))  # a recipe over the built-in tracking scenario loads (its probe
    assert recipe.scenario["reference"] == {"r": "0.5*sin(t)"}  # knows the e1 metrics)
    assert [t.metric for t in recipe.terms] == ["e1_band_abs"]


# ----------------------------------------------------------------------------- bad input: one line, exit 2
BAD = [
    ("eha", 'reference.r="0.2*sin(t)"', "reference.r"),  # leaves the stroke +-0.15 m
    ("eha", "reference.steps=[[1.0, 0.2]]", "reference.steps"),  # (bandwidth given below)
    ("numerical", "reference.steps=[[2.0, 0.1], [1.0, 0.0]]", "reference.steps"),  # unsorted times
    ("numerical", "reference.bandwidth=0", "reference.bandwidth"),
    ("numerical", "reference.bandwidth=-2", "reference.bandwidth"),
    ("numerical", "reference.bandwidth=40000", "reference.bandwidth"),  # above pi / 1e-4 = 31416 rad/s
    ("numerical", 'reference.r="abs(sin(t))"', "reference.r"),  # no derivative at sin t = 0
    ("numerical", 'reference.r="max(t, 1)"', "reference.r"),
]


@pytest.mark.parametrize("name,bad,key", BAD)
@pytest.mark.parametrize("command", ["simulate", "check"])
def test_bad_reference_input_is_one_line_and_exit_2(name, bad, key, command, tmp_path, capsys):
    sets = [bad]
    if "steps" in bad:
        sets.append("reference.bandwidth=4.0")
    elif "bandwidth" in bad:
        sets.insert(0, "reference.steps=[[1.0, 0.1]]")
    args = [command, name, *[a for s in sets for a in ("--set", s)]]
    if command == "simulate":
        args += ["--out", str(tmp_path / "o")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and "Traceback" not in err, err


def test_a_study_grids_over_a_reference_its_base_does_not_have(tmp_path):
    # base "numerical" has no [reference]: a grid over reference.r is still a valid axis, and the probe sees a
    # reference, so the tracking metrics are columns; r = "0" is regulation bit for bit (e1 = x1)
    study = {
        "base": "numerical",
        "controllers": ["dobtsmc"],
        "set": {"sim.t_end": 3.0},
        "grid": {"reference.r": ["0", "0.5*sin(t)"]},
        "plots": {"enabled": False},
    }
    run_study(study, tmp_path / "out", workers=1, progress=False, report=False)
    cols = pq.read_table(tmp_path / "out" / "results.parquet").to_pydict()
    assert cols["reference.r"] == ["0", "0.5*sin(t)"]
    assert cols["e1_band_lo"][0] == cols["x1_band_lo"][0] and cols["e1_band_hi"][0] == cols["x1_band_hi"][0]
    assert cols["x1_band_hi"][1] > 0.4  # x1 follows 0.5 sin t over the window [1.5, 3] s
    assert max(abs(cols["e1_band_lo"][1]), abs(cols["e1_band_hi"][1])) < 0.01


@pytest.mark.slow
def test_judged_as_deployed_the_e1_bands_keep_the_order_of_regulation():
    # docs/tracking.md's table with sim.observer = "discrete" (the deployed block): following 0.5 sin t the
    # three e1 bands over [10, 20] s come in the order of regulation's x1 bands, as with the continuous
    # observer (tests/sim/test_tracking.py); DOBTSMC's grows from 1.1e-7 (regulation) to 8.1e-7: the forward-Euler
    # observer update errs with how fast x2 moves (here it follows 0.5 cos t)
    def widths(name):
        sc = load_scenario(name)
        out = {}
        for c in ("tsmc", "esosmc", "dobtsmc"):
            m = compute_metrics(simulate(sc, c, observer="discrete"))
            b = m["e1_band"] if "e1_band" in m else m["x1_band"]
            out[c] = max(abs(b[0]), abs(b[1]))
        return out

    track, reg = widths("numerical-tracking"), widths("numerical")
    assert sorted(track, key=track.get) == sorted(reg, key=reg.get) == ["dobtsmc", "esosmc", "tsmc"]
    assert track["dobtsmc"] <= 1e-6 and reg["dobtsmc"] <= 2e-7


def test_simulate_summary_and_units_speak_of_e1_with_a_reference(tmp_path, capsys):
    """With a reference the summary line gives e1's settle time and band; metrics.json gives each step field's unit."""
    import json

    from dobtsmc.cli import main

    out = tmp_path / "o"
    args = ["simulate", "eha-steps", "--controller", "dobtsmc", "--no-plots", "--no-report", "--set", "sim.t_end=3"]
    assert main(args + ["--out", str(out)]) == 0
    cap = capsys.readouterr()
    line = [ln for ln in (cap.err + cap.out).splitlines() if ln.startswith("dobtsmc ")]
    m = json.loads((out / "metrics.json").read_text())["dobtsmc"]
    assert m["units"]["steps"] == {
        "t": "s",
        "value": "m",
        "t_end": "s",
        "overshoot": "m",
        "overshoot_pct": "%",
        "rise_time_s": "s",
        "settle_time_s": "s",
        "settle_command_s": "s",
        "iae": "m s",
        "ise": "m^2 s",
        "itae": "m s^2",
        "u_energy": "V^2 s",
    }
    assert set(m["steps"][0]) == set(m["units"]["steps"])  # a unit for every field of a step
    assert line and " e1 in [" in line[0] and f"settle {m['e1_settle_time_s']:.4g} s" in line[0]
