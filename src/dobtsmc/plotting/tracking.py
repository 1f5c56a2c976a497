"""``tracking.png`` of ``dobtsmc simulate`` with a reference: x1 and r together, |e1| zoomed (log axis).

Data in, file out: the results of a run with ``[reference]`` (docs/tracking.md); imports numpy
and the primitives of :mod:`.comparison` only.
"""

from __future__ import annotations

import os

import numpy as np

from .comparison import COLORS, LABELS, envelope, legend_outside, pyplot

__all__ = ["tracking_plot"]


def tracking_plot(results: dict, folder: str) -> list:
    """``tracking.png`` in ``folder``: ``x1`` of each controller over ``r`` (top), ``|e1| = |x1 - r|`` on a
    log axis (bottom, from 1e-12: the errors of 1e-9 and 1e-1 are both visible).  Returns ``[path]``
    (``[]`` when no result has a reference)."""
    runs = {name: res for name, res in results.items() if "e1" in res.names}
    if not runs:
        return []
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8.0, 6.0), sharex=True)
    first = next(iter(runs.values()))
    unit = first.units.get("x1", "")
    top.plot(*envelope(first.t, first["r"]), color="black", lw=1.2, ls="--", label="r")
    for name, res in runs.items():
        top.plot(*envelope(res.t, res["x1"]), color=COLORS.get(name), lw=0.9, label=LABELS.get(name, name))
        e = np.abs(res["e1"])
        bottom.semilogy(*envelope(res.t, np.maximum(e, 1e-12)), color=COLORS.get(name), lw=0.8)
    top.set_ylabel(f"x1, r [{unit}]" if unit and unit != "1" else "x1, r")
    bottom.set_ylabel(f"|e1| = |x1 - r| [{unit}]" if unit and unit != "1" else "|e1| = |x1 - r|")
    bottom.set_xlabel("t [s]")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    legend_outside(top)
    fig.subplots_adjust(left=0.11, right=0.8, top=0.95, bottom=0.09, hspace=0.12)
    path = os.path.join(folder, "tracking.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
