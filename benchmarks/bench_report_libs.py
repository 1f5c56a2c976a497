"""Bokeh against Plotly for report.html, on the same data (used by bench_report_html.py --libs).

The numerical example's three 20 s runs, every signal as a 1,000-bin min/max envelope (2,000 points
per trace, float32), one figure per signal with linked time axes: written once with BokehJS inlined
and once with plotly.js inlined (``include_plotlyjs=True``).  Measured in headless Chromium, from
navigation start: first paint, and the time until every trace is drawn (Bokeh: every
document idle; Plotly: every trace's path in the page).  Prints the file sizes and the medians.
"""

from __future__ import annotations

import os
import statistics

import numpy as np

from browser_probe import ARGS, CHROMIUM


def _traces():
    from dobtsmc import load_scenario
    from dobtsmc.plotting.html.lod import envelope_level, level_points
    from dobtsmc.runner import run_controllers

    res = run_controllers(load_scenario("numerical"))
    out = []
    for ctl, r in res.items():
        n, dt = r.t.size, float(r.t[1] - r.t[0])
        for s in r.names:
            x, y = level_points(envelope_level(r[s], 1000), 1000, n, 0.0, dt)
            out.append((ctl, s, x.astype(np.float32), y.astype(np.float32)))
    return out


def _bokeh_page(traces, path):
    from bokeh.layouts import column
    from bokeh.plotting import figure

    from dobtsmc.plotting.html.page import render

    names = list(dict.fromkeys(s for _, s, _, _ in traces))
    figs, xr = {}, None
    for s in names:
        f = (
            figure(height=150, sizing_mode="stretch_width", x_range=xr)
            if xr
            else figure(height=150, sizing_mode="stretch_width")
        )
        xr = xr or f.x_range
        figs[s] = f
    for _, s, x, y in traces:
        figs[s].line(x, y)
    html = render("bokeh", [column(*figs.values(), sizing_mode="stretch_width")])  # BokehJS core inlined
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(html)


def _plotly_page(traces, path):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names = list(dict.fromkeys(s for _, s, _, _ in traces))
    fig = make_subplots(rows=len(names), cols=1, shared_xaxes=True, vertical_spacing=0.005)
    for ctl, s, x, y in traces:
        fig.add_trace(go.Scatter(x=x, y=y, mode="lines", name=f"{ctl} {s}"), row=names.index(s) + 1, col=1)
    fig.update_layout(height=150 * len(names), showlegend=False)
    fig.write_html(path, include_plotlyjs=True, full_html=True)


READY = {
    "bokeh": "() => window.Bokeh && Bokeh.documents.length > 0 && Bokeh.documents.every((d) => d.is_idle)",
    "plotly": "(n) => document.querySelectorAll('.scatterlayer .trace').length >= n",
}


def _load(browser, path, kind, n_traces):
    """``(first paint, drawn)`` in seconds from navigation start, one fresh context."""
    ctx = browser.new_context(offline=True, viewport={"width": 1400, "height": 900})
    page = ctx.new_page()
    page.goto("file://" + os.path.abspath(path), wait_until="load")
    page.wait_for_function(READY[kind], arg=n_traces, timeout=120_000)
    drawn = page.evaluate("() => performance.now()") / 1e3
    paint = page.evaluate("() => performance.getEntriesByType('paint').map((e) => e.startTime)")
    ctx.close()
    return (min(paint) / 1e3 if paint else float("nan")), drawn


def _measure(pages, n_traces, rounds):
    """Interleaved (A, B, A, B, ...): the machine's drift hits both alike.  Medians per page."""
    from playwright.sync_api import sync_playwright

    got = {k: [] for k in pages}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        for _ in range(rounds):
            for kind, path in pages.items():
                got[kind].append(_load(browser, path, kind, n_traces))
        browser.close()
    return {k: tuple(statistics.median(x[i] for x in v) for i in (0, 1)) for k, v in got.items()}


def compare(work: str, rounds: int) -> None:
    """Write both pages into ``work`` and print size, first contentful paint and time to drawn."""
    import bokeh
    import plotly

    os.makedirs(work, exist_ok=True)
    traces = _traces()
    pages = {"bokeh": os.path.join(work, "libs-bokeh.html"), "plotly": os.path.join(work, "libs-plotly.html")}
    _bokeh_page(traces, pages["bokeh"])
    _plotly_page(traces, pages["plotly"])
    print(f"{len(traces)} traces x 2000 points; median of {rounds} loads in headless Chromium")
    print(f"{'library':18s} {'size (MB)':>10s} {'first paint (s)':>16s} {'drawn (s)':>10s}")
    medians = _measure(pages, len(traces), rounds)
    for kind, path in pages.items():
        fcp, drawn = medians[kind]
        ver = bokeh.__version__ if kind == "bokeh" else plotly.__version__
        print(f"{kind + ' ' + ver:18s} {os.path.getsize(path) / 1e6:10.2f} {fcp:16.2f} {drawn:10.2f}", flush=True)
