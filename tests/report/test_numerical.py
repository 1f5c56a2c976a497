"""Section 4.1 of the paper (eq. 38, Figs. 1-5) against our reproduction.

Paper values are read off the text (claims.toml ids in brackets).  Tolerances:
settle times are quoted to 0.1 s ("about 3.4 s", "around 1.8 s"), so we allow
+-0.1 s (the rounding plus half a grid cell of the figure).  Bands quoted as
"about X" get +-25 %: they are read off plots with one significant digit.  Bands
the paper gives as an interval ([-2.5e-8, 1.5e-8], [-0.005, 0.005]) must contain ours.
"""

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics


@pytest.fixture(scope="module")
def runs(numerical_runs):
    sc, res = numerical_runs
    return res, {k: compute_metrics(r) for k, r in res.items()}


def after(res, t0=10.0):
    return res.t >= t0


def test_settle_times(runs):  # num.settle.esosmc, num.settle.tsmc_dobtsmc
    _, m = runs
    assert m["esosmc"]["settle_time_s"] == pytest.approx(3.4, abs=0.1)
    assert m["tsmc"]["settle_time_s"] == pytest.approx(1.8, abs=0.1)
    assert m["dobtsmc"]["settle_time_s"] == pytest.approx(1.8, abs=0.1)


def test_nominal_preservation_remark4(runs):  # num.nominal_preservation
    # With z1(0) = x1(0), z2(0) = z3(0) = 0 and no mismatched disturbance the observer
    # error stays exactly 0 (Remark 4), so DOBTSMC *is* TSMC: identical to the last bit.
    res, _ = runs
    before = res["tsmc"].t < 5.0
    for sig in ("x1", "x2", "u", "un", "v"):
        assert np.array_equal(res["tsmc"][sig][before], res["dobtsmc"][sig][before]), sig
    # ... and they part once d1 switches on
    assert np.abs(res["tsmc"]["x1"] - res["dobtsmc"]["x1"]).max() > 0.1


def test_tsmc_fails(runs):  # num.tsmc_fails
    # eq. (14): TSMC cannot reject d1.  "Fails" = x1 leaves the 0.01 mark by far
    # (more than 10x the band the other two keep) and does not return.
    res, m = runs
    assert m["tsmc"]["x1_peak"] > 0.1
    assert m["tsmc"]["x1_peak"] > 10 * m["esosmc"]["x1_peak"]


def test_esosmc_band(runs):  # num.band.esosmc: "about 0.08"
    _, m = runs
    lo, hi = m["esosmc"]["x1_band"]
    assert max(-lo, hi) == pytest.approx(0.08, rel=0.25)


def test_dobtsmc_band(runs):  # num.band.dobtsmc: within [-2.5e-8, 1.5e-8]
    _, m = runs
    lo, hi = m["dobtsmc"]["x1_band"]
    assert -2.5e-8 <= lo < 0 < hi <= 1.5e-8


def test_x2_mirrors_d1(runs):  # num.x2_mirrors_d1, eq. (41)
    res, _ = runs
    r = res["dobtsmc"]
    m = after(r)
    assert np.abs(r["x2"][m] + r["d1"][m]).max() < 1e-3 * np.abs(r["d1"][m]).max()
    assert np.corrcoef(r["x2"][m], r["d1"][m])[0, 1] < -0.999


def test_control_smooth_switching_term_chatters(runs):  # num.control_smooth
    # v = -3 sgn(sigma) switches between +-3 at the sampling rate; its filtered u_n is
    # smooth: its total variation is orders of magnitude below v's.
    res, _ = runs
    for k in ("esosmc", "dobtsmc"):
        r = res[k]
        m = after(r)
        tv_v = np.abs(np.diff(r["v"][m])).sum()
        tv_un = np.abs(np.diff(r["un"][m])).sum()
        assert tv_v > 1000 * tv_un, k
        assert set(np.unique(r["v"][m])) <= {-3.0, 0.0, 3.0}
    # "the same magnitude of peaking at t = 5 s": |u| peaks within 25 % of each other
    w = (res["esosmc"].t >= 5) & (res["esosmc"].t <= 6)
    pe = np.abs(res["esosmc"]["u"][w]).max()
    pd = np.abs(res["dobtsmc"]["u"][w]).max()
    assert pe == pytest.approx(pd, rel=0.25)


def test_estimation_errors(runs):  # num.est_err.eso ("about 0.1"), num.est_err.dob ("about +-5e-7")
    _, m = runs
    lo, hi = m["esosmc"]["d1_error_band"]
    assert max(-lo, hi) == pytest.approx(0.1, rel=0.25)
    lo, hi = m["dobtsmc"]["d1_error_band"]
    assert max(-lo, hi) == pytest.approx(5e-7, rel=0.25)


def test_sigma_band(runs):  # num.sigma_band: inside [-0.005, 0.005]
    _, m = runs
    lo, hi = m["dobtsmc"]["sigma_band"]
    assert -0.005 <= lo and hi <= 0.005


def test_dob_error_falls_as_dt_squared():
    # Levant's differentiator with sampling step tau has |z2 - d1| = O(L tau^2) for the
    # first derivative of a 2nd-order differentiator; fit the log-log slope.
    dts = np.array([4e-4, 2e-4, 1e-4])
    errs = []
    for dt in dts:
        r = simulate(load_scenario("numerical", [f"sim.dt={dt}", "sim.t_end=12"]), "dobtsmc")
        m = r.t >= 8
        errs.append(np.abs(r["d1_hat"][m] - r["d1"][m]).max())
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.3)
