"""Self-contained interactive HTML reports (Bokeh, the ``report`` extra): one ``report.html`` per
``simulate``, ``sweep``, ``tune`` and ``reproduce`` folder; see docs/report.md.

Beside the matplotlib figures, in the plotting layer: data in, file out; imports nothing
above :mod:`dobtsmc.sim`.  :mod:`.lod` (min/max envelopes in levels of detail, numpy only),
:mod:`.lodjs` (their browser side), :mod:`.page` (the page, Bokeh inlined), :mod:`.run`,
:mod:`.study`, :mod:`.tune`, :mod:`.claims` (one report each; a study's units are
:func:`dobtsmc.plotting.study.metric_unit`'s).
"""

from __future__ import annotations

from .page import MISSING, available

REPORT = "report.html"

__all__ = ["MISSING", "REPORT", "available"]
