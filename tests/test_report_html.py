"""report.html: the envelope decimation (no extreme dropped), the file budget, the units, the hook-ins.

The browser checks (zero requests, no console error, every figure drawn, zoom) are in
tests/test_report_html_browser.py.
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
        x, v = lod.level_points(lod.envelope_level(y, nb), nb, N, 0.0, DT)
        hit = np.flatnonzero(v == np.float32(5.0))
        assert hit.size == 1, (nb, hit)
        bin_ = np.searchsorted(lod.bin_edges(N, nb), where, side="right") - 1
        lo, hi = lod.bin_edges(N, nb)[bin_], lod.bin_edges(N, nb)[bin_ + 1] - 1
        assert t[lo] - 1e-12 <= x[hit[0]] <= t[hi] + 1e-12  # drawn inside the bin that holds the spike
        assert x[-1] == pytest.approx(t[-1])  # the last sample's bin is drawn, up to t_end


def test_every_bin_keeps_its_minimum_and_maximum_in_time_order():
    rng = np.random.default_rng(7)
    n = 10_007  # not a multiple of the bin count: uneven bins
    y = rng.standard_normal(n)
    y[[10, 500, 9_000]] = np.nan  # a NaN sample is skipped, not spread
    for nb in (1, 7, 1000, 3333):
        v = lod.envelope_level(y, nb).reshape(nb, 2)
        e = lod.bin_edges(n, nb)
        for i in range(nb):
            seg = y[e[i] : e[i + 1]]
            a, b = np.nanargmin(seg), np.nanargmax(seg)
            first, second = (seg[a], seg[b]) if a <= b else (seg[b], seg[a])
            assert (v[i, 0], v[i, 1]) == (np.float32(first), np.float32(second))
    assert np.array_equal(lod.envelope_level(y, n), y.astype(np.float32), equal_nan=True)  # full rate: the trace


def test_the_levels_fit_the_budget_and_full_rate_is_one_flag_away():
    budget = 3.5e6
    for n, traces in ((N, 45), (N, 66), (30_001, 66), (2_001, 45)):
        levels = lod.plan_levels(n, traces, budget)
        cost = sum(2 * nb if nb < n else n for nb in levels) * traces * lod.BYTES_PER_VALUE
        assert cost <= budget or len(levels) == 1
        assert levels == sorted(levels) and all(b == a * lod.FACTOR for a, b in zip(levels, levels[1:]) if b < n)
        assert lod.plan_levels(n, traces, budget, full_rate=True)[-1] == n
    assert lod.plan_levels(1500, 3, 0.0) == [1500]  # short traces are stored as they are


def _short_results(t_end=0.3):
    from dobtsmc import load_scenario
    from dobtsmc.analysis.metrics import compute_metrics, explain_metrics
    from dobtsmc.runner import run_controllers

    res = run_controllers(load_scenario("numerical", [f"sim.t_end={t_end}", f"metrics.window=[0, {t_end}]"]))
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


def test_coarse_levels_derived_from_finer_ones_equal_levels_from_the_samples():
    rng = np.random.default_rng(3)
    y = rng.standard_normal(N)
    y[rng.integers(0, N, 50)] = np.nan
    y[1000:1500] = np.nan  # whole bins of NaN
    y[5000:5200] = 2.0  # ties: the first sample of the tie is the extreme's time
    levels = [1000, 4000, 16000, N]
    for (nb, got), want in zip(lod.trace_levels(y, levels), levels):
        assert nb == want
        assert np.array_equal(got, lod.envelope_level(y, nb), equal_nan=True), nb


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
