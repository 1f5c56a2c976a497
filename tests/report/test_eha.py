"""Section 4.2 of the paper (EHA, eqs. 42-51, Table 4, Figs. 8-13): the built-in
scenario ``eha`` and the claims ``eha.*`` of claims.toml.

Tolerances.  The paper's values are read off figures and depend on settings it does
not give (T, switching gain, ESO gains, x0, noise realisation).  A quantitative claim
counts as reproduced when our value is within a factor 2 of the paper's
(``report.eha.TOL_FACTOR``).  The claims are checked on the deployable default (the
built-in scenario in the deployed mode, ``sim.observer = "discrete"`` as the step API, C and
FMU run it: Remark-3 sign over a lag, +-10 V actuator limit), which the report's verdicts
use, on the same in the continuous mode (the scenario's default, the paper's Simulink
block) and on the idealised reference (exact sign, no limit, the common gain).  Why 2: the
noise seed moves our bands from their middle by less than that (checked below: every seed
within a factor 1.5 of the seeds' geometric middle), while the readings the paper leaves
open move them by 10x and more (printed alpha order, Remark-3 sign), so the factor
separates "same" from "different".
Claims our reproduction does not support are asserted as *not reproduced*, with the
reason checked where it can be (e.g. the DOB error is the pressure noise).

Runtime: one compile of the EHA engine (cached across runs), then each 30-s run takes
~30 ms; the whole file runs in a few seconds after the compile.
"""

import math
import os
from fractions import Fraction

import numpy as np
import pytest

import where  # tests/where.py: the tests folder and the repository

from dobtsmc import load_scenario, simulate
from dobtsmc.cli import main
from dobtsmc.controllers.spec import alpha_eq37
from dobtsmc.plants import eha
from dobtsmc.report.claims import paper_claims
from dobtsmc.report.eha import (
    DEPLOYED_SETS,
    FIGURES,
    MODES,
    PAPER_C,
    PRINTED_ALPHA,
    TOL_FACTOR,
    idealised_sets,
    reproduce_eha,
    stats,
)

CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")
DEPLOYED = list(DEPLOYED_SETS)  # the deployable default: the built-in eha in the deployed (discrete) mode


def within(obtained, paper, factor=TOL_FACTOR):
    r = obtained / paper
    return 1.0 / factor <= r <= factor


def _runs(sets=()):
    sc = load_scenario("eha", list(sets))
    res = {c: simulate(sc, c) for c in CONTROLLERS}
    return sc, res, {c: stats(r) for c, r in res.items()}


@pytest.fixture(scope="module", params=MODES)
def runs(request):
    # every claim below holds on the deployable default, in the continuous mode and on the idealised reference
    sets = {"deployable": DEPLOYED, "continuous": [], "idealised": idealised_sets(load_scenario("eha"))}
    return _runs(sets[request.param])


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("eha_report")
    msgs = []
    # on a pool of 2: the queued runs (e.g. the continuous mode's) come back from worker processes, and
    # test_report_verdicts_use_the_deployable_default compares them with runs made here, to 1e-12
    rep = reproduce_eha(str(out), progress=msgs.append, workers=2)
    rep["_msgs"] = msgs
    rep["_dir"] = str(out)
    return rep


def _alt(sets, controller, mode=DEPLOYED):
    """One run of the deployable default (``mode=[]``: the built-in scenario's continuous mode) with ``sets``."""
    return stats(simulate(load_scenario("eha", list(mode) + list(sets)), controller))


def _mode_of(sc):
    """Which of MODES a resolved scenario is."""
    if sc.specs["dobtsmc"].sign == "exact":
        return "idealised"
    return "deployable" if sc.data["sim"]["observer"] == "discrete" else "continuous"


@pytest.fixture(scope="module")
def seed_runs():
    # DOBTSMC over noise seeds 0-9 in both observer modes: mode -> [stats per seed]
    return {
        mode: [_alt([f"noise.seed={k}"], "dobtsmc", sets) for k in range(10)]
        for mode, sets in (("deployable", DEPLOYED), ("continuous", []))
    }


