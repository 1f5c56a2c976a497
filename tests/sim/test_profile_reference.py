"""Ramp and profile references: a piecewise-linear reference.profile and a reference.r with min / max / clip
run through the steps' prefilter; per-segment metrics.

The prefilter's output is checked against an independent implementation (SciPy's zero-order-hold
discretisation of w^N / (s + w)^N driven by the sampled command), the segments against the profile's
points, and the step API and the exported C against the simulator (bit for bit).
"""

import os
import sys

import where  # tests/where.py: the tests folder and the repository
import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario, simulate
from dobtsmc.analysis.metric_table import column_metric, context_of, json_units
from dobtsmc.analysis.metrics import compute_metrics
from dobtsmc.controllers.discrete import DiscreteController

SOFT = ["sim.t_end=4", "reference.profile=[[0.5, 0.0], [1.5, 0.5]]", "reference.bandwidth=8.0"]


def _scipy_prefilter(n, w, Ts, cmd):
    """r of w^(n+1) / (s + w)^(n+1) with the command held over each sample (SciPy's ZOH, not the package's)."""
    from math import comb

    from scipy.signal import cont2discrete, dlsim

    N = n + 1
    A = np.zeros((N, N))
    A[:-1, 1:] = np.eye(N - 1)
    A[-1] = [-comb(N, k) * w ** (N - k) for k in range(N)]
    B = np.zeros((N, 1))
    B[-1, 0] = w**N
    C = np.zeros((1, N))
    C[0, 0] = 1.0
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((1, 1))), Ts, method="zoh")
    _, y, _ = dlsim((Ad, Bd, Cd, Dd, Ts), cmd)
    return y[:, 0]


@pytest.fixture(scope="module")
def soft_start():
    sc = load_scenario("numerical", [*SOFT, 'controller.run=["tsmc", "esosmc", "dobtsmc", "pid"]'])
    return sc, {c: simulate(sc, c) for c in ("tsmc", "esosmc", "dobtsmc", "pid")}


def test_a_two_point_soft_start_runs_for_every_controller_with_per_segment_metrics(soft_start):
    sc, runs = soft_start
    assert sc.sections.reference.kind == "profile" and sc.spec("dobtsmc").prefilter
    assert sorted(runs) == ["dobtsmc", "esosmc", "pid", "tsmc"]  # the PID baseline too
    for c, res in runs.items():
        m = compute_metrics(res)
        seg = m["segments"]
        assert [s["kind"] for s in seg] == ["ramp", "hold"], c  # one block per segment, not per sample
        assert [s["t"] for s in seg] == [0.5, 1.5] and seg[0]["t_end"] == 1.5 and seg[1]["t_end"] == 4.0
        assert (seg[0]["start"], seg[0]["value"], seg[1]["value"]) == (0.0, 0.5, 0.5)
        assert all(np.isfinite(s["track_max"]) and s["track_max"] >= s["track_rms"] >= 0 for s in seg)
        assert "steps" not in m
        units = json_units(m, context_of(res))
        assert units["segments"]["track_max"] == units["segments"]["value"] and units["segments"]["t"] == "s"


def test_the_profile_runs_through_the_prefilter_as_scipy_computes_it(soft_start):
    sc, runs = soft_start
    res = runs["dobtsmc"]
    r = res["x1"] - res["e1"]  # the reference the law tracked
    t = np.arange(sc.nsteps + 1) * sc.dt
    cmd = np.interp(t, [0.5, 1.5], [0.0, 0.5])  # the profile by hand: 0 before 0.5, 0.5 after 1.5
    want = _scipy_prefilter(2, 8.0, sc.dt, cmd)
    # (x1 - e1 rounds r by one ulp of x1; the ZOH by expm / scipy differ in the last bits)
    assert np.max(np.abs(r - want)) <= 1e-12
    assert np.max(np.abs(want[t >= 3.0] - 0.5)) < 1e-4  # settled to the last value (w = 8: e^(-12) after 1.5 s)


def test_the_step_api_takes_the_profile_as_the_simulator_does():
    sc = load_scenario("numerical", [*SOFT, "sim.observer=discrete", "sim.t_end=2"])
    res = simulate(sc, "dobtsmc")
    ctl = DiscreteController(sc, "dobtsmc")
    x = np.stack([res["x1"], res["x2"]], axis=1)
    ctl.reset(x[0])
    u = np.array([ctl.step(k * sc.dt, x[k]) for k in range(x.shape[0])])
    assert np.array_equal(u, res["u"])


