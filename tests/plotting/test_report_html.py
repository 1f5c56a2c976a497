"""report.html: the envelope decimation (no extreme dropped), the file budget, the units, the hook-ins.

The browser checks (zero requests, no console error, every figure drawn, zoom) are in
tests/plotting/test_report_html_browser.py.
"""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest

from dobtsmc.plotting.html import lod

bokeh = pytest.importorskip("bokeh", reason="the report extra (Bokeh) is not installed")

N = 200_001  # simulate numerical: 20 s at dt = 1e-4
DT = 1e-4


def _all_levels(n, n_traces=45, budget=3.5e6, full_rate=False):
    return lod.plan_levels(n, n_traces, budget, full_rate)


@pytest.mark.parametrize("where", [1, 73_457, 123_457, N - 2, N - 1])
def test_a_single_sample_spike_is_in_every_level_of_a_200001_sample_trace(where):
    rng = np.random.default_rng(where)
    y = 1e-6 * rng.standard_normal(N)  # micrometre chatter
    y[where] = 5.0
    t = DT * np.arange(N)
    levels = _all_levels(N)
    assert len(levels) >= 2 and levels[-1] < N  # decimated: the spike cannot survive by luck of a full-rate copy
    for nb in levels:
        x, v = lod.level_points(lod.level_values(t, y, nb), nb, N, 0.0, t[-1])
        hit = np.flatnonzero(v == np.float32(5.0))
        assert hit.size >= 1, nb
        w = t[-1] / nb  # bins of equal width in time: the spike's bin has its centre within w / 2 of it
        assert np.all(np.abs(x[hit] - t[where]) <= 0.5 * w + 1e-12), (nb, x[hit], t[where])
        assert x[0] == 0.0 and x[-1] == t[-1]  # the first and the last sample are drawn, at their own times


def test_every_bin_keeps_its_minimum_and_maximum():
    rng = np.random.default_rng(7)
    n = 10_007  # not a multiple of the bin count
    t = 0.25 + 1e-3 * np.arange(n)
    y = rng.standard_normal(n)
    y[[10, 500, 9_000]] = np.nan  # a NaN sample is skipped, not spread
    for nb in (1, 7, 1000, 3333):
        v = lod.level_values(t, y, nb)
        assert v.size == 2 * nb + 2 and v[0] == np.float32(y[0]) and v[-1] == np.float32(y[-1])
        pairs = v[1:-1].reshape(nb, 2)
        edges = t[0] + (t[-1] - t[0]) * np.arange(nb + 1) / nb  # bin i: edges[i] <= t < edges[i + 1], the last closed
        for i in range(nb):
            inside = (t >= edges[i]) & ((t < edges[i + 1]) | (i == nb - 1))
            seg = y[inside]
            assert {float(pairs[i].min()), float(pairs[i].max())} == {
                float(np.float32(np.nanmin(seg))),
                float(np.float32(np.nanmax(seg))),
            }, (nb, i)
    assert np.array_equal(lod.level_values(t, y, n), y.astype(np.float32), equal_nan=True)  # full rate: the trace


def test_the_levels_fit_the_budget_and_full_rate_is_one_flag_away():
    budget = 3.5e6
    for n, traces in ((N, 45), (N, 66), (30_001, 66), (2_001, 45)):
        levels = lod.plan_levels(n, traces, budget)
        cost = sum(lod.values_per_level(nb, n) for nb in levels) * traces * lod.BYTES_PER_VALUE
        assert cost <= budget or len(levels) == 1
        assert levels == sorted(levels) and all(b == a * lod.FACTOR for a, b in zip(levels, levels[1:]) if b < n)
        assert lod.plan_levels(n, traces, budget, full_rate=True)[-1] == n
    assert lod.plan_levels(1500, 3, 0.0) == [1500]  # short traces are stored as they are


