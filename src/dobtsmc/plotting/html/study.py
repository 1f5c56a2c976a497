"""``report.html`` of ``dobtsmc sweep``: the summary, the distribution of any metric per group (one figure, the
metric chosen in a menu: every metric's boxes and dots are data of the page, so the page builds two Bokeh figures
however many metrics the study keeps), a scatter of any metric against any swept parameter, and every run with a
link to its saved series."""

from __future__ import annotations

import json
import os

import numpy as np

from ..comparison import axis_label
from ..order import display_key
from ..study import study_units
from .page import data_script, deterministic, color, guarded, details, esc, label, table, write_page

__all__ = ["SCATTER_JS", "write_study_report", "study_report"]

SCATTER_JS = r"""<script>
function dobtsmcScatter() {
  const x = document.getElementById("dobtsmc-sx").value, y = document.getElementById("dobtsmc-sy").value;
  const labels = JSON.parse(document.getElementById("dobtsmc-labels").textContent);
  for (const d of Bokeh.documents) {
    const f = d.get_model_by_name("dobtsmc-scatter");
    if (!f) continue;
    for (const r of f.renderers) { r.glyph.x = {field: x}; r.glyph.y = {field: y}; }
    f.below[0].axis_label = labels[x]; f.left[0].axis_label = labels[y];
  }
}
function dobtsmcDistribution() {
  const m = document.getElementById("dobtsmc-dm").value;
  const store = JSON.parse(document.getElementById("dobtsmc-dists").textContent)[m];
  for (const d of Bokeh.documents) {
    const f = d.get_model_by_name("dobtsmc-distribution");
    if (!f) continue;
    d.get_model_by_name("dobtsmc-boxes").data = store.boxes;
    d.get_model_by_name("dobtsmc-dots").data = store.dots;
    f.left[0].axis_label = store.label; f.title.text = store.title;
  }
}
</script>"""


def _column(cols, name) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in cols[name]], dtype=float)


def _numeric(cols, name) -> bool:
    """A column of numbers (None allowed) with at least one finite value: one that can be plotted."""
    vals = [v for v in cols[name] if v is not None]
    return all(isinstance(v, (int, float)) for v in vals) and bool(np.isfinite(_column(cols, name)).any())


def _groups(cols, n, study) -> list:
    """``[(label, controller, row mask, runs)]``: per controller (x summary.by values), ok rows only; ``runs``
    counts the group's rows, failed ones included."""
    ok = np.array([s == "ok" for s in cols["status"]])
    ctl = np.array(cols["controller"], dtype=object)
    keys = list(study.summary_by)
    vals = sorted({tuple(cols[k][i] for k in keys) for i in range(n)}, key=lambda g: tuple(map(display_key, g)))
    out = []
    for c in study.controllers:
        for g in vals if keys else [()]:
            rows = ctl == c
            for k, v in zip(keys, g):
                rows &= np.array([x == v for x in cols[k]])
            tail = "".join(f", {k}={v}" for k, v in zip(keys, g))
            out.append((label(c) + tail, c, ok & rows, int(rows.sum())))
    return out


def _distribution_data(cols, groups, metric) -> dict:
    """One metric's boxes (quartiles and median, whiskers at min / max; a group where fewer than half of the runs
    have a value gets none) and dots (every value, jittered), per group: the two sources' columns."""
    v = _column(cols, metric)
    rng = np.random.default_rng(0)  # the dots' horizontal jitter only
    boxes = {k: [] for k in ("x", "lo", "hi", "q1", "q2", "q3", "dash", "color")}
    dots = {"x": [], "y": [], "color": []}
    for name, ctl, mask, runs in groups:
        x = v[mask]
        x = x[np.isfinite(x)]
        if not x.size:
            continue
        if 2 * x.size >= runs:  # a box over fewer than half of the runs would describe the few, not the runs
            q1, q2, q3 = np.quantile(x, [0.25, 0.5, 0.75])
            row = {"x": name, "lo": x.min(), "hi": x.max(), "q1": q1, "q2": q2, "q3": q3, "dash": [name, 0.0]}
            for k, val in row.items():
                boxes[k].append(val if k in ("x", "dash") else float(val))
            boxes["color"].append(color(ctl))
        jit = rng.uniform(-0.25, 0.25, x.size)
        dots["x"] += [[name, float(j)] for j in jit]
        dots["y"] += [float(y) for y in x]
        dots["color"] += [color(ctl)] * x.size
    return {"boxes": boxes, "dots": dots}