@pytest.mark.parametrize("text", ["0.5*min(t/1.5, 1)", "0.5*clip(t/1.5, 0, 1)", "max(0.5*t - 0.25, 0)"])
def test_min_max_clip_are_allowed_with_a_bandwidth_and_refused_with_that_advice_without(text):
    with pytest.raises(ConfigError) as err:
        load_scenario("numerical", [f'reference.r="{text}"'])
    msg = str(err.value)
    assert msg.startswith("reference.r = ") and "set reference.bandwidth" in msg and "\n" not in msg
    sc = load_scenario("numerical", [f'reference.r="{text}"', "reference.bandwidth=8.0", "sim.t_end=3"])
    assert sc.sections.reference.kind == "filtered" and sc.reference == ()  # no derivative texts
    res = simulate(sc, "dobtsmc")
    r = res["x1"] - res["e1"]
    t = np.arange(sc.nsteps + 1) * sc.dt
    from dobtsmc.expr import value_at

    cmd = np.array([value_at(text, float(x)) for x in t])  # the expression point by point (Python's math)
    assert np.max(np.abs(r - _scipy_prefilter(2, 8.0, sc.dt, cmd))) <= 1e-12


def test_a_filtered_reference_stays_a_function_of_t_and_finite():
    with pytest.raises(ConfigError, match="name 'x1' is not allowed"):
        load_scenario("numerical", ['reference.r="min(x1, 1)"', "reference.bandwidth=8.0"])
    with pytest.raises(ConfigError, match="must be finite at t = 0"):
        load_scenario("numerical", ['reference.r="1/t"', "reference.bandwidth=8.0"])


@pytest.mark.parametrize(
    "sets,words",
    [
        (["reference.profile=[[0.5, 0.0]]"], "at least two"),
        (["reference.profile=[[0.5, 0.0], [0.2, 1.0]]"], "strictly increasing"),
        (["reference.profile=[[0.5, 0.0], [1.0, 1.0]]", "reference.bandwidth=8.0", "reference.steps=[[1, 1]]"],
         "exactly one of"),
    ],
)  # fmt: skip
def test_bad_profiles_are_one_line_naming_the_key(sets, words):
    with pytest.raises(ConfigError) as err:
        load_scenario("numerical", [*sets, "reference.bandwidth=8.0"] if "bandwidth" not in str(sets) else sets)
    assert words in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="reference.bandwidth"):
        load_scenario("numerical", ["reference.profile=[[0.5, 0.0], [1.0, 1.0]]"])


def test_a_profile_beyond_the_stroke_is_refused():
    with pytest.raises(ConfigError, match="reference.profile"):
        load_scenario("eha-steps", ["reference.profile=[[0.0, 0.0], [1.0, 10.0]]", "reference.steps=UNSET"])


def test_segment_columns_have_units_and_meanings():
    r, field, _ = column_metric("segments_1_track_max")
    assert r.name == "segments" and field.name == "track_max" and "ramp" in field.meaning
    r, field, _ = column_metric("steps_0_overshoot")
    assert r.name == "steps" and field.name == "overshoot"


def test_clip_is_min_of_max_in_every_form():
    from dobtsmc.expr import table

    fn = table.FUNCTIONS["clip"]
    for a, lo, hi in ((0.3, 0.0, 1.0), (-2.0, 0.0, 1.0), (5.0, 0.0, 1.0), (0.5, 1.0, 0.0)):
        want = min(max(a, lo), hi)
        assert fn.py(a, lo, hi) == want == float(fn.numpy_form()(np.float64(a), lo, hi))
        from dobtsmc._math import clip

        assert clip(a, lo, hi) == want


@pytest.mark.parametrize(
    "sets",
    [SOFT, ['reference.r="0.5*clip(t/1.5, 0, 1)"', "reference.bandwidth=8.0", "sim.t_end=4"]],
    ids=["profile", "clip"],
)
def test_the_exported_c_takes_the_profile_as_its_command_and_replays_bit_for_bit(tmp_path, sets):
    if os.path.join(where.TESTS, "export") not in sys.path:  # the export tests' helpers
        sys.path.insert(0, os.path.join(where.TESTS, "export"))
    from test_export import CC, build_and_replay

    if CC is None:
        pytest.skip("no C compiler")
    from dobtsmc.export import export_controller

    sc = load_scenario("numerical", sets)
    export_controller(sc, "dobtsmc", str(tmp_path / "c"))
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"))
    header = (tmp_path / "c" / "dobtsmc_vectors.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", "x1", "x2", "r_cmd", "u"]
    t = vec[:, 0]
    want = np.interp(t, [0.5, 1.5], [0.0, 0.5]) if "profile" in str(sets) else 0.5 * np.clip(t / 1.5, 0, 1)
    assert np.max(np.abs(vec[:, -2] - want)) <= 1e-15  # the command column is the profile / the clip
    assert np.array_equal(u_c, vec[:, -1]) and summary["twin_mismatch"] == 0


def test_an_unsorted_profile_is_refused_in_its_own_words():
    sets = [("reference.profile", [[0.0, 0.0], [2.0, 1.0], [1.0, 0.5]]), ("reference.bandwidth", 10.0)]
    with pytest.raises(ConfigError, match="the point times must be >= 0 and strictly increasing") as err:
        load_scenario("numerical", sets)
    assert err.value.key == "reference.profile"
    with pytest.raises(ConfigError, match="the step times must be"):
        load_scenario("numerical", [("reference.steps", [[1.0, 0.0], [0.5, 1.0]]), ("reference.bandwidth", 10.0)])