def test_a_level_is_the_decimation_of_the_pngs():
    # one decimation: report.html's levels and every PNG's envelope are dobtsmc.plotting.decimate
    from dobtsmc.plotting import decimate

    rng = np.random.default_rng(3)
    t = DT * np.arange(N)
    y = rng.standard_normal(N)
    for nb in (1000, 4000):
        tt, lo, hi = decimate(t, y, nb)
        x, v = lod.level_points(lod.level_values(t, y, nb), nb, N, t[0], t[-1])
        assert np.array_equal(np.unique(x), np.unique(tt))
        pairs = v[1:-1].reshape(nb, 2)
        assert np.array_equal(pairs.min(axis=1), lo[1:-1].astype(np.float32))
        assert np.array_equal(pairs.max(axis=1), hi[1:-1].astype(np.float32))
        absmax = decimate(t, np.abs(y), nb)[2]
        assert np.array_equal(lod.level_values(t, y, nb, "absmax"), absmax.astype(np.float32))


def test_a_chattering_signal_is_drawn_as_its_band_and_a_sign_lane_as_its_density():
    t = DT * np.arange(N)
    sign = np.where(np.arange(N) % 2 == 0, 1.0, -1.0)  # solid colour as a line through its extremes
    smooth = np.sin(t)
    assert lod.is_solid(t, sign) and lod.is_sign(sign) and not lod.is_solid(t, smooth)
    v = lod.level_values(t, sign, 1000, "density")
    assert v.size == 1002 and np.allclose(v[1:-1], 0.0, atol=0.01)  # the mean sign per bin: 0 when it alternates


def _short_results(t_end=0.3, sets=()):
    from dobtsmc import load_scenario
    from dobtsmc.analysis.metrics import compute_metrics, explain_metrics
    from dobtsmc.runner import run_controllers

    res = run_controllers(load_scenario("numerical", [f"sim.t_end={t_end}", f"metrics.window=[0, {t_end}]", *sets]))
    met = {c: dict(compute_metrics(r), notes=explain_metrics(r, compute_metrics(r))) for c, r in res.items()}
    return res, met


def test_the_run_report_is_self_contained_and_within_budget(tmp_path):
    from dobtsmc.plotting.html.run import BUDGET, write_run_report

    res, met = _short_results()
    path = tmp_path / "report.html"
    size = write_run_report(res, met, str(path))
    text = path.read_text(encoding="utf-8")
    assert size == os.path.getsize(path) <= BUDGET
    assert not re.search(r"""<(script|link|img|iframe)[^>]+(src|href)\s*=""", text)  # nothing loaded from anywhere
    assert "Bokeh" in text and text.count("<script") >= 3  # BokehJS inlined
    store = json.loads(re.search(r'id="dobtsmc-lod">(.*?)</script>', text, re.S).group(1).replace("<\\/", "</"))
    want = {f"{c}/{s}" for c, r in res.items() for s in r.names}
    assert set(store["traces"]) == want  # every recorded signal of every controller
    assert "x1 (-)" in text and "d1_hat" in text  # units on the axes (numerical: dimensionless)


def test_simulate_lists_report_html_in_the_manifest_and_overwrite_replaces_it(tmp_path):
    from dobtsmc.runner import simulate_to_folder

    out = tmp_path / "o"
    args = dict(controllers=["tsmc"], sets=["sim.t_end=0.2"], out=str(out), plots=False, fmt="none")
    simulate_to_folder("numerical", **args)
    import hashlib

    manifest = json.loads((out / ".dobtsmc.json").read_text())
    first = (out / "report.html").read_bytes()
    assert manifest["files"]["report.html"]["sha256"] == hashlib.sha256(first).hexdigest()  # listed as written
    simulate_to_folder("numerical", **dict(args, sets=["sim.t_end=0.25"]), overwrite=True)
    assert (out / "report.html").read_bytes() != first
    simulate_to_folder("numerical", **args, overwrite=True, report=False)
    assert not (out / "report.html").exists()


def test_without_bokeh_the_report_is_skipped_with_one_note(tmp_path, monkeypatch):
    from dobtsmc.plotting.html import page
    from dobtsmc.runner import simulate_to_folder

    monkeypatch.setattr(page, "available", lambda: False)
    said = []
    simulate_to_folder(
        "numerical",
        controllers=["tsmc"],
        sets=["sim.t_end=0.2"],
        out=str(tmp_path / "o"),
        plots=False,
        fmt="none",
        log=said.append,
    )
    assert [m for m in said if "report.html" in m] == [page.MISSING]
    assert not (tmp_path / "o" / "report.html").exists()


