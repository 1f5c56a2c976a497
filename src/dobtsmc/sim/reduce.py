"""Reductions of a record in one compiled pass: what a study keeps of a run when it keeps no series.

:func:`reduce_rows` runs over rows ``r0 <= r < r1`` of a record (column 0 the time) and updates an
accumulator per operation, so the rows may come in pieces (a run in chunks) and nothing but the
accumulators outlives them.  Each operation reads one column, or the difference of two (``b >= 0``:
``rec[r, a] - rec[r, b]``, the same subtraction as numpy's of the two columns), over the whole run, the
metrics window ``[w0, w1]`` or up to the settle check's end ``until`` (``prm = (w0, w1, until)``):

* :data:`MINMAX` -- ``[min, max]`` (a band, a range): ``acc[s:s + 3] = min, max, NaN seen``;
* :data:`ABSMAX` -- ``max |v|`` (a peak): ``acc[s:s + 2] = max, NaN seen``;
* :data:`TV` -- the total variation ``sum |v_k - v_(k-1)|`` over consecutive rows, with the first and last
  time: ``acc[s:s + 5] = sum, previous, count, t_first, t_last``;
* :data:`SUMSQ` -- ``sum v^2`` and the count (a root mean square): ``acc[s:s + 2]``;
* :data:`SETTLE` -- reach and stay within ``band`` (``opf``) up to ``until``: ``acc[s:s + 5] = the first time
  after the last sample outside (NaN: none yet), a sample outside seen, waiting for the next sample, the last
  time up to until, the first time``;
* :data:`AGREE` -- how many rows have ``rec[r, a] == sign(rec[r, b])`` (the sign used against the exact sigma),
  and the count: ``acc[s:s + 2]``.

Minima, maxima and counts are exact; the sums run in row order (numpy's pairwise order differs in the last
bits: a relative 1e-15 or so).  :mod:`dobtsmc.analysis.reduced` turns the accumulators into metrics.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "MINMAX",
    "ABSMAX",
    "TV",
    "SUMSQ",
    "SETTLE",
    "AGREE",
    "RUN",
    "WINDOW",
    "UNTIL",
    "WIDTH",
    "new_accumulators",
    "reduce_rows",
]

MINMAX, ABSMAX, TV, SUMSQ, SETTLE, AGREE = range(6)
RUN, WINDOW, UNTIL = range(3)  # which rows an operation reads
WIDTH = {MINMAX: 3, ABSMAX: 2, TV: 5, SUMSQ: 2, SETTLE: 5, AGREE: 2}  # accumulator slots per operation


def new_accumulators(ops: np.ndarray) -> np.ndarray:
    """The accumulators of ``ops`` (rows ``(kind, a, b, slot, rows)``) before any row."""
    size = int(max((o[3] + WIDTH[int(o[0])] for o in ops), default=0))
    acc = np.zeros(size)
    for kind, _, _, s, _ in ops:
        if kind == MINMAX:
            acc[s], acc[s + 1] = math.inf, -math.inf
        elif kind == ABSMAX:
            acc[s] = -math.inf
        elif kind == SETTLE:
            acc[s] = acc[s + 4] = math.nan
    return acc


@njit(cache=True, nogil=True)
def reduce_rows(rec, r0, r1, ops, opf, prm, acc) -> None:
    """Update the accumulators ``acc`` of the operations ``ops`` (``opf``: their bands) with rows ``r0..r1 - 1``."""
    w0, w1, until = prm[0], prm[1], prm[2]
    for r in range(r0, r1):
        t = rec[r, 0]
        sel = (True, t >= w0 and t <= w1, t <= until)
        for i in range(ops.shape[0]):
            kind, a, b, s = ops[i, 0], ops[i, 1], ops[i, 2], ops[i, 3]
            if not sel[ops[i, 4]]:
                continue
            v = rec[r, a] - rec[r, b] if b >= 0 else rec[r, a]
            if kind == 0:  # MINMAX
                if v != v:
                    acc[s + 2] = 1.0
                if v < acc[s]:
                    acc[s] = v
                if v > acc[s + 1]:
                    acc[s + 1] = v
            elif kind == 1:  # ABSMAX
                if v != v:
                    acc[s + 1] = 1.0
                if abs(v) > acc[s]:
                    acc[s] = abs(v)
            elif kind == 2:  # TV
                if acc[s + 2] > 0.0:
                    acc[s] += abs(v - acc[s + 1])
                else:
                    acc[s + 3] = t
                acc[s + 1] = v
                acc[s + 2] += 1.0
                acc[s + 4] = t
            elif kind == 3:  # SUMSQ
                acc[s] += v * v
                acc[s + 1] += 1.0
            elif kind == 4:  # SETTLE
                if acc[s + 4] != acc[s + 4]:  # the first row's time
                    acc[s + 4] = t
                if abs(v) > opf[i]:
                    acc[s + 1] = 1.0
                    acc[s + 2] = 1.0
                    acc[s] = math.nan
                elif acc[s + 2] == 1.0:
                    acc[s] = t
                    acc[s + 2] = 0.0
                acc[s + 3] = t
            else:  # AGREE
                c = rec[r, b]
                sg = 1.0 if c > 0.0 else (-1.0 if c < 0.0 else (0.0 if c == 0.0 else math.nan))
                if rec[r, a] == sg:
                    acc[s] += 1.0
                acc[s + 1] += 1.0