# ----------------------------------------------------------------------------- the scenario is the paper's
def test_scenario_holds_the_papers_values():
    sc = load_scenario("eha")
    d = sc.data
    assert sc.plant.model_id == "eha-v1" and sc.dt == 1e-3
    assert d["controller"]["c"] == [315.6, 500.0, 270.0]
    # eq. (37) with n = 3, alpha = 1/3 (the default order), not the printed one
    assert np.allclose(d["controller"]["alpha"], [float(a) for a in alpha_eq37(Fraction(1, 3), 3)])
    assert np.allclose(PRINTED_ALPHA, d["controller"]["alpha"][::-1])
    dob = d["observer"]["dob"]
    assert dob["L"] == 500.0 and dob["lambda"] == [30.0, 65.0, 7.5, 5.5] and dob["mu"] == [6.0, 13.0, 1.5, 1.1]
    assert d["plant"]["mismatched_channels"] == [2]
    assert [d["plant"]["nominal"][k] for k in eha.PARAM_NAMES] == pytest.approx(list(eha.NOMINAL), rel=1e-12)
    assert np.allclose(sc.pn, eha.NOMINAL) and np.allclose(sc.p, eha.NOMINAL + eha.VARIANCE)  # "listed"
    # Section 4.2's disturbances, transcribed from the paper
    assert {k: d["disturbance"][k] for k in ("delta2", "delta31", "delta32")} == {
        "delta2": "-1000*(0.2 + 0.5*x1 + x2 + sin(t))",
        "delta31": "-1000*(0.1 + 3*x2 + sin(t))",
        "delta32": "500*(0.2 + x2 + 2*sin(t))",
    }
    assert d["noise"]["level"] == [0.0005, 0.0, 3500.0, 3500.0] and d["noise"]["kind"] == "std"
    assert sc.x0[0] == 0.05 and sc.x0[2] < sc.x0[3]


def test_default_uses_only_measured_signals_and_idealised_is_the_former_default():
    sc = load_scenario("eha")
    assert sc.data["sim"]["observer"] == "continuous"  # the scenario's default stays the paper's Simulink block
    assert load_scenario("eha", DEPLOYED).data["sim"]["observer"] == "discrete"  # what the report judges
    assert all(sc.specs[c].sign != "exact" for c in CONTROLLERS)  # no true x3' in the default
    assert all(sc.specs[c].u_limit == 10.0 for c in CONTROLLERS)
    ideal = load_scenario("eha", idealised_sets(sc))
    for c in CONTROLLERS:  # the former default: exact sigma of eq. (49), no limit, one gain for all
        spec = ideal.specs[c]
        assert (spec.sign, spec.u_limit, spec.gain) == ("exact", 0.0, 30000.0)


def test_deployable_dobtsmc_meets_the_papers_figures_for_every_noise_seed(seed_runs):
    # the paper's figures, 15-30 s, at every noise seed 0-9: x1 <= 0.3 mm (Fig. 8), x2 <= 2.3 mm/s (Fig. 9),
    # u <= 0.3 V (Fig. 11) in the deployed mode; the continuous mode (where the
    # first EHA study set it) also meets its tighter x1 <= 0.1 mm, which the deployed mode misses at its worst seed (0.114 mm)
    for s in seed_runs["deployable"]:
        assert s["x1_hw"] <= 0.3e-3 and s["x2_hw"] <= 2.3e-3 and s["u_hw"] <= 0.3
    for s in seed_runs["continuous"]:
        assert s["x1_hw"] <= 0.1e-3 and s["x2_hw"] <= 2.3e-3 and s["u_hw"] <= 0.3


def test_both_modes_match_the_outside_measurement(seed_runs):
    # shared/notes/estimation-notes.md, measured outside the project with the same law:
    # max |x1| over 15-30 s, median / worst of noise seeds 0-9: discrete (deployed) 0.076 / 0.114 mm,
    # continuous 0.0715 / 0.084 mm.  5 %: the project reproduces them to three figures; the margin is
    # for the last bits of libm on another machine, which a sliding loop amplifies over 15 s
    for mode, (med, worst) in {"deployable": (0.076e-3, 0.114e-3), "continuous": (0.0715e-3, 0.084e-3)}.items():
        hw = [s["x1_hw"] for s in seed_runs[mode]]
        assert float(np.median(hw)) == pytest.approx(med, rel=0.05), mode
        assert max(hw) == pytest.approx(worst, rel=0.05), mode


def test_actuator_limit_holds_and_dobtsmc_stays_clear_of_it():
    sc = load_scenario("eha")
    for c in CONTROLLERS:
        assert np.abs(simulate(sc, c)["u"]).max() <= sc.specs[c].u_limit * (1 + 1e-12)
    assert stats(simulate(sc, "dobtsmc"))["u_peak"] < 0.5 * sc.specs["dobtsmc"].u_limit


