"""``report.html`` of ``dobtsmc tune``: the optimisation history, the parameter importances, and the best
design beside the base with every term and constraint (its bound and margin)."""

from __future__ import annotations

import math
import os

import numpy as np

from .page import deterministic, details, guarded, esc, num, table, write_page

__all__ = ["MIN_TRIALS_FOR_IMPORTANCE", "write_tune_report", "tune_report"]

MIN_TRIALS_FOR_IMPORTANCE = 4  # as analysis.tune.output.importances: fewer feasible trials give no ranking


def _history(rows: list):
    """Objective per trial (feasible dots, infeasible crosses: their penalty) and the best so far."""
    from bokeh.models import ColumnDataSource
    from bokeh.plotting import figure

    done = [r for r in rows if r["state"] == "COMPLETE" and r["value"] is not None]
    x = np.array([r["number"] for r in done], float)
    y = np.array([r["value"] for r in done], float)
    feas = np.array([bool(r["feasible"]) for r in done])
    log = bool(y.size) and bool(np.all(y > 0))
    fig = figure(
        height=320,
        sizing_mode="stretch_width",
        y_axis_type="log" if log else "linear",
        tools="pan,box_zoom,wheel_zoom,reset,save,hover",
        title="optimisation history",
    )
    fig.hover.tooltips = [("trial", "@x"), ("value", "@y{%.5g}")]
    fig.hover.formatters = {"@y": "printf"}
    fig.scatter(
        "x",
        "y",
        source=ColumnDataSource({"x": x[feas], "y": y[feas]}),
        size=6,
        color="#1f77b4",
        legend_label="feasible",
    )
    fig.scatter(
        "x",
        "y",
        source=ColumnDataSource({"x": x[~feas], "y": y[~feas]}),
        marker="x",
        size=7,
        color="#d62728",
        legend_label="infeasible (penalty)",
    )
    best = np.minimum.accumulate(y) if y.size else y
    fig.step(
        "x", "y", source=ColumnDataSource({"x": x, "y": best}), mode="after", color="black", legend_label="best so far"
    )
    fig.xaxis.axis_label = "trial"
    fig.yaxis.axis_label = "objective (the weighted sum of the terms)" + (", log scale" if log else "")
    fig.legend.click_policy = "hide"
    return fig


def _importance(method: str, imp: dict):
    from bokeh.plotting import figure

    labels = list(imp)
    vals = [0.0 if not math.isfinite(imp[k]) else float(imp[k]) for k in labels]
    fig = figure(
        y_range=labels[::-1],
        height=60 + 32 * len(labels),
        sizing_mode="stretch_width",
        title=method,
        tools="save,hover",
        tooltips=[("importance", "@right{%.3g}")],
    )
    fig.hover.formatters = {"@right": "printf"}
    fig.hbar(y=labels, right=vals, height=0.6, color="#1f77b4")
    fig.xaxis.axis_label = "importance (-)"
    return fig


def _constraint_rows(best: dict, base: dict, units: dict) -> list:
    """``[name, unit, bound, base, best, margin of best, met]``; margin > 0: inside the bound."""
    rows = []
    for key, v in best["constraints"].items():
        name, op, bound = key.rsplit(" ", 2)
        b = float(bound)
        margin = (b - v if op == "le" else v - b) if v is not None and math.isfinite(v) else float("nan")
        met = ("html", "<span class='ok'>met</span>") if margin >= 0 else ("html", "<span class='bad'>violated</span>")
        bound_text = f"{'<=' if op == 'le' else '>='} {bound}"
        rows.append([name, units.get(key, ""), bound_text, base["constraints"].get(key), v, margin, met])
    return rows


@deterministic
def write_tune_report(
    name: str, rows: list, importance: tuple, scores: tuple, params: list, path: str, *, units: "dict | None" = None
) -> int:
    """Write the tuning report: ``rows`` (one per trial, ``analysis.tune.output.trial_rows``), ``importance``
    ``(method, {label: value})``, ``scores`` ``(best, base)`` (``analysis.tune.score.score``), ``params``
    ``[[label, base, best, searched], ...]`` (``analysis.tune.output._parameter_rows``: the key's value for both, the
    searched number with its range and a flag at a bound), ``units`` ``{term or constraint label: unit}``.
    Returns the size in bytes."""
    units = units or {}
    method, imp = importance
    best, base = scores
    n_done = sum(r["state"] == "COMPLETE" for r in rows)
    n_feas = sum(bool(r["state"] == "COMPLETE" and r["feasible"]) for r in rows)
    parts = [
        f"<h1>Tuning {esc(name)}</h1>",
        f"<p>{n_done} complete trials, {n_feas} feasible; best value {num(best['value'])} "
        f"({'feasible' if best['feasible'] else '<b class=bad>infeasible: no trial met every constraint</b>'}).</p>",
        "<h2>Best design beside the base</h2>",
        table(["parameter", "base", "best", "searched (range)"][: max((len(r) for r in params), default=3)], params),
        "<h3>Objective terms</h3>",
        table(
            ["term", "unit", "base", "best"],
            [[k, units.get(k, ""), base["terms"][k], v] for k, v in best["terms"].items()]
            + [["objective", "", base["objective"], best["objective"]]],
        ),
        "<h3>Constraints (margin: how far inside the bound the best design is)</h3>",
        table(["constraint", "unit", "bound", "base", "best", "margin (best)", ""], _constraint_rows(best, base, units))
        if best["constraints"]
        else "<p>No constraints.</p>",
        "<h2>Optimisation history</h2>",
        _history(rows),
        "<h2>Parameter importance</h2>",
    ]
    finite = [v for v in imp.values() if isinstance(v, float) and math.isfinite(v)]
    if n_feas >= MIN_TRIALS_FOR_IMPORTANCE and finite:
        parts.append(_importance(method, imp))
    else:
        parts.append(
            f"<p>Not enough feasible trials for importances ({n_feas}; needs {MIN_TRIALS_FOR_IMPORTANCE}).</p>"
        )
    keys = [k for k in rows[0] if k not in ("eval_s", "busy_s", "duration_s")] if rows else []
    parts.append(details(f"all {len(rows)} trials", table(keys, [[r.get(k) for k in keys] for r in rows])))
    return write_page(path, f"dobtsmc tune: {name}", parts)


def tune_report(
    name: str, rows: list, importance: tuple, scores: tuple, params: list, out: str, *, log=None, units=None
) -> "int | None":
    """:func:`write_tune_report` into ``out/report.html`` (:func:`.page.guarded`: without Bokeh ``log`` is told)."""
    path = os.path.join(out, "report.html")
    return guarded(write_tune_report, log, name, rows, importance, scores, params, path, units=units)
