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
from .frozen import components_of
from .lodjs import LOD_JS, RANGE_CODE, READY_CODE, TOGGLE_JS
from .page import deterministic, b64, guarded, bokeh_script, color, data_script, details, esc, label, table, write_page

__all__ = ["BUDGET", "PAGE_RESERVE", "trace_store", "write_run_report", "run_report"]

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


def _style(res, s: str, bins: "dict | None" = None) -> str:
    """How trace ``s`` of ``res`` is drawn (:data:`.lod.STYLES`): a sign lane that fills its plot as its step
    density, another signal that does as its band, the rest as a line (``bins``: :func:`.lod.shared_bins`')."""
    if not lod.is_solid(res.t, res[s], bins):
        return "line"
    return "density" if lod.is_sign(res[s]) else "band"


def trace_store(results: dict, *, budget: float = BUDGET, full_rate: bool = False) -> dict:
    """The JSON the page decodes: ``{"visible", "traces": {"<controller>/<signal>": {n, t0, t1, dt, style,
    levels}}}`` (``levels``: ``[[bins, base64 float32], ...]`` coarse to fine, :func:`.lod.level_values`) and
    ``"plan"``, the bins per level."""
    names = _signals(results)
    n_traces = sum(1 for r in results.values() for s in names if s in r)
    data_budget = max(0.0, budget - len(bokeh_script()) - PAGE_RESERVE)
    traces, plan = {}, {}
    for ctl, res in results.items():
        n, t0, dt = _grid(res)
        levels = lod.plan_levels(n, n_traces, data_budget, full_rate)
        plan[ctl] = levels
        bins = {}  # the run's bins by their count: its traces share one time axis
        for s in names:
            if s in res:
                style = _style(res, s, bins)
                lv = lod.trace_levels(res.t, res[s], levels, style, bins)
                traces[f"{ctl}/{s}"] = {
                    "n": n,
                    "t0": t0,
                    "t1": float(res.t[-1]),
                    "dt": dt,
                    "style": style,
                    "levels": [[nb, b64(v)] for nb, v in lv],
                }
    return {"visible": lod.VISIBLE_BINS, "traces": traces, "plan": plan}


def _answer(names: list) -> list:
    """The signals the report opens with: the tracking error ``e1`` (a reference) or ``x1``, then ``u``."""
    return [s for s in ("e1" if "e1" in names else "x1", "u") if s in names]


def _figure(s: str, unit: str, view: str, xr, last: bool):
    from bokeh.plotting import figure

    tools, box = _tools(s, unit)
    log = view == "abs"
    fig = figure(
        height=190 if s in ("e1", "x1", "u") else 150,
        sizing_mode="stretch_width",
        x_range=xr,
        tools=tools,
        active_drag=box,
        y_axis_type="log" if log else "linear",
    )
    fig.yaxis.axis_label = axis_label(f"|{s}|" if log else s, unit) + (", log" if log else "")
    fig.xaxis.axis_label = "t (s)" if last else None
    fig.min_border_left = 80
    return fig


def _x_range(results: dict) -> tuple:
    """``(t0, t1, dt)`` of the linked time axes: the longest run's (a run that diverged at once has one sample)."""
    longest = max(results.values(), key=lambda r: r.t.size)
    n, t0, dt = _grid(longest)
    return t0, max(float(longest.t[-1]), t0 + dt), dt  # Bokeh refuses a range of zero width


def _plan(results: dict, panels: list, store: dict) -> tuple:
    """``(spec, ys)``: what :func:`_figures` draws, as JSON data (``[signal, view, unit, [[controller,
    glyph], ...]]`` per panel and the time axis), and each source's first and last sample (``ys``, in
    the order of the sources), shown until the page fills in the levels (no empty range)."""
    spec, ys = [], []
    for s, view in panels:
        unit = next(r.units[s] for r in results.values() if s in r)  # SimulationResult.units: the signal table
        glyphs = []
        for ctl, res in results.items():
            if s not in res:
                continue
            y = res[s][[0, -1]]
            y = np.abs(y) if view == "abs" else y
            ys.append(np.where(np.isfinite(y) & ((y > 0) | (view != "abs")), y, np.nan if view == "abs" else 0.0))
            band = view == "y" and store["traces"][f"{ctl}/{s}"]["style"] == "band"
            glyphs.append([ctl, "varea" if band else "line"])
        spec.append([s, view, unit, glyphs])
    return {"panels": spec, "x": list(_x_range(results))}, ys