def _distributions(groups, store, first):
    """One figure of the distributions, the metric ``first`` shown; the menu above it loads another from ``store``
    (:func:`_distribution_data` per metric, with its axis label and title)."""
    from bokeh.models import ColumnDataSource
    from bokeh.plotting import figure

    names = [g[0] for g in groups]
    width = max(420, 110 * len(names) + 120)
    fig = figure(
        x_range=names,
        height=340,
        width=width,
        title=store[first]["title"],
        name="dobtsmc-distribution",
        tools="pan,box_zoom,wheel_zoom,reset,save",
    )
    fig.yaxis.axis_label = store[first]["label"]
    fig.xaxis.axis_label = "controller" + ("" if len(names) == len({g[1] for g in groups}) else " and group")
    fig.xaxis.major_label_orientation = 0.6 if len(names) > 3 else 0
    boxes = ColumnDataSource(store[first]["boxes"], name="dobtsmc-boxes")
    dots = ColumnDataSource(store[first]["dots"], name="dobtsmc-dots")
    fig.segment("x", "lo", "x", "hi", source=boxes, color="#555")
    fig.vbar("x", 0.6, "q3", "q1", source=boxes, fill_color="color", fill_alpha=0.25, line_color="color")
    fig.scatter("dash", "q2", source=boxes, marker="dash", size=26, color="black")
    fig.scatter("x", "y", source=dots, size=3, color="color", alpha=0.5)
    return fig


def _scatter(cols, study, metrics, params, labels):
    """One metric against one parameter (chosen above the plot), a dot per ok run and controller."""
    from bokeh.models import CDSView, ColumnDataSource, GroupFilter
    from bokeh.plotting import figure

    data = {k: _column(cols, k) for k in metrics + params}
    data["controller"] = list(cols["controller"])
    data["run"] = list(cols["run"])
    ok = np.array([s == "ok" for s in cols["status"]])
    src = ColumnDataSource(
        {
            k: (np.asarray(v)[ok] if k not in ("controller", "run") else [x for x, o in zip(v, ok) if o])
            for k, v in data.items()
        }
    )
    fig = figure(
        height=380,
        sizing_mode="stretch_width",
        name="dobtsmc-scatter",
        tools="pan,box_zoom,wheel_zoom,reset,save,hover",
    )
    fig.hover.tooltips = [("run", "@run"), ("controller", "@controller"), ("x", "$x"), ("y", "$y")]
    for c in study.controllers:
        view = CDSView(filter=GroupFilter(column_name="controller", group=c))
        fig.scatter(
            params[0], metrics[0], source=src, view=view, size=5, alpha=0.6, color=color(c), legend_label=label(c)
        )
    fig.legend.click_policy = "hide"
    fig.xaxis.axis_label = labels[params[0]]
    fig.yaxis.axis_label = labels[metrics[0]]
    return fig


def _select(ident, options, labels, chosen, onchange="dobtsmcScatter()") -> str:
    opts = "".join(
        f"<option value='{esc(o)}'{' selected' if o == chosen else ''}>{esc(labels[o])}</option>" for o in options
    )
    return f"<select id='{ident}' onchange='{onchange}'>{opts}</select>"


def _summary_table(summary, study, units) -> str:
    keys = list(study.summary_by)
    head = ["controller"] + keys + ["metric", "unit", "median", "worst", "n", "NaN", "failed"]
    rows = []
    for r in summary:
        stats = [("html", f"<span class='nc'>{esc(r['na'])}</span>"), ""] if r.get("na") else [r["median"], r["worst"]]
        unit = r.get("unit", units.get(r["metric"], ""))
        rows.append(
            [label(r["controller"])]
            + [r[k] for k in keys]
            + [r["metric"], unit, *stats, r["n_ok"], r["n_nan"], r["n_failed"]]
        )
    return table(head, rows)


