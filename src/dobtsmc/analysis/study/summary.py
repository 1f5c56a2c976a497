"""Summaries of a result table: median and worst per controller (and ``summary.by`` group)."""

from __future__ import annotations

import csv
import io
import math
import os

import numpy as np

from ..._io import atomic_write_text
from ...plotting.order import display_key
from .model import Study


def _worst(metric, v):
    """``min`` for lower band edges (``*_lo``), else ``max``: the direction that is worse."""
    return float(np.min(v)) if metric.endswith("_lo") else float(np.max(v))


def summarize(table, study: Study) -> list:
    """Per controller (and ``summary.by`` values): median and worst of each metric column.

    ``n_ok`` counts rows with a value, ``n_nan`` values that are NaN (e.g. a settle time
    never reached; they are left out of median and worst), ``n_failed`` failed rows.
    """
    cols = table.to_pydict()
    status = np.array(cols["status"], dtype=object)
    keys = ["controller"] + list(study.summary_by)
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
            if v.size == 0:
                continue
            fin = v[~np.isnan(v)]
            row = dict(zip(keys, g))
            row.update(
                metric=m,
                n_ok=int(v.size),
                n_failed=n_failed,
                n_nan=int(v.size - fin.size),
                median=float(np.median(fin)) if fin.size else float("nan"),
                worst=_worst(m, fin) if fin.size else float("nan"),
            )
            out.append(row)
    return out


def _fmt(v):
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
                "| metric | median | worst | n | NaN | failed |",
                "|---|---:|---:|---:|---:|---:|",
            ]
        lines.append(
            f"| {row['metric']} | {_fmt(row['median'])} | {_fmt(row['worst'])} | {row['n_ok']} | "
            f"{row['n_nan']} | {row['n_failed']} |"
        )
    return "\n".join(lines).strip() + "\n"


def write_summary(summary: list, study: Study, out: str) -> None:
    """``summary.csv`` (long format) and ``summary.md``."""
    keys = ["controller"] + list(study.summary_by) + ["metric", "n_ok", "n_failed", "n_nan", "median", "worst"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for row in summary:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write_text(os.path.join(out, "summary.csv"), buf.getvalue())
    md = summary_markdown(summary, study)
    atomic_write_text(os.path.join(out, "summary.md"), md)