@deterministic(seed="write_run_report")  # the ids of the pages written before the cache
def _components(spec: dict, ys: list) -> tuple:
    """``(script, divs)``: the figures of :func:`_figures`, one document root each, serialised."""
    from bokeh.document import Document
    from bokeh.embed import components

    figs, ready = _figures(spec, ys)
    doc = Document()
    with doc.models.freeze():  # the document's models recomputed once, not after each root (the square of them)
        for fig in figs:  # one root each: laid out one by one (a column of 20+ plots is slow to lay out)
            doc.add_root(fig)
    doc.js_on_event("document_ready", ready)
    return components(figs)


def _figures(spec: dict, ys: list) -> tuple:
    """``(figures, ready callback)``: one Bokeh figure per panel of ``spec`` (:func:`_plan`; ``"y"``: linear,
    ``"abs"``: ``|y|`` on a log axis), x ranges linked (zoom down to one sample); the JS callbacks fill and
    refill the sources."""
    from bokeh.models import ColumnDataSource, CustomJS, Range1d

    t0, t1, dt = spec["x"]
    xr = Range1d(t0, t1, bounds=(t0, t1), min_interval=dt)
    srcs, ids, views, rends, ctls, figs = [], [], [], [], [], []
    y_of = iter(ys)
    for j, (s, view, unit, glyphs) in enumerate(spec["panels"]):
        fig = _figure(s, unit, view, xr, j == len(spec["panels"]) - 1)
        for ctl, glyph in glyphs:
            ident = f"{ctl}/{s}"
            y, x = next(y_of), np.array([t0, t1])
            if glyph == "varea":
                src = ColumnDataSource({"x": x, "y1": y, "y2": y}, name=ident)
                g = fig.varea("x", "y1", "y2", source=src, fill_color=color(ctl), fill_alpha=0.35)
            else:
                src = ColumnDataSource({"x": x, "y": y}, name=ident)
                g = fig.line("x", "y", source=src, color=color(ctl), line_width=1.3, alpha=0.85)
            srcs.append(src)
            ids.append(ident)
            views.append(view)
            rends.append(g)
            ctls.append(ctl)
        _hover_bands(fig, s, unit)
        figs.append(fig)
    args = {"srcs": srcs, "ids": ids, "views": views, "xr": xr}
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


def _hover_bands(fig, name: str, unit: str) -> None:
    """A band trace has no single value to read out: its own hover tool gives the bin's minimum and maximum."""
    from bokeh.models import GlyphRenderer, HoverTool, VArea

    bands = [r for r in fig.renderers if isinstance(r, GlyphRenderer) and isinstance(r.glyph, VArea)]
    if not bands:
        return
    lines = [r for r in fig.renderers if isinstance(r, GlyphRenderer) and not isinstance(r.glyph, VArea)]
    u = "" if unit == "1" else " " + unit
    for tool in fig.select(HoverTool):
        tool.renderers = lines or []
    fig.add_tools(
        HoverTool(
            renderers=bands,
            tooltips=[("t", "@x{%.6g} s"), (f"{name} min", "@y1{%.6g}" + u), (f"{name} max", "@y2{%.6g}" + u)],
            formatters={"@x": "printf", "@y1": "printf", "@y2": "printf"},
        )
    )


def _scenario_text(sc: dict) -> str:
    try:
        import tomli_w

        return tomli_w.dumps(sc)
    except (TypeError, ValueError):  # a value TOML cannot hold (None): the JSON instead
        return json.dumps(sc, indent=1, default=str)


def _metrics_table(metrics: dict) -> str:
    """One row per metric with its unit (metrics.json's ``units``: the metric table's), one column per
    controller; the per-step and per-event lists have their own tables (:func:`_rows_table`), and the
    other nested entries of metrics.json (notes, units, signal names) are not metrics."""
    keys = []
    for m in metrics.values():
        keys += [k for k, v in m.items() if k not in keys and k != "notes" and not isinstance(v, (dict, list))]
        keys += [k for k, v in m.items() if k not in keys and k != "notes" and isinstance(v, list) and not _is_rows(v)]
    unit = {k: u for m in metrics.values() for k, u in (m.get("units") or {}).items() if isinstance(u, str)}
    rows = [[k, unit.get(k, "")] + [m.get(k) for m in metrics.values()] for k in keys]
    return table(["metric", "unit"] + [label(c) for c in metrics], rows)


