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


def comparison_plots(results, folder):
    """The standard figure of ``dobtsmc simulate``: x1, x2, u, sigma and estimation error.

    One PNG (``comparison.png``) with a panel per signal; one savefig keeps it fast.
    """
    import os

    plt = _plt()
    with_hat = {k: r for k, r in results.items() if any(n.endswith("_hat") for n in r.names)}
    hats = [n for n in next(iter(with_hat.values())).names if n.endswith("_hat")] if with_hat else []
    panels = [("x1", "x1", results, None), ("x2", "x2", results, None), ("u", "control u", results, None),
              ("sigma", "sliding variable sigma", results, None)]
    if hats:
        true = hats[0][:-4]
        panels.append((hats[0], f"estimation error {true}_hat - {true}", with_hat,
                       lambda r: r[hats[0]] - r[true]))
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.2 * len(panels)), dpi=90, sharex=True)
    for ax, (sig, title, res_set, tr) in zip(axes, panels):
        for name, res in res_set.items():
            y = tr(res) if tr else res[sig]
            ts, ys = envelope(res.t, y, nmax=600)
            ax.plot(ts, ys, lw=0.8, color=COLORS.get(name), label=LABELS.get(name, name), antialiased=False)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    path = os.path.join(folder, "comparison.png")
    fig.savefig(path)
    plt.close(fig)
    return [path]
