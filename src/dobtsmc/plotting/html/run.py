"""``report.html`` of ``dobtsmc simulate``: every recorded signal of every controller, zoomable.

One figure per signal (its unit from :attr:`~dobtsmc.SimulationResult.units`), the
controllers overlaid and switchable, the time axes linked; the traces are min/max
envelopes in levels of detail (:mod:`.lod`) within :data:`BUDGET` bytes for the whole
file, or at full rate as the finest level (``full_rate=True``).  Below: the metrics
table, the notes and the resolved scenario.
"""

from __future__ import annotations

import json

import numpy as np

from ..comparison import axis_label
from . import lod
from .lodjs import LOD_JS, RANGE_CODE, READY_CODE, TOGGLE_JS
from .page import b64, guarded, bokeh_script, color, data_script, details, esc, label, table, write_page

BUDGET = 5_000_000  # bytes for the whole report.html (BokehJS included)
PAGE_RESERVE = 150_000  # what the tables, the scenario and the Bokeh document take besides the traces


def _grid(res) -> tuple:
    """``(n, t0, dt)`` of a result's uniform time grid."""
    t = res.t
    n = int(t.size)
    dt = float((t[-1] - t[0]) / (n - 1)) if n > 1 else 1.0
    return n, float(t[0]), dt


def _signals(results: dict) -> list:
    """Every signal name, in the order of first appearance."""
    names = []
    for res in results.values():
        names += [n for n in res.names if n not in names]
    return names


def trace_store(results: dict, *, budget: float = BUDGET, full_rate: bool = False) -> dict:
    """The JSON the page decodes: ``{"visible", "traces": {"<controller>/<signal>": {n, t0, dt, levels}}}``
    (``levels``: ``[[bins, base64 float32], ...]`` coarse to fine) and ``"plan"``, the bins per level."""
    names = _signals(results)
    n_traces = sum(1 for r in results.values() for s in names if s in r)
    data_budget = max(0.0, budget - len(bokeh_script()) - PAGE_RESERVE)
    traces, plan = {}, {}
    for ctl, res in results.items():
        n, t0, dt = _grid(res)
        levels = lod.plan_levels(n, n_traces, data_budget, full_rate)
        plan[ctl] = levels
        for s in names:
            if s in res:
                lv = lod.trace_levels(res[s], levels)
                traces[f"{ctl}/{s}"] = {"n": n, "t0": t0, "dt": dt, "levels": [[nb, b64(v)] for nb, v in lv]}
    return {"visible": lod.VISIBLE_BINS, "traces": traces, "plan": plan}


def _figures(results: dict, names: list) -> tuple:
    """``(figures, ready callback)``: one Bokeh figure per signal, x ranges linked (zoom down to one sample);
    the JS callbacks fill and refill the sources."""
    from bokeh.models import ColumnDataSource, CustomJS, Range1d
    from bokeh.plotting import figure

    first = next(iter(results.values()))
    n, t0, dt = _grid(first)
    t1 = t0 + dt * (n - 1)
    xr = Range1d(t0, t1, bounds=(t0, t1), min_interval=dt)
    units = {c: r.units for c, r in results.items()}  # SimulationResult.units: the signal table
    srcs, ids, rends, ctls, figs = [], [], [], [], []
    for s in names:
        unit = next(units[c][s] for c, r in results.items() if s in r)
        tools, box = _tools(s, unit)
        fig = figure(height=150, sizing_mode="stretch_width", x_range=xr, tools=tools, active_drag=box)
        fig.yaxis.axis_label = axis_label(s, unit)
        fig.xaxis.axis_label = "t (s)" if s == names[-1] else None
        fig.min_border_left = 80
        for ctl, res in results.items():
            if s not in res:
                continue
            y = res[s][[0, -1]]  # the first and last sample until the page fills in the levels (no empty range)
            src = ColumnDataSource({"x": np.array([t0, t1]), "y": np.where(np.isfinite(y), y, 0.0)}, name=f"{ctl}/{s}")
            g = fig.line("x", "y", source=src, color=color(ctl), line_width=1.3, alpha=0.85)
            srcs.append(src)
            ids.append(f"{ctl}/{s}")
            rends.append(g)
            ctls.append(ctl)
        figs.append(fig)
    args = {"srcs": srcs, "ids": ids, "xr": xr}
    cb = CustomJS(args=args, code=RANGE_CODE)
    xr.js_on_change("start", cb)
    xr.js_on_change("end", cb)
    return figs, CustomJS(args=dict(args, rends=rends, ctls=ctls), code=READY_CODE)


