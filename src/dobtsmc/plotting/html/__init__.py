"""Self-contained interactive HTML reports (Bokeh, a default dependency): one ``report.html`` per
``simulate``, ``sweep``, ``tune`` and ``reproduce`` folder; see docs/report.md.

Beside the matplotlib figures, in the plotting layer: data in, file out; imports nothing
above :mod:`dobtsmc.sim`.  :mod:`.lod` (min/max envelopes in levels of detail, numpy only),
:mod:`.lodjs` (their browser side), :mod:`.page` (the page, Bokeh inlined), :mod:`.run`,
:mod:`.study`, :mod:`.tune`, :mod:`.claims` (one report each; every metric's unit is the metric
table's, :mod:`dobtsmc.analysis.metric_table`).
"""

from __future__ import annotations

from .page import MISSING, available

REPORT = "report.html"

__all__ = ["MISSING", "REPORT", "available"]