def test_the_cli_has_the_report_flags():
    from dobtsmc.cli import build_parser

    p = build_parser()
    for cmd in (["simulate", "numerical"], ["sweep", "fig6"], ["tune", "numerical-noise"], ["reproduce", "all"]):
        assert p.parse_args(cmd + ["--no-report"]).no_report is True
    assert p.parse_args(["simulate", "numerical", "--report-full-rate"]).report_full_rate is True


def test_a_failing_report_is_told_and_the_results_are_kept(tmp_path, monkeypatch):
    from dobtsmc.plotting.html import run as run_html
    from dobtsmc.runner import simulate_to_folder

    def broken(*a, **k):
        raise TypeError("boom")

    monkeypatch.setattr(run_html, "write_run_report", broken)
    said = []
    out = tmp_path / "o"
    simulate_to_folder(
        "numerical", controllers=["tsmc"], sets=["sim.t_end=0.2"], out=str(out), plots=False, log=said.append
    )
    assert "report.html not written: TypeError: boom" in said
    assert (out / "tsmc.parquet").exists() and (out / "metrics.json").exists()  # the run is not lost


def test_a_sweep_records_its_report_and_resumes_over_it(tmp_path):
    from dobtsmc.analysis.study import run_study

    study = {"name": "s", "base": "numerical", "samples": 2, "controllers": ["tsmc"], "set": {"sim.t_end": 0.2}}
    out = tmp_path / "sw"
    run_study(study, str(out), workers=1, progress=False)
    outputs = json.loads((out / ".dobtsmc.json").read_text())["outputs"]
    assert "report.html" in outputs  # recorded as an output a --resume rewrites (not a user's file)
    run_study(study, str(out), workers=1, progress=False, resume=True)  # not refused
    assert (out / "report.html").exists()


def test_a_run_that_diverged_at_its_first_sample_has_its_report(tmp_path):
    # one recorded sample first: the x range was (t0, t0), which Bokeh refuses ("report.html not written: ValueError"),
    # also when another controller ran the whole run (the range was the first controller's)
    import warnings

    from dobtsmc import load_scenario
    from dobtsmc.analysis.metrics import compute_metrics
    from dobtsmc.plotting.html.run import write_run_report
    from dobtsmc.runner import run_controllers

    res = run_controllers(load_scenario("numerical", ["sim.t_end=0.05", "controller.kp=1e300"]), ["pid", "dobtsmc"])
    assert res["pid"].t.size == 1 and res["pid"].status == "diverged"
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert write_run_report(res, {c: compute_metrics(r) for c, r in res.items()}, str(tmp_path / "r.html")) > 0


def test_the_kept_bokeh_part_writes_the_bytes_of_a_direct_build(tmp_path, monkeypatch):
    """plotting/html/frozen.py: a page built with stand-ins and kept, then one of the same structure but
    other data (another x0) read back from the cache, are the bytes Bokeh writes for each directly."""
    from dobtsmc.plotting.html import frozen
    from dobtsmc.plotting.html.run import write_run_report

    monkeypatch.setattr(frozen, "_folder", lambda: str(tmp_path / "cache"))
    runs = {"first": _short_results(), "other": _short_results(sets=["plant.x0=[0.5, -0.25]"])}
    runs["again"] = runs["first"]
    pages = {}
    for name in ("first", "again", "other"):
        write_run_report(*runs[name], str(tmp_path / f"{name}.html"))
        pages[name] = (tmp_path / f"{name}.html").read_bytes()
    kept = os.listdir(tmp_path / "cache")
    assert sum(f.startswith("components-") for f in kept) == 1  # one structure: one kept document
    monkeypatch.setattr(frozen, "_cachable", lambda arrays: False)  # Bokeh builds every page
    for name in ("first", "other"):
        write_run_report(*runs[name], str(tmp_path / f"{name}-direct.html"))
        assert (tmp_path / f"{name}-direct.html").read_bytes() == pages[name]
    assert pages["again"] == pages["first"] != pages["other"]