# ----------------------------------------------------------------------------- Fig. 8
def test_tsmc_fails_into_the_stroke(runs):
    # eha.tsmc_fails: without an estimate of d1 the position is driven into the end stops
    _, res, s = runs
    assert s["tsmc"]["x_max"] >= eha.STROKE - 1e-9
    assert s["tsmc"]["x1_hw"] >= 0.05  # ends farther out than it started (x0 = 50 mm)


def test_dobtsmc_band_is_tighter_than_the_paper(runs):
    # eha.band.dobtsmc: NOT reproduced as a value -- ours is > 2x tighter than +-0.3 mm
    # (about +-0.05 mm).  What the paper argues from it is supported: at least the paper's
    # precision, and at least 10x better than ESOSMC.
    _, _, s = runs
    hw = s["dobtsmc"]["x1_hw"]
    assert hw < 0.3e-3 / TOL_FACTOR
    assert s["esosmc"]["x1_hw"] / hw >= 10.0


def test_esosmc_band_retuned_and_paper_c(runs):
    # eha.band.esosmc: reproduced (factor 2 of +-3.5 mm) with the retuned surface; with the
    # paper's c the linear surface fails (static gain c3/c1 = 0.86 m per m/s^2 of ESO error)
    _, _, s = runs
    assert within(s["esosmc"]["x1_hw"], 3.5e-3)
    paper_c = _alt([f"controller.esosmc.c={PAPER_C}"], "esosmc")
    assert paper_c["diverged"] or paper_c["x1_hw"] > 0.05


def test_printed_alpha_order_does_not_converge():
    # the printed [1/3, 1/5, 1/7] keeps x1 tens of mm away from 0 (Fig. 8 shows convergence)
    s = _alt([f"controller.alpha={PRINTED_ALPHA}"], "dobtsmc")
    assert s["x1_band"][0] > 0.01


# ----------------------------------------------------------------------------- Figs. 9, 11
def test_velocity_bands(runs):
    # eha.vel.dobtsmc (+-2.3 mm/s), eha.vel.esosmc (+-5 mm/s, larger transient peak): reproduced
    _, _, s = runs
    assert within(s["dobtsmc"]["x2_hw"], 2.3e-3)
    assert within(s["esosmc"]["x2_hw"], 5e-3)
    assert s["esosmc"]["x2_peak"] > s["dobtsmc"]["x2_peak"]


def test_control_voltage_bands(runs):
    # eha.u.esosmc (+-0.5 V, larger transient peak), eha.u.dobtsmc (+-0.3 V): reproduced
    _, _, s = runs
    assert within(s["esosmc"]["u_hw"], 0.5)
    assert within(s["dobtsmc"]["u_hw"], 0.3)
    assert s["esosmc"]["u_peak"] > s["dobtsmc"]["u_peak"]


# ----------------------------------------------------------------------------- Fig. 10
def test_x3_mirrors_d1(runs):
    # eha.x3_mirrors_d1: x2' = x3 + d1 with x2 ~ 0 forces x3 = -d1
    _, _, s = runs
    for c in ("esosmc", "dobtsmc"):
        assert s[c]["corr_x3_d1"] < -0.9
        assert s[c]["mirror_resid"] < 0.1


# ----------------------------------------------------------------------------- Fig. 12
def test_dob_error_not_reproduced_because_of_pressure_noise(runs):
    # eha.est_err.dob: NOT reproduced -- ~+-1.8 m/s^2 (continuous), ~+-2.6 (deployed) instead of +-0.6 at
    # the stated noise (3500 Pa as a standard deviation puts 0.88 m/s^2 of noise on x3 each sample).  The
    # reason is checked in the paper's setting (continuous observer): without pressure noise the DOB error
    # is < 0.1 m/s^2.  Deployed, the forward-Euler update alone (no noise at all) stays below the paper's 0.6.
    _, _, s = runs
    assert s["dobtsmc"]["err_hw"] > 0.6 * TOL_FACTOR
    quiet = _alt(["noise.level=[0.0005, 0.0, 0.0, 0.0]"], "dobtsmc", mode=[])
    assert quiet["err_hw"] < 0.1
    assert _alt(["noise.level=[0.0, 0.0, 0.0, 0.0]"], "dobtsmc")["err_hw"] < 0.6


def test_eso_error(runs):
    # eha.est_err.eso: reproduced (factor 2 of +-1.2 m/s^2) with our ESO gains
    _, _, s = runs
    assert within(s["esosmc"]["err_hw"], 1.2)