def _tools(name: str, unit: str) -> tuple:
    """Time-axis pan, wheel zoom and box zoom (the active drag), reset, save, and a hover readout."""
    from bokeh.models import BoxZoomTool, HoverTool, PanTool, ResetTool, SaveTool, WheelZoomTool

    box = BoxZoomTool(dimensions="width")
    hover = HoverTool(
        tooltips=[("t", "@x{%.6g} s"), (name, "@y{%.6g} " + ("" if unit == "1" else unit))],
        formatters={"@x": "printf", "@y": "printf"},
    )
    return [box, PanTool(dimensions="width"), WheelZoomTool(dimensions="width"), ResetTool(), SaveTool(), hover], box


def _scenario_text(sc: dict) -> str:
    try:
        import tomli_w

        return tomli_w.dumps(sc)
    except (TypeError, ValueError):  # a value TOML cannot hold (None): the JSON instead
        return json.dumps(sc, indent=1, default=str)


def _metrics_table(metrics: dict) -> str:
    """One row per metric (its unit where metrics.json gives one), one column per controller; the
    nested entries of metrics.json (notes, units, signal names) are not metrics."""
    keys = []
    for m in metrics.values():
        keys += [k for k, v in m.items() if k not in keys and k != "notes" and not isinstance(v, dict)]
    unit = {k: u for m in metrics.values() for k, u in (m.get("units") or {}).items() if isinstance(u, str)}
    rows = [[k, unit.get(k, "")] + [m.get(k) for m in metrics.values()] for k in keys]
    return table(["metric", "unit"] + [label(c) for c in metrics], rows)


def _notes(metrics: dict) -> str:
    items = [f"<li><b>{esc(label(c))}</b>: {esc(note)}</li>" for c, m in metrics.items() for note in m.get("notes", [])]
    return f"<ul class='note'>{''.join(items)}</ul>" if items else "<p class='note'>No notes.</p>"


def _lod_note(store: dict, first) -> str:
    n, _, dt = _grid(first)
    levels = next(iter(store["plan"].values()))
    finest = levels[-1]
    per_bin = n / finest
    how = (
        "full rate (every sample)"
        if finest == n
        else f"bins of {per_bin:.3g} samples ({per_bin * dt:.3g} s): each bin's minimum and maximum are drawn, "
        "so no extreme is lost; run with --report-full-rate for every sample"
    )
    return (
        f"<p class='note'>Traces: {n} samples each, levels of detail with {', '.join(map(str, levels))} bins; "
        f"a zoom shows the coarsest level with at least {store['visible']} bins in view. Finest: {how}. "
        "Drag on a plot to zoom the time axis (all plots follow), wheel-zoom and pan from the toolbar.</p>"
    )


def write_run_report(
    results: dict, metrics: dict, path: str, *, budget: float = BUDGET, full_rate: bool = False
) -> int:
    """Write the report of one ``simulate`` call (``{controller: SimulationResult}`` and its metrics);
    returns the file size in bytes."""
    first = next(iter(results.values()))
    names = _signals(results)
    store = trace_store(results, budget=budget, full_rate=full_rate)
    figs, ready = _figures(results, names)
    from bokeh.document import Document

    doc = Document()
    for fig in figs:  # one root each: laid out one by one (a column of 20+ plots is slow to lay out)
        doc.add_root(fig)
    doc.js_on_event("document_ready", ready)
    toggles = "".join(
        f"<label class='ctl' style='color:{color(c)}'><input type='checkbox' checked "
        f"onchange='dobtsmcToggle({json.dumps(c)}, this.checked)'> {esc(label(c))}</label>"
        for c in results
    )
    sc = first.scenario
    parts = [
        f"<h1>{esc(sc.get('name', 'run'))}: {esc(', '.join(label(c) for c in results))}</h1>",
        f"<p>{esc(sc.get('description', ''))}</p>",
        f"<p>Controllers (switch on/off in every plot): {toggles}</p>",
        _lod_note(store, first),
        *figs,
        "<h2>Metrics</h2>",
        _metrics_table(metrics),
        "<h2>Notes</h2>",
        _notes(metrics),
        "<h2>Scenario</h2>",
        details("resolved scenario (TOML)", f"<pre>{esc(_scenario_text(sc))}</pre>"),
    ]
    del store["plan"]
    return write_page(
        path, f"dobtsmc: {sc.get('name', 'run')}", parts, head_js=LOD_JS + TOGGLE_JS + data_script("dobtsmc-lod", store)
    )


def run_report(results: dict, metrics: dict, path: str, *, full_rate: bool = False, log=None) -> "int | None":
    """:func:`write_run_report` (:func:`.page.guarded`: without Bokeh ``log`` is told, nothing is written)."""
    return guarded(write_run_report, log, results, metrics, path, full_rate=full_rate)
