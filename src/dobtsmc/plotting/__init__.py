"""The plotting layer (matplotlib, Agg): below runner and report; of analysis it imports only the metric
table (:mod:`dobtsmc.analysis.metric_table`: every metric's unit on an axis).

- :mod:`.comparison`: the primitives (``COLORS``, ``LABELS``, :func:`pyplot`, :func:`decimate` (the one
  min/max decimation of every PNG and of report.html's levels of detail), :func:`envelope`,
  :func:`axis_label`, :func:`legend_outside`) and ``comparison.png`` of
  ``dobtsmc simulate`` (drawn in a helper process by :class:`PlotProcess`).
- :mod:`.study`: the plots of a study's result table (``dobtsmc sweep``).
- :mod:`.paper`: the look-alikes of the paper's Figs. 1-6 and 8-13 (``dobtsmc reproduce``).
- :mod:`.sensing`: the eha-sensing study's bands against Remark 3's lag.
- :mod:`.tracking`: ``tracking.png`` of a run with a reference (x1 and r, |e1| zoomed).
"""

from __future__ import annotations

from .comparison import (
    COLORS,
    LABELS,
    PlotProcess,
    axis_label,
    comparison_figure,
    comparison_panels,
    comparison_plots,
    decimate,
    draw_comparison,
    envelope,
    legend_outside,
    pyplot,
)
from .order import display_key
from .study import plot_study

__all__ = [
    "COLORS",
    "LABELS",
    "PlotProcess",
    "axis_label",
    "comparison_figure",
    "comparison_panels",
    "comparison_plots",
    "decimate",
    "display_key",
    "draw_comparison",
    "envelope",
    "legend_outside",
    "plot_study",
    "pyplot",
]
