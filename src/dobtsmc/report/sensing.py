"""The ``eha-sensing`` study per sign source: x1, x2 and u bands against Remark 3's lag m.

``dobtsmc sweep eha-sensing --out DIR`` runs the study (sign source exact, Remark 3 with
tau = m Ts for m in 1 .. 64, eq. (32)'s observer; 10 noise seeds each) and writes a plot
pooled over the sources.  This module reads its ``results.parquet`` and draws one line per
source::

    python -m dobtsmc.report.sensing DIR                # writes DIR/bands_vs_lag.png, prints the table
    python -m dobtsmc.report.sensing DIR --out fig.png

The study's grid is a full product, so "exact" and "observer" (which ignore the lag) are
run at every m; their rows at the smallest m are read (the others are the same runs) and
drawn as horizontal lines.  A band is the half-width max |.| over the metrics window;
each point is the median over the noise seeds, the shaded range reaches the worst seed.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from ..errors import ConfigError

__all__ = [
    "SOURCE",
    "LAG",
    "SEED",
    "BANDS",
    "STYLE",
    "FIGURE",
    "sensing_table",
    "plot_sensing",
    "table_markdown",
    "main",
]

SOURCE, LAG, SEED = "controller.sign", "controller.sign_lag", "noise.seed"
# (metric prefix, axis label, scale to the plotted unit, the paper's value, the target)
BANDS = (
    ("x1_band", "x1 band (mm)", 1e3, 0.3, 0.1),
    ("x2_band", "x2 band (mm/s)", 1e3, None, 2.3),
    ("u_band", "u band (V)", 1.0, None, 0.3),
)
STYLE = {
    "exact": ("k", "exact sign (idealised)"),
    "remark3": ("tab:red", "Remark 3, tau = m Ts"),
    "observer": ("tab:blue", "eq. (32) observer"),
}
FIGURE = "bands_vs_lag.png"


def sensing_table(results_path: str) -> dict:
    """``{source: {m: {metric: (median, worst)}}}`` from a sweep's ``results.parquet``.

    ``metric`` is ``x1_band``, ``x2_band``, ``u_band`` (half-widths, SI units),
    ``u_tv_per_s`` or ``sign_agreement`` (for these two the "worst" is the maximum).
    Sources that ignore the lag (exact, observer) get one entry, at their smallest m.
    """
    import pyarrow.parquet as pq

    cols = pq.read_table(results_path).to_pydict()
    missing = [k for k in (SOURCE, LAG, SEED, "status") if k not in cols]
    if missing:
        raise ConfigError("results", results_path, f"is not an eha-sensing sweep (no column {missing[0]!r})")
    rows = [dict(zip(cols, vals)) for vals in zip(*cols.values())]
    out: dict = {}
    for src in dict.fromkeys(r[SOURCE] for r in rows):
        mine = [r for r in rows if r[SOURCE] == src and r["status"] == "ok"]
        lags = sorted({int(r[LAG]) for r in mine})
        if src != "remark3":
            lags = lags[:1]
        out[src] = {m: _point([r for r in mine if int(r[LAG]) == m]) for m in lags}
    return out


def _point(rows: list) -> dict:
    """Median and worst over the seeds of each band's half-width, the u TV and the sign agreement."""
    p = {}
    for key, *_ in BANDS:
        hw = [max(abs(r[f"{key}_lo"]), abs(r[f"{key}_hi"])) for r in rows]
        p[key] = (float(np.median(hw)), float(np.max(hw)))
    for key in ("u_tv_per_s", "sign_agreement"):
        v = [r[key] for r in rows if r.get(key) is not None]
        p[key] = (float(np.median(v)), float(np.max(v))) if v else (float("nan"), float("nan"))
    p["n"] = len(rows)
    return p


def plot_sensing(table: dict, path: str) -> str:
    """Three panels (x1, x2, u bands) against m on a log axis (:func:`dobtsmc.plotting.sensing_figure`)."""
    from ..plotting.sensing import sensing_figure

    return sensing_figure(table, path, BANDS, STYLE)


def table_markdown(table: dict) -> str:
    """The table of docs/sensing.md: one row per (source, m); median / worst."""
    rows = ["| sign source | x1 (mm) | x2 (mm/s) | u (V) | u TV (1/s) | agreement |", "|---|---|---|---|---|---|"]
    for src, pts in table.items():
        for m, p in pts.items():
            name = f"Remark 3, m = {m}" if src == "remark3" else STYLE.get(src, (None, src))[1]
            cells = [f"{p[k][0] * s:.3g} / {p[k][1] * s:.3g}" for k, _, s, *_ in BANDS]
            rows.append(
                f"| {name} | " + " | ".join(cells) + f" | {p['u_tv_per_s'][0]:.3g} | {p['sign_agreement'][0]:.2f} |"
            )
    return "\n".join(rows)


def main(argv=None) -> int:
    """``python -m dobtsmc.report.sensing DIR [--out PNG]``: the figure and the table of a sweep folder."""
    ap = argparse.ArgumentParser(prog="python -m dobtsmc.report.sensing", description=__doc__.split("\n")[0])
    ap.add_argument("sweep", help="output folder of `dobtsmc sweep eha-sensing`")
    ap.add_argument("--out", help=f"figure path (default: SWEEP/{FIGURE})")
    args = ap.parse_args(argv)
    results = os.path.join(args.sweep, "results.parquet")
    if not os.path.isfile(results):
        print(
            f"error: sweep = {args.sweep!r}: has no results.parquet; run `dobtsmc sweep eha-sensing --out "
            f"{args.sweep}` first",
            file=sys.stderr,
        )
        return 2
    try:
        table = sensing_table(results)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = plot_sensing(table, args.out or os.path.join(args.sweep, FIGURE))
    print(table_markdown(table))
    print(f"figure: {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
