"""Re-export of the plotting layer (:mod:`dobtsmc.plotting`) for the report sections.

``_plt`` is the old name of :func:`dobtsmc.plotting.pyplot`, kept while the report modules
still import it; new code imports from :mod:`dobtsmc.plotting`.
"""
from __future__ import annotations

from ..plotting import (COLORS, LABELS, PlotProcess, axis_label, comparison_figure, comparison_panels,  # noqa: F401
                        comparison_plots, draw_comparison, envelope, legend_outside, pyplot)

_plt = pyplot