def _runs_table(cols, n, study, metrics, out) -> str:
    """Every row: run, controller, status, parameters, the plotted metrics, the link to its series."""
    sdir = os.path.join(out, "series")
    saved = {f.split(".")[0]: f for f in os.listdir(sdir)} if os.path.isdir(sdir) else {}
    params = [p for p in study.param_labels if p in cols]
    head = ["run", "controller", "status"] + params + metrics + ["series"]
    rows = []
    for i in range(n):
        key = f"run{int(cols['run'][i]):07d}-{cols['controller'][i]}"
        link = ("html", f"<a href='series/{esc(saved[key])}'>{esc(saved[key])}</a>") if key in saved else "-"
        status = (
            cols["status"][i]
            if cols["status"][i] == "ok"
            else (
                "html",
                f"<span title='{esc(cols.get('reason', [''] * n)[i])}' class='bad'>{esc(cols['status'][i])}</span>",
            )
        )
        rows.append(
            [cols["run"][i], cols["controller"][i], status]
            + [cols[p][i] for p in params]
            + [cols[m][i] for m in metrics]
            + [link]
        )
    note = (
        "" if saved else "<p class='note'>No series were saved (set save_series = true in the study to keep them).</p>"
    )
    return note + table(head, rows)


@deterministic
def write_study_report(table_, study, summary: list, out: str, path: str) -> int:
    """Write the report of one study (its result table, :class:`Study` and summary rows) into ``path``;
    ``out`` is the study folder (for the links to ``series/``).  Returns the size in bytes."""
    cols = table_.to_pydict()
    n = table_.num_rows
    metrics = [m for m in (study.plots["metrics"] or list(study.metric_columns)) if m in cols]
    units = study_units(study)  # the metric table's, as the PNG plots' (plotting.study)
    groups = _groups(cols, n, study)
    params = [
        p
        for p in study.param_labels + tuple(c for c in cols if c.startswith(("plant_dev.", "plant_abs.")))
        if p in cols
    ]
    params = [p for p in dict.fromkeys(params) if _numeric(cols, p)]
    drawn = [m for m in metrics if _numeric(cols, m)]
    store = {m: dict(_distribution_data(cols, groups, m), label=axis_label(m, units.get(m)), title=m) for m in drawn}
    skipped = sorted(set(metrics) - set(drawn))
    none = f" No finite value (not drawn): {', '.join(skipped)}." if skipped else ""
    parts = [
        f"<h1>{esc(study.name)}: {study.n_runs} runs x {len(study.controllers)} controllers</h1>",
        f"<p>{esc(study.description)}</p>",
        "<h2>Summary</h2>",
        details(
            "median and worst per controller and metric (n/a: fewer than half of the runs have a value)",
            _summary_table(summary, study, units),
            open_=True,
        ),
        "<h2>Distributions</h2><p class='note'>Box: quartiles and median, whiskers at the minimum and maximum; a dot per run. "
        "A group where fewer than half of the runs have a value shows its dots only."
        f"{esc(none)}</p>",
    ]
    labels = {m: axis_label(m, units.get(m)) for m in drawn} | {p: p for p in params}
    if drawn:
        parts += [
            f"<p>metric: {_select('dobtsmc-dm', drawn, labels, drawn[0], 'dobtsmcDistribution()')}</p>",
            data_script("dobtsmc-dists", store),
            _distributions(groups, store, drawn[0]),
        ]
    else:
        parts.append("<p>No metric to plot.</p>")
    if params and drawn:
        parts += [
            "<h2>Metric against parameter</h2>",
            f"<p>y: {_select('dobtsmc-sy', drawn, labels, drawn[0])} x: {_select('dobtsmc-sx', params, labels, params[0])}</p>",
            f"<script type='application/json' id='dobtsmc-labels'>{json.dumps(labels)}</script>",
            _scatter(cols, study, drawn, params, labels),
        ]
    parts += ["<h2>Runs</h2>", details(f"{n} rows (run x controller)", _runs_table(cols, n, study, metrics, out))]
    return write_page(path, f"dobtsmc sweep: {study.name}", parts, head_js=SCATTER_JS)


def study_report(table_, study, summary: list, out: str, *, warn=None) -> "int | None":
    """:func:`write_study_report` into ``out/report.html`` (:func:`.page.guarded`: without Bokeh ``warn`` is told)."""
    return guarded(write_study_report, warn, table_, study, summary, out, os.path.join(out, "report.html"))
