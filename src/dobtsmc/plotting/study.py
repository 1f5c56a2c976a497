"""Plots of a study's result table: ``dist_<metric>.png`` and ``vs_<param>.png``.

The units on the axes are the metric table's (:mod:`dobtsmc.analysis.metric_table`, the one place that
knows a metric's unit)."""

from __future__ import annotations

import math
import os
import re

import numpy as np

from .comparison import COLORS, LABELS, agg_figure, axis_label
from .order import display_key

__all__ = ["study_units", "plot_study"]


def _safe(name):
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_")


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def study_units(study) -> dict:
    """``{column: unit}`` of a study's metric columns, from the metric table
    (:func:`dobtsmc.analysis.metric_table.column_units`, resolved on DOBTSMC's record of the base scenario)."""
    from ..analysis.metric_table import column_units, scenario_context

    return column_units(study.metric_columns, scenario_context(study.scenario))


def plot_study(table, study, out: str) -> list:
    """``dist_<metric>.png`` (box plot per controller [x summary.by]) and ``vs_<param>.png``.

    ``vs_<param>.png`` has one panel per plotted metric: every ok run as a dot and, for
    a grid parameter, the median per grid value as a line, per controller.  Default
    metrics: every metric column; default parameters: the grid axes with numeric values
    and the non-integer random axes.  ``study``: a :class:`~dobtsmc.analysis.study.Study`.
    Returns the paths written.
    """
    cols = table.to_pydict()
    metrics = study.plots["metrics"] or list(study.metric_columns)
    params = study.plots["params"] or (
        [a.label for a in study.grid if all(_is_num(v) for v in a.values)]
        + [a.label for a in study.random if not a.integer]
    )
    written = []
    units = study_units(study)
    for m in metrics:
        path = _distribution_plot(cols, table.num_rows, study, m, out, units)
        if path:
            written.append(path)
    for p in params:
        if p in cols:
            written.append(_parameter_plot(cols, study, metrics, p, out, units))
    return written


def _column(cols, m, mask):
    return np.array([np.nan if x is None else x for x in np.array(cols[m], dtype=object)[mask]], dtype=float)


def _box_groups(cols, n_rows, study, m):
    """``(groups, labels, colours)``: the finite values of metric ``m`` per controller (x summary.by); a group
    where fewer than half of the runs (failed ones included) have a finite value is left out."""
    ok = np.array([s == "ok" for s in cols["status"]], bool)
    ctl = np.array(cols["controller"], dtype=object)
    keys = list(study.summary_by)
    gvals = (
        sorted({tuple(cols[k][i] for k in keys) for i in range(n_rows)}, key=lambda g: tuple(display_key(x) for x in g))
        if keys
        else [()]
    )
    groups, labels, colors = [], [], []
    for c in study.controllers:
        for g in gvals:
            rows = ctl == c
            for k, x in zip(keys, g):
                rows &= np.array([y == x for y in cols[k]])
            v = _column(cols, m, ok & rows)
            v = v[np.isfinite(v)]
            if v.size == 0 or 2 * v.size < rows.sum():  # a box of fewer than half the runs: not the runs
                continue
            groups.append(v)
            labels.append(LABELS.get(c, c) + "".join(f"\n{k.split('.')[-1]}={x}" for k, x in zip(keys, g)))
            colors.append(COLORS.get(c, "tab:gray"))
    return groups, labels, colors


def _distribution_plot(cols, n_rows, study, m, out, units):
    """``dist_<m>.png``: a box per controller (x summary.by group); ``None`` if no group has a finite value in at
    least half of its runs."""
    groups, labels, colors = _box_groups(cols, n_rows, study, m)
    if not groups:
        return None
    fig = agg_figure(figsize=(max(4.0, 0.9 * len(groups) + 1.5), 3.4), dpi=100)  # no pyplot: its import
    ax = fig.subplots()
    bp = ax.boxplot(groups, patch_artist=True, widths=0.6)
    ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
    for patch, col in zip(bp["boxes"], colors):
        patch.set_facecolor(col)
        patch.set_alpha(0.45)
    ax.set_title(f"{study.name}: {m} ({sum(len(g) for g in groups)} runs)", fontsize=9)
    ax.set_ylabel(axis_label(m, units.get(m, "")), fontsize=8)
    by = "".join(f" x {k}" for k in study.summary_by)
    ax.set_xlabel(f"controller{by}", fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    path = os.path.join(out, f"dist_{_safe(m)}.png")
    fig.savefig(path)
    return path


def _parameter_panel(ax, cols, study, pv, m, is_grid):
    """One panel of ``vs_<param>.png``: the ok runs of metric ``m`` against the parameter values ``pv``."""
    ok = np.array([s == "ok" for s in cols["status"]], bool)
    ctl = np.array(cols["controller"], dtype=object)
    for c in study.controllers:
        mask = ok & (ctl == c)
        x, y = pv[mask], _column(cols, m, mask)
        fin = np.isfinite(x) & np.isfinite(y)
        if not fin.any():
            continue
        col = COLORS.get(c, "tab:gray")
        ax.plot(x[fin], y[fin], ".", ms=3, alpha=0.35, color=col)
        if is_grid:
            ux = np.unique(x[fin])
            med = [np.median(y[fin][x[fin] == u]) for u in ux]
            ax.plot(ux, med, "-o", ms=3, lw=1.2, color=col, label=LABELS.get(c, c))
        else:
            ax.plot([], [], ".", color=col, label=LABELS.get(c, c))


def _parameter_plot(cols, study, metrics, p, out, units):
    """``vs_<p>.png``: one panel per metric."""
    pv = np.array([np.nan if x is None else x for x in cols[p]], dtype=float)
    is_grid = p in {a.label for a in study.grid}
    nm = len(metrics)
    ncol = min(3, nm)
    nrow = math.ceil(nm / ncol)
    fig = agg_figure(figsize=(3.6 * ncol, 2.6 * nrow), dpi=90)
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax, m in zip(axes.ravel(), metrics):
        _parameter_panel(ax, cols, study, pv, m, is_grid)
        ax.set_title(m, fontsize=8)
        ax.set_ylabel(axis_label(m, units.get(m, "")), fontsize=7)
        ax.set_xlabel(p, fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[nm:]:
        ax.set_visible(False)
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    if handles:  # below the panels, never over a trace
        fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=7, frameon=False)
    fig.suptitle(f"{study.name}: metrics against {p}", fontsize=9)
    fig.tight_layout(rect=(0, 0.06 if handles else 0, 1, 1))
    path = os.path.join(out, f"vs_{_safe(p)}.png")
    fig.savefig(path)
    return path
