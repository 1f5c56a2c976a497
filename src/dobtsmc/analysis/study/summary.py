"""Summaries of a result table: median and worst per controller (and ``summary.by`` group), each metric
with its unit (the metric table's), and no statistic over fewer than half of the runs."""

from __future__ import annotations

import csv
import io
import math
import os

import numpy as np

from ..._io import atomic_write_text
from ...plotting.order import display_key
from .model import Study

__all__ = ["not_counted", "summarize", "summary_markdown", "write_summary"]


def _worst(metric, v):
    """``min`` for lower band edges (``*_lo``), else ``max``: the direction that is worse."""
    return float(np.min(v)) if metric.endswith("_lo") else float(np.max(v))


def not_counted(n_runs: int, n_finite: int, n_nan: int, n_failed: int) -> str:
    """``""`` when a statistic over ``n_finite`` of ``n_runs`` values counts (at least half of the runs have
    a finite value), else why not: ``"n/a: 93 of 100 NaN"``, ``"n/a: 60 of 100 failed, 33 NaN"``."""
    if n_runs > 0 and 2 * n_finite >= n_runs:
        return ""
    parts = [f"{n_failed} of {n_runs} failed"] if n_failed else []
    if n_nan:
        parts.append(f"{n_nan} NaN" if parts else f"{n_nan} of {n_runs} NaN")
    return "n/a: " + (", ".join(parts) if parts else f"no value in {n_runs} runs")


def _units(study: Study) -> dict:
    from ..metric_table import column_units, scenario_context

    return column_units(study.metric_columns, scenario_context(study.scenario))


def summarize(table, study: Study) -> list:
    """Per controller (and ``summary.by`` values): median and worst of each metric column, with its unit
    (the metric table's).

    ``n_ok`` counts rows with a value, ``n_nan`` values that are NaN (e.g. a settle time
    never reached; they are left out of median and worst), ``n_failed`` failed rows.  A median or a
    worst over fewer than half of the group's runs would describe the few that finished, not the
    runs: then both are ``None`` and ``na`` says why (``"n/a: 93 of 100 NaN"``, :func:`not_counted`).
    A metric no finished row of the group has (a DOB error for TSMC) is left out.
    """
    cols = table.to_pydict()
    status = np.array(cols["status"], dtype=object)
    keys = ["controller"] + list(study.summary_by)
    units = _units(study)
    groups = {}
    for i in range(table.num_rows):
        groups.setdefault(tuple(cols[k][i] for k in keys), []).append(i)
    corder = {c: j for j, c in enumerate(study.controllers)}
    out = []
    for g in sorted(groups, key=lambda g: (corder.get(g[0], 99),) + tuple(display_key(x) for x in g[1:])):
        idx = np.array(groups[g])
        ok = idx[status[idx] == "ok"]
        n_failed = int(len(idx) - len(ok))
        for m in study.metric_columns:
            vals = [cols[m][i] for i in ok]
            v = np.array([x for x in vals if x is not None], dtype=np.float64)
            if v.size == 0 and ok.size:  # not this controller's metric
                continue
            fin = v[~np.isnan(v)]
            na = not_counted(len(idx), int(fin.size), int(v.size - fin.size), n_failed)
            row = dict(zip(keys, g))
            row.update(
                metric=m,
                unit=units.get(m, ""),
                n_ok=int(v.size),
                n_failed=n_failed,
                n_nan=int(v.size - fin.size),
                median=None if na else float(np.median(fin)),
                worst=None if na else _worst(m, fin),
                na=na,
            )
            out.append(row)
    return out


def _fmt(v):
    if v is None:
        return "-"
    return "nan" if isinstance(v, float) and math.isnan(v) else f"{v:.4g}"


def summary_markdown(summary: list, study: Study) -> str:
    """The summary as Markdown: one table per controller (and ``summary.by`` group)."""
    keys = ["controller"] + list(study.summary_by)
    lines = [f"# {study.name}: {study.n_runs} runs x {len(study.controllers)} controllers", ""]
    if study.description:
        lines += [study.description, ""]
    current = None
    for row in summary:
        g = tuple(row[k] for k in keys)
        if g != current:
            current = g
            head = row["controller"] + "".join(f", {k} = {row[k]}" for k in study.summary_by)
            lines += [
                "",
                f"## {head}",
                "",
                "| metric | unit | median | worst | n | NaN | failed |",
                "|---|---|---:|---:|---:|---:|---:|",
            ]
        stats = f"{row['na']} | |" if row.get("na") else f"{_fmt(row['median'])} | {_fmt(row['worst'])} |"
        lines.append(
            f"| {row['metric']} | {row.get('unit', '')} | {stats} {row['n_ok']} | {row['n_nan']} | {row['n_failed']} |"
        )
    return "\n".join(lines).strip() + "\n"


def write_summary(summary: list, study: Study, out: str) -> None:
    """``summary.csv`` (long format) and ``summary.md``."""
    keys = (
        ["controller"]
        + list(study.summary_by)
        + ["metric", "unit", "n_ok", "n_failed", "n_nan", "median", "worst", "na"]
    )
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for row in summary:
        w.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write_text(os.path.join(out, "summary.csv"), buf.getvalue())
    md = summary_markdown(summary, study)
    atomic_write_text(os.path.join(out, "summary.md"), md)
