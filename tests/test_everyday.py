"""Everyday use (issue 20, items 11-14 and 21): honest metrics and figures, small fast outputs."""

import math

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics, explain_metrics, settle_time
from dobtsmc.errors import ConfigError


# --------------------------------------------------------------------------- item 11: metrics.settle_dwell
def test_settle_needs_a_dwell_in_the_band():
    t = np.arange(0.0, 10.0 + 1e-9, 1e-3)
    x = 5.0 * np.cos(2 * np.pi * t)  # never settles ...
    x[t >= 9.98] = 0.0  # ... but is in the band for the last 20 ms (the EHA's ESOSMC of issue 20)
    assert settle_time(t, x, 0.5, 10.0) == pytest.approx(9.98)  # no dwell: the old answer
    assert math.isnan(settle_time(t, x, 0.5, 10.0, dwell=1.0))
    y = np.where(t < 4.0, 1.0, 0.0)
    assert settle_time(t, y, 0.5, 10.0, dwell=1.0) == pytest.approx(4.0)  # 6 s in the band
    assert settle_time(t, y, 0.5, 5.0, dwell=1.0) == pytest.approx(4.0)  # exactly the dwell: settled
    assert math.isnan(settle_time(t, y, 0.5, 4.5, dwell=1.0))


def test_numerical_settle_times_stay():
    # the paper's numerical example (Sec. 4.1): settle times 3.448 s (ESOSMC) and 1.790 s (TSMC, DOBTSMC),
    # checked until d1's switch-on at 5 s (the paper quotes 3 decimals: +-5e-4), stay with the 1 s dwell
    sc = load_scenario("numerical")
    assert sc.data["metrics"]["settle_dwell"] == 1.0
    got = {c: compute_metrics(simulate(sc, c))["settle_time_s"] for c in ("esosmc", "tsmc", "dobtsmc")}
    assert got["esosmc"] == pytest.approx(3.448, abs=5e-4)
    assert got["tsmc"] == pytest.approx(1.790, abs=5e-4) and got["dobtsmc"] == pytest.approx(1.790, abs=5e-4)


def test_eha_esosmc_oscillation_is_not_a_settle_time():
    sc = load_scenario("eha")
    res = simulate(sc, "esosmc")
    m = compute_metrics(res)
    assert math.isnan(m["settle_time_s"])  # +-4.7 mm against a 0.5 mm band: in it only for the last 16 ms
    (note,) = [n for n in explain_metrics(res, m) if n.startswith("settle_time_s")]
    assert "metrics.settle_dwell = 1 s" in note and "29.98" in note
    assert compute_metrics(simulate(sc, "dobtsmc"))["settle_time_s"] == pytest.approx(8.45, abs=0.01)


def test_settle_dwell_is_checked():
    with pytest.raises(ConfigError, match="metrics.settle_dwell"):
        load_scenario("numerical", ["metrics.settle_dwell=-1"])
    assert load_scenario("numerical", ["metrics.settle_dwell=0"]).data["metrics"]["settle_dwell"] == 0
