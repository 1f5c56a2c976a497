"""Everyday use: honest metrics and figures, small fast outputs."""

import math
import os

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics, explain_metrics, settle_time
from dobtsmc.errors import ConfigError


# --------------------------------------------------------------------------- item 11: metrics.settle_dwell
def test_settle_needs_a_dwell_in_the_band():
    t = np.arange(0.0, 10.0 + 1e-9, 1e-3)
    x = 5.0 * np.cos(2 * np.pi * t)  # never settles ...
    x[t >= 9.98] = 0.0  # ... but is in the band for the last 20 ms (the EHA's ESOSMC once did)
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


# --------------------------------------------------------------------------- item 12: envelopes keep the end
def test_envelope_draws_the_first_and_the_last_sample():
    from dobtsmc.plotting import envelope

    t = np.arange(10001) * 1e-3  # a 10 s EHA run at 1 ms: 10001 % 600 = 401 samples past the last bin
    y = np.sin(3 * t)
    y[-3] = 7.0  # a peak in the tail
    ts, ys = envelope(t, y, nmax=600)
    assert ts[0] == t[0] and ts[-1] == t[-1] and ys[-1] == y[-1]
    assert ys.max() == 7.0 and ys.min() == y.min()
    assert np.all(np.diff(ts) >= 0) and ts.size <= 2 * 600 + 4


# --------------------------------------------------------------------------- item 13: readable figures
@pytest.fixture(scope="module")
def three_runs():
    sc = load_scenario("numerical", ["sim.t_end=1.0"])
    return {c: simulate(sc, c) for c in ("tsmc", "esosmc", "dobtsmc")}


def test_sigma_is_one_lane_per_controller(three_runs, tmp_path):
    from dobtsmc.plotting import COLORS, comparison_figure, comparison_panels, draw_comparison
    from dobtsmc.plotting.comparison import panel_layout

    panels = comparison_panels(three_runs)
    layout = panel_layout(panels)
    assert layout == (1, 1, 1, 3, 1)
    fig, axes = comparison_figure(layout)
    draw_comparison(panels, str(tmp_path / "c.png"), (fig, axes))
    sigma_axes = axes[3:6]
    from matplotlib.colors import to_hex

    for ax, c in zip(sigma_axes, ("tsmc", "esosmc", "dobtsmc")):  # nothing drawn over another's trace
        assert [to_hex(ln.get_color()) for ln in ax.get_lines()] == [to_hex(COLORS[c])]
        assert "sigma" in ax.get_ylabel()
    assert all(ax.get_ylabel() for ax in axes)


def test_study_plots_label_both_axes_with_units(tmp_path, monkeypatch):
    import matplotlib.figure

    from dobtsmc.analysis.study import run_study

    seen = []
    real = matplotlib.figure.Figure.savefig

    def spy(fig, path, *a, **k):
        seen.append(
            (os.path.basename(str(path)), [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes if ax.get_visible()])
        )
        return real(fig, path, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    study = {
        "name": "units",
        "base": "eha",
        "seed": 1,
        "samples": 2,
        "controllers": ["dobtsmc"],
        "set": {"sim.t_end": 0.5},
        "random": [{"key": "plant.x0", "index": 0, "distribution": "uniform", "low": 0.04, "high": 0.05}],
        "metrics": {"keep": ["settle_time_s", "x1_band", "u_tv_per_s", "d1_error_band"]},
    }
    run_study(study, str(tmp_path / "s"), workers=1, progress=False)
    dist = {name: labels[0] for name, labels in seen if name.startswith("dist_")}
    assert dist["dist_x1_band_lo.png"] == ("controller", "x1_band_lo (m)")
    assert dist["dist_u_tv_per_s.png"][1] == "u_tv_per_s (V/s)"
    assert dist["dist_d1_error_band_hi.png"][1] == "d1_error_band_hi (m/s^2)"
    vs = [labels for name, labels in seen if name.startswith("vs_")]
    assert vs and all(x and y.endswith(")") for labels in vs for x, y in labels)