# ----------------------------------------------------------------------------- Fig. 13, limits
def test_pressures_ordered_and_within_relief(runs):
    # eha.pressures: P1 < P2 at every sample and both in [0, 150 bar]
    _, res, s = runs
    for c in ("esosmc", "dobtsmc"):
        assert s[c]["p1_below_p2"]
    for c in CONTROLLERS:
        for k in ("plant_P1", "plant_P2"):
            assert res[c][k].min() >= 0.0 and res[c][k].max() <= 150e5


def test_stroke_respected(runs):
    _, res, _ = runs
    for c in CONTROLLERS:
        assert np.abs(res[c]["plant_x"]).max() <= eha.STROKE + 1e-12


def test_noise_seed_moves_bands_less_than_the_tolerance(seed_runs):
    # justifies the factor 2: seeds 0-4 move each band from the seeds' geometric middle by less than the
    # factor.  ESOSMC (both modes) and the continuous DOBTSMC span less than the factor itself; the deployed
    # DOBTSMC, whose Remark-3 sign and discrete DOB carry the noise, spans up to ~2.1 between its extreme
    # seeds (each seed within ~1.5 of the middle), and its verdict is the same at every seed: far tighter
    # than the paper's +-0.3 mm (ratio < 1/2)
    for mode in ([], DEPLOYED):
        hws = [_alt([f"noise.seed={k}"], "esosmc", mode)["x1_hw"] for k in range(5)]
        assert max(hws) / min(hws) < TOL_FACTOR
    cont = [s["x1_hw"] for s in seed_runs["continuous"][:5]]
    assert max(cont) / min(cont) < TOL_FACTOR
    dep = [s["x1_hw"] for s in seed_runs["deployable"][:5]]
    assert math.sqrt(max(dep) / min(dep)) < 1.5 < TOL_FACTOR
    assert all(h < 0.3e-3 / TOL_FACTOR for h in dep)
    ideal = [_alt(idealised_sets(load_scenario("eha")) + [f"noise.seed={k}"], "dobtsmc")["x1_hw"] for k in range(3)]
    assert max(ideal) / min(ideal) < 1.3  # the exact sign: < 30 %


# ----------------------------------------------------------------------------- the report
EXPECTED = {
    "eha.tsmc_fails": "reproduced",
    "eha.band.esosmc": "reproduced",
    "eha.band.dobtsmc": "not reproduced",
    "eha.vel.dobtsmc": "reproduced",
    "eha.vel.esosmc": "reproduced",
    "eha.x3_mirrors_d1": "reproduced",
    "eha.u.esosmc": "reproduced",
    "eha.u.dobtsmc": "reproduced",
    "eha.est_err.dob": "not reproduced",
    "eha.est_err.eso": "reproduced",
    "eha.pressures": "reproduced",
}


@pytest.mark.slow
def test_report_covers_every_claim(report):
    ids = [c["id"] for c in paper_claims()["claim"] if c["id"].startswith("eha.")]
    got = [c["id"] for c in report["claims"]]
    assert sorted(got) == sorted(ids) and len(got) == len(set(got))
    assert set(ids) == set(EXPECTED)
    for c in report["claims"]:
        assert set(c) >= {"id", "paper", "obtained", "verdict", "note"}
        assert c["verdict"] == EXPECTED[c["id"]], (c["id"], c["obtained"], c["note"])
        assert c["note"] and c["obtained"] not in ("", None)
    notes = {c["id"]: c["note"] for c in report["claims"]}
    assert "Printed alpha order" in notes["eha.band.dobtsmc"]
    for c in report["claims"]:  # the three values side by side; the verdict is the deployable default's
        assert c["obtained"].startswith("deployable: ")
        assert " | continuous: " in c["obtained"] and " | idealised: " in c["obtained"]
        assert c["values"]["verdict_uses"] == "deployable"
        assert c["values"]["continuous_verdict"] == EXPECTED[c["id"]]
        assert c["values"]["idealised_verdict"] == EXPECTED[c["id"]]
        assert all(c["values"][f"{mode}_value"] for mode in MODES)  # claims.json's field per mode
    summary = " ".join(report["summary"])
    assert "verdict uses the deployable default" in summary and "--set sim.observer=discrete" in summary


