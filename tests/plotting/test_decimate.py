"""dobtsmc.plotting.decimate: equal-width bins in time over the whole run, the first and last samples kept,
no extreme lost anywhere (the end of the run included); every PNG draws through it."""

from __future__ import annotations

import numpy as np
import pytest

from dobtsmc.plotting import decimate, envelope

N, NMAX = 8001, 3000  # 8 s at 1 ms: 8001 is not a multiple of 3000 (the old envelope squeezed the last 2 s)


def _series():
    t = np.linspace(0.0, 8.0, N)
    return t, 1e-3 * np.sin(40.0 * t)  # oscillates at 1e-3 to the end


def test_at_most_nmax_plus_two_points_from_the_first_to_the_last_sample():
    t, y = _series()
    tt, lo, hi = decimate(t, y, NMAX)
    assert tt.size == lo.size == hi.size <= NMAX + 2
    assert tt[0] == t[0] and tt[-1] == t[-1]  # the samples themselves
    assert lo[0] == hi[0] == y[0] and lo[-1] == hi[-1] == y[-1]
    assert np.all(lo <= hi)


def test_the_bins_have_equal_width_in_time_to_the_end():
    t, y = _series()
    tt, lo, hi = decimate(t, y, NMAX)
    w = (t[-1] - t[0]) / NMAX
    centres = tt[1:-1]
    assert centres.size == NMAX  # every bin holds samples (1 ms < w = 2.67 ms)
    assert np.allclose(np.diff(centres), w, rtol=0, atol=1e-12)
    assert centres[0] == pytest.approx(t[0] + w / 2) and centres[-1] == pytest.approx(t[-1] - w / 2)
    # the last 2 s oscillate as the first: bands of the same width (nothing flattened at the end)
    width = hi[1:-1] - lo[1:-1]
    assert width[-750:].max() == pytest.approx(width[:750].max(), rel=0.05)
    # each bin's min and max are those of the samples whose time falls in it (computed here independently)
    for i in (0, 1, 1499, NMAX - 2, NMAX - 1):
        inside = (t >= t[0] + i * w) & ((t < t[0] + (i + 1) * w) | (i == NMAX - 1))
        assert lo[1 + i] == y[inside].min() and hi[1 + i] == y[inside].max()


@pytest.mark.parametrize("where", [0, 1, 2500, 4000, N - 3, N - 2, N - 1])
def test_a_one_sample_spike_anywhere_survives(where):
    t, y = _series()
    y[where] = 7.0
    tt, lo, hi = decimate(t, y, NMAX)
    (k,) = np.flatnonzero(hi == 7.0)[-1:]
    assert abs(tt[k] - t[where]) <= 0.5 * (t[-1] - t[0]) / NMAX + 1e-12  # in the bin that holds it
    y[where] = -7.0
    assert decimate(t, y, NMAX)[1].min() == -7.0
    x, yy = envelope(t, y, 600)  # the PNGs' line through the same bins
    assert yy.min() == -7.0 and x[-1] == t[-1] and x[0] == t[0]


def test_a_short_trace_is_returned_as_it_is_and_nan_is_ignored():
    t = np.arange(10.0)
    y = t**2
    tt, lo, hi = decimate(t, y, 8)
    assert np.array_equal(tt, t) and np.array_equal(lo, y) and np.array_equal(hi, y)
    y = np.ones(100)
    y[50] = np.nan
    _, lo, hi = decimate(np.arange(100.0), y, 10)
    assert np.all(lo == 1.0) and np.all(hi == 1.0)
    with pytest.raises(ValueError, match="nmax"):
        decimate(t, y[:10], 0)


def test_the_comparison_png_draws_the_end_of_the_run():
    from dobtsmc import load_scenario, simulate
    from dobtsmc.plotting import comparison_panels

    sc = load_scenario("eha", ["sim.t_end=8.0", "controller.run=['dobtsmc']"])
    res = simulate(sc, "dobtsmc")
    assert res.t.size == N
    for _title, _unit, _log, lines in comparison_panels({"dobtsmc": res}):
        for _name, ts, _ys in lines:
            assert ts[0] == res.t[0] and ts[-1] == res.t[-1]
            assert np.diff(ts).max() < 0.02  # no straight line over the end of the run (bins of 8 s / 600)


def test_a_diverged_trace_near_the_float_limit_is_drawn_without_numpy_warnings():
    # a run that diverged to 1e300 (simulate's default plots and report.html): float32 levels are inf and the
    # bins' sums overflow, silently (the warnings were RuntimeWarning lines on the command's stderr)
    import warnings

    from dobtsmc.plotting.comparison import bin_means, envelope_order
    from dobtsmc.plotting.html.lod import is_solid, level_values

    t = np.linspace(0.0, 1.0, 20001)
    y = np.where(t < 0.5, -1.7e308, 1.7e308) * np.sin(40 * t) ** 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.isinf(level_values(t, y, 100)).any()
        is_solid(t, y)
        envelope_order(np.full(5, -1.7e308), np.full(5, 1.7e308))
        bin_means(t, y, 100)


def test_shared_bins_give_the_levels_each_trace_computes_alone():
    from dobtsmc.plotting.html import lod

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 20001)
    cache = {}
    for y in (np.sin(40 * t), np.sign(np.sin(900 * t)), rng.standard_normal(t.size)):  # line, density, band
        style = "density" if lod.is_sign(y) else ("band" if lod.is_solid(t, y) else "line")
        assert lod.is_solid(t, y, cache) == lod.is_solid(t, y)
        shared = lod.trace_levels(t, y, [1000, 4000, 16000, t.size], style, cache)
        alone = lod.trace_levels(t, y, [1000, 4000, 16000, t.size], style)
        assert [nb for nb, _ in shared] == [nb for nb, _ in alone]
        for (_, a), (_, b) in zip(shared, alone):
            np.testing.assert_array_equal(a, b)
    assert sorted(cache) == [1000, 4000, 16000]  # one set of bins per count for the three traces