def _is_rows(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _rows_table(metrics: dict, key: str) -> str:
    """The per-step (``steps``) or per-event (``events``) rows of every controller as one table: a row per
    step and controller, a column per field with its unit in the header; ``""`` if no controller has any."""
    fields, units = [], {}
    for m in metrics.values():
        for r in m.get(key) or []:
            fields += [f for f in r if f not in fields]
        units.update((m.get("units") or {}).get(key) or {})
    if not fields:
        return ""
    head = ["#", "controller"] + [f"{f} ({units[f]})" if units.get(f) not in (None, "", "1") else f for f in fields]
    rows = []
    count = max(len(m.get(key) or []) for m in metrics.values())
    for i in range(count):
        for c, m in metrics.items():
            items = m.get(key) or []
            if i < len(items):
                rows.append([i, label(c)] + [items[i].get(f) for f in fields])
    return table(head, rows)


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


def _toggles(results: dict) -> str:
    return "".join(
        f"<label class='ctl' style='color:{color(c)}'><input type='checkbox' checked "
        f"onchange='dobtsmcToggle({json.dumps(c)}, this.checked)'> {esc(label(c))}</label>"
        for c in results
    )


def _tables(metrics: dict) -> list:
    """The metrics table, then the steps' and the disturbance events' tables (where there are any)."""
    parts = ["<h2>Metrics</h2>", _metrics_table(metrics)]
    steps, events = _rows_table(metrics, "steps"), _rows_table(metrics, "events")
    if steps:
        parts += [
            "<h3>Steps</h3><p class='note'>Each step's metrics run from its time up to the next event (the next "
            "step or a disturbance switch-on, t_end).</p>",
            steps,
        ]
    segments = _rows_table(metrics, "segments")
    if segments:
        parts += [
            "<h3>Profile segments</h3><p class='note'>Each segment's metrics run from its point up to the next "
            "event (the next point or a disturbance switch-on, t_end); track_max / track_rms: x1 against the "
            "profile itself.</p>",
            segments,
        ]
    if events:
        parts += ["<h3>Disturbance responses</h3><p class='note'>From each switch-on up to the next event.</p>", events]
    return parts


def write_run_report(
    results: dict, metrics: dict, path: str, *, budget: float = BUDGET, full_rate: bool = False
) -> int:
    """Write the report of one ``simulate`` call (``{controller: SimulationResult}`` and its metrics);
    returns the file size in bytes.

    It opens with the answer: ``e1`` (a reference) or ``x1`` and ``u``, each on a linear axis and as ``|.|``
    on a log axis; then the metrics (the steps and the disturbance responses as tables) and the notes;
    every other recorded signal and the resolved scenario are folded."""
    first = next(iter(results.values()))
    names = _signals(results)
    store = trace_store(results, budget=budget, full_rate=full_rate)
    lead = [(s, view) for s in _answer(names) for view in ("y", "abs")]
    rest = [(s, "y") for s in names if s not in _answer(names)]
    spec, ys = _plan(results, lead + rest, store)
    script, figs = components_of(spec, ys, lambda arrays: _components(spec, arrays))  # kept by its structure
    sc = first.scenario
    what = "tracking error e1" if lead and lead[0][0] == "e1" else "x1"
    parts = [
        f"<h1>{esc(sc.get('name', 'run'))}: {esc(', '.join(label(c) for c in results))}</h1>",
        f"<p>{esc(sc.get('description', ''))}</p>",
        f"<p>Controllers (switch on/off in every plot): {_toggles(results)}</p>",
        f"<h2>{esc(what)} and the control u</h2>",
        *figs[: len(lead)],
        *_tables(metrics),
        "<h2>Notes</h2>",
        _notes(metrics),
        "<h2>Every recorded signal</h2>",
        _lod_note(store, first),
        f"<details><summary>{len(rest)} more plots (one per recorded signal)</summary>",
        *figs[len(lead) :],
        "</details>",
        details("resolved scenario (TOML)", f"<pre>{esc(_scenario_text(sc))}</pre>"),
    ]
    del store["plan"]
    return write_page(
        path,
        f"dobtsmc: {sc.get('name', 'run')}",
        parts,
        head_js=LOD_JS + TOGGLE_JS + data_script("dobtsmc-lod", store),
        script=script,
    )


def run_report(results: dict, metrics: dict, path: str, *, full_rate: bool = False, log=None) -> "int | None":
    """:func:`write_run_report` (:func:`.page.guarded`: without Bokeh ``log`` is told, nothing is written)."""
    return guarded(write_run_report, log, results, metrics, path, full_rate=full_rate)
