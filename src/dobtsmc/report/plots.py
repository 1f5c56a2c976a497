"""Comparison plots (matplotlib, Agg).  Long signals are drawn as a min/max envelope."""
from __future__ import annotations

import numpy as np

COLORS = {"tsmc": "tab:green", "esosmc": "tab:blue", "dobtsmc": "tab:red"}
LABELS = {"tsmc": "TSMC", "esosmc": "ESOSMC", "dobtsmc": "DOBTSMC"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def envelope(t, y, nmax=3000):
    """Decimate to at most ~2*nmax points keeping each bin's min and max (chattering stays visible)."""
    t = np.asarray(t)
    y = np.asarray(y)
    if t.size <= 2 * nmax:
        return t, y
    nb = nmax
    k = t.size // nb
    tt = t[: nb * k].reshape(nb, k)
    yy = y[: nb * k].reshape(nb, k)
    lo = yy.argmin(1)
    hi = yy.argmax(1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    r = np.arange(nb)
    ts = np.stack([tt[r, first], tt[r, second]], 1).ravel()
    ys = np.stack([yy[r, first], yy[r, second]], 1).ravel()
    return ts, ys


def axis_label(name, unit):
    """``"x1 (m)"``; dimensionless signals get ``"(-)"``."""
    return f"{name} ({'-' if unit in ('1', '', None) else unit})"


def comparison_plots(results, folder):
    """The standard figure of ``dobtsmc simulate``: |x1| (log axis), x2, u, sigma and estimation error.

    One PNG (``comparison.png``) with a panel per signal, every axis labelled with its
    units, one legend above the panels (never over a trace); fixed margins and one savefig
    keep it fast.
    """
    import os

    plt = _plt()
    first = next(iter(results.values()))
    units = first.units
    with_hat = {k: r for k, r in results.items() if any(n.endswith("_hat") for n in r.names)}
    hats = [n for n in next(iter(with_hat.values())).names if n.endswith("_hat")] if with_hat else []
    panels = [("|x1|", results, lambda r: np.abs(r["x1"]), units["x1"], True),
              ("x2", results, lambda r: r["x2"], units["x2"], False),
              ("control u", results, lambda r: r["u"], units["u"], False),
              ("sliding variable sigma", results, lambda r: r["sigma"], units["sigma"], False)]
    if hats:
        true = hats[0][:-4]
        panels.append((f"{true}_hat - {true}", with_hat, lambda r: r[hats[0]] - r[true], units[true], False))
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.0 * len(panels) + 0.4), dpi=90, sharex=True)
    for ax, (title, res_set, get, unit, log) in zip(axes, panels):
        lowest = np.inf
        for name, res in res_set.items():
            ts, ys = envelope(res.t, get(res), nmax=600)
            if log:
                pos = ys[ys > 0]
                lowest = min(lowest, float(pos.min())) if pos.size else lowest
            ax.plot(ts, ys, lw=0.8, color=COLORS.get(name), label=LABELS.get(name, name), antialiased=False)
        if log:
            ax.set_yscale("log")
            if np.isfinite(lowest):
                ax.set_ylim(bottom=max(lowest * 0.5, 1e-300))
        ax.set_ylabel(axis_label(title, unit), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)", fontsize=8)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8, frameon=False)
    top = 1.0 - 0.35 / (2.0 * len(panels) + 0.4)
    fig.subplots_adjust(left=0.11, right=0.98, bottom=0.06, top=top, hspace=0.12)
    path = os.path.join(folder, "comparison.png")
    fig.savefig(path)
    plt.close(fig)
    return [path]


def legend_outside(ax, *, extra=None, fontsize=8):
    """A legend to the right of the axes (never over a trace); ``extra``: more axes (twinx) to include."""
    handles, labels = ax.get_legend_handles_labels()
    for other in extra or ():
        h, lab = other.get_legend_handles_labels()
        handles += h
        labels += lab
    return ax.legend(handles, labels, loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=fontsize,
                     frameon=False)