@pytest.mark.slow
def test_the_eha_written_as_physics_gives_the_same_claims(report, tmp_path):
    """Section 4.2 on docs/examples/eha_physical.toml (eqs. 42-45 as a physical plant file, its chain form derived):
    every claim's verdict in the three modes is the built-in's, and every ratio behind a factor-2 verdict agrees to
    1e-9 relative (the two plant modules differ only in the order of their floating-point operations; measured:
    6e-13)."""
    physical = os.path.join(where.ROOT, "docs", "examples", "eha_physical.toml")
    rep = reproduce_eha(str(tmp_path / "physical"), workers=2, scenario=physical)
    built = {c["id"]: c for c in report["claims"]}
    assert sorted(c["id"] for c in rep["claims"]) == sorted(built)
    for c in rep["claims"]:
        b = built[c["id"]]
        assert c["verdict"] == b["verdict"] == EXPECTED[c["id"]], c["id"]
        for mode in ("continuous", "idealised"):
            assert c["values"][f"{mode}_verdict"] == b["values"][f"{mode}_verdict"], (c["id"], mode)
        for key, value in b["values"].items():
            if key.endswith("_ratio"):
                assert c["values"][key] == pytest.approx(value, rel=1e-9), (c["id"], key)


def test_report_verdicts_use_the_deployable_default(report, runs):
    # the ratio behind each factor-2 verdict is that of the run (deployable or idealised) it names
    sc, _, s = runs
    kind = f"{_mode_of(sc)}_ratio"
    vals = {c["id"]: c["values"] for c in report["claims"]}
    assert vals["eha.band.dobtsmc"][kind] * 0.3e-3 == pytest.approx(s["dobtsmc"]["x1_hw"], rel=1e-12)
    assert vals["eha.band.esosmc"][kind] * 3.5e-3 == pytest.approx(s["esosmc"]["x1_hw"], rel=1e-12)
    assert vals["eha.u.dobtsmc"][kind] * 0.3 == pytest.approx(s["dobtsmc"]["u_hw"], rel=1e-12)
    assert all(isinstance(s, str) and s for s in report["choices"]) and len(report["choices"]) >= 8
    assert report["_msgs"]


@pytest.mark.slow
def test_report_writes_the_figures(report):
    assert report["figures"] == list(FIGURES)  # file names inside out_dir
    for name in report["figures"]:
        p = os.path.join(report["_dir"], name)
        assert os.path.getsize(p) > 10_000
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_report_alternatives(report):
    n = report["numbers"]
    # the paper's Remark 3 (tau = Ts) under the pressure noise: about 10x wider than the idealised
    # reference and outside the paper's +-0.3 mm; the lag of the deployable default brings it back
    assert n["remark3_tau_ts"]["dobtsmc"]["x1_hw"] > 5 * n["idealised"]["dobtsmc"]["x1_hw"]
    assert n["remark3_tau_ts"]["dobtsmc"]["x1_hw"] > 0.3e-3 > n["deployable"]["dobtsmc"]["x1_hw"]
    assert 0.3e-3 > n["continuous"]["dobtsmc"]["x1_hw"]
    # the noise readings that explain the paper's figures are in its setting (continuous): without pressure
    # noise the DOB error is far below the paper's 0.6 m/s^2, with 1000 Pa it is near it (within the factor)
    assert n["position_noise_only"]["dobtsmc"]["err_hw"] < 0.1
    assert 0.6 / TOL_FACTOR < n["pressure_noise_1000"]["err_hw"] < 0.6 * TOL_FACTOR
    # the +5 % variances of Table 4 are proportional: the listed plant differs from the nominal
    # one by less than the noise seeds move the band
    lo, hi = n["seed_spread_x1"]["dobtsmc"]
    assert abs(n["variation_nominal"]["x1_hw"] - n["deployable"]["dobtsmc"]["x1_hw"]) < hi - lo
    assert not math.isnan(n["deployable"]["dobtsmc"]["settle_s"])
    # the +-10 V limit: DOBTSMC never reaches it, so removing it changes nothing
    assert n["no_limit"]["dobtsmc"]["x1_hw"] == n["deployable"]["dobtsmc"]["x1_hw"]


# ----------------------------------------------------------------------------- bad input via the CLI
@pytest.mark.parametrize(
    "setting, key",
    [
        ("plant.nominal.m=-1", "plant.nominal.m"),
        ("plant.x0=[0.05, 0.0, 2.0e6, 1.6e7]", "plant.x0"),  # P2 above the 150-bar relief valve
        ("plant.x0=[0.05, 0.0, -1.0, 3.0e6]", "plant.x0"),  # negative pressure
        ("plant.x0=[0.05, 0.0, 2.0e6]", "plant.x0"),  # wrong length
    ],
)
def test_cli_rejects_bad_eha_input(tmp_path, capsys, setting, key):
    out = tmp_path / "out"
    rc = main(["simulate", "eha", "--set", setting, "--out", str(out), "--no-plots"])
    assert rc == 2
    assert not out.exists()
    assert key in capsys.readouterr().err
