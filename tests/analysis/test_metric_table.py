"""The metric table (analysis/metric_table.py): every metric a run gives has a row, its unit follows from its
rule and the run's signal units (never from its spelling), and metrics.json, the study and tune tables and
the reports read it."""

from __future__ import annotations

import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis import metric_table as mt
from dobtsmc.analysis.metrics import ESTIMATION_KEYS, compute_metrics, event_metrics

RUNS = [
    ("numerical", ["sim.t_end=6"]),
    ("eha", ["sim.t_end=1", "metrics.window=[0.5, 1]"]),
    ("eha", ["sim.t_end=1", "metrics.window=[0.5, 1]", "controller.feedback=output"]),
    ("eha-steps", ["sim.t_end=2", "metrics.window=[1, 2]"]),
    ("numerical-tracking", ["sim.t_end=2"]),
]


@pytest.mark.parametrize("name, sets", RUNS)
def test_every_metric_of_a_run_has_a_row_and_a_unit(name, sets):
    sc = load_scenario(name, sets)
    for c in sc.controllers:
        res = simulate(sc, c)
        m = compute_metrics(res)
        m["events"] = event_metrics(res)
        units = mt.json_units(m, mt.context_of(res))
        assert set(units) == set(m)
        for k, u in units.items():
            r = mt.row(k)
            assert r.meaning and isinstance(u, (str, dict))
            if r.kind == "steps":
                assert set(u) == {f.name for f in mt.STEP_FIELDS} and all(set(s) <= set(u) for s in m[k])
            if r.kind == "events":
                assert all(set(e) == set(u) for e in m[k])


def test_the_eha_units_follow_from_the_rules():
    sc = load_scenario("eha-steps", ["sim.t_end=2", "metrics.window=[1, 2]"])
    res = simulate(sc, "dobtsmc")
    m = compute_metrics(res)
    u = mt.json_units(m, mt.context_of(res))
    assert u["x1_band"] == "m" and u["u_tv_per_s"] == "V/s" and u["settle_time_s"] == "s"
    assert u["e1_rms"] == "m" and u["e1_iae"] == "m s" and u["e1_ise"] == "m^2 s" and u["e1_itae"] == "m s^2"
    assert u["u_energy"] == "V^2 s" and u["sign_agreement"] == "1"
    # the observed channel is 2 (x2' = x3 + d1 in the EHA's record): its disturbance is in m/s^2, not x1's m/s
    assert res.units["d1"] == "m/s^2" and u["d1_error_band"] == "m/s^2"
    assert mt.metric_unit("dn_error_band", mt.context_of(res)) == res.units["d2"] == "m/s^3"  # the matched d_n
    assert u["P1_range"] == "Pa" and u["x_range"] == "m"  # a physical state's range in its own unit


def test_a_study_column_gets_its_unit_from_the_table_not_a_fallback():
    ctx = mt.scenario_context(load_scenario("numerical-tracking").data)
    assert mt.column_unit("e1_rms", ctx) == "1"  # the numerical example is dimensionless
    ctx = mt.scenario_context(load_scenario("eha-tracking").data)
    assert mt.column_unit("e1_rms", ctx) == "m"  # not "1" / "(-)"
    assert mt.column_unit("e1_band_lo", ctx) == "m" == mt.column_unit("e1_band_abs", ctx)
    assert mt.column_unit("u_tv_per_s", ctx) == "V/s"
    assert mt.column_unit("d1_error_band_hi", ctx) == "m/s^2"
    for k in ESTIMATION_KEYS:
        assert mt.column_unit(k if k != "est_noise_band" else k + "_lo", ctx) in ("s", "m/s^2")
    with pytest.raises(KeyError, match="metric table"):
        mt.column_unit("x1_banana", ctx)  # no rule: no guess
    with pytest.raises(KeyError):
        mt.column_unit("sign_agreement_lo", ctx)  # a value has no _lo column


def test_unit_algebra():
    assert mt.times_seconds("m/s^2", 1) == "m/s" and mt.times_seconds("m", 2) == "m s^2"
    assert mt.times_seconds("1", 1) == "s" and mt.times_seconds("s-1", 1) == "1" and mt.times_seconds("V", -1) == "V/s"
    assert mt.squared("m/s") == "m^2/s^2" and mt.squared("N m") == "(N m)^2" and mt.squared("1") == "1"


def test_the_study_report_and_plots_give_e1_rms_its_unit(tmp_path):
    from dobtsmc.analysis.study import load_study
    from dobtsmc.plotting.study import study_units

    study = load_study(
        {"name": "s", "base": "eha-tracking", "samples": 1, "controllers": ["dobtsmc"], "set": {"sim.t_end": 0.5}}
    ).prepared()
    units = study_units(study)
    assert units["e1_rms"] == "m" and units["e1_band_lo"] == "m" and units["u_energy"] == "V^2 s"
