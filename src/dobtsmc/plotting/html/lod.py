"""Min/max envelopes of a uniformly sampled trace, in levels of detail (numpy only).

A level splits the ``n`` samples into ``nb`` consecutive bins (bin ``i`` holds samples
``edges[i] .. edges[i+1] - 1`` with ``edges = (arange(nb + 1) * n) // nb``: every sample is
in exactly one bin, the last one included) and keeps each bin's minimum and maximum, in
the order they occur, so a line through them passes through every extreme: no sample
that sets a bin's band is dropped.  A level with ``nb == n`` is the trace itself.

The report draws the coarsest level that still has about :data:`VISIBLE_BINS` bins in
the visible time span, so zooming in shows finer envelopes, down to the finest level the
file budget allows (:func:`plan_levels`).  The browser rebuilds the points exactly as
:func:`level_points` does.
"""

from __future__ import annotations

import numpy as np

BASE_BINS = 1000  # the coarsest level: the whole run on a plot about 1000 px wide
FACTOR = 4  # each level has FACTOR times the bins of the previous one
VISIBLE_BINS = 800  # the browser picks the coarsest level with at least this many bins in view
BYTES_PER_VALUE = 4 * 4 / 3  # float32, base64


def bin_edges(n: int, nb: int) -> np.ndarray:
    """``nb + 1`` sample indices: bin ``i`` is ``edges[i] <= k < edges[i+1]`` (all ``n`` samples covered)."""
    if n < 1 or not 1 <= nb <= n:
        raise ValueError(f"need 1 <= bins ({nb}) <= samples ({n})")
    return (np.arange(nb + 1, dtype=np.int64) * n) // nb


def _extremes(y: np.ndarray, nb: int) -> tuple:
    """Per bin: minimum, maximum and the index of the first sample at each (``n`` for an all-NaN bin)."""
    n = y.size
    edges = bin_edges(n, nb)
    starts = edges[:-1]
    with np.errstate(invalid="ignore"):
        lo = np.fmin.reduceat(y, starts)
        hi = np.fmax.reduceat(y, starts)
    sizes = np.diff(edges)
    idx = np.arange(n)
    first_lo = np.minimum.reduceat(np.where(y == np.repeat(lo, sizes), idx, n), starts)
    first_hi = np.minimum.reduceat(np.where(y == np.repeat(hi, sizes), idx, n), starts)
    return lo, hi, first_lo, first_hi


def _coarsen(ext: tuple, m: int, n: int) -> tuple:
    """The extremes of bins of ``m`` consecutive bins (the levels nest: ``bin_edges(n, nb)[m * i] ==
    bin_edges(n, nb // m)[i]``), without another pass over the samples."""
    lo, hi, first_lo, first_hi = (a.reshape(-1, m) for a in ext)
    with np.errstate(invalid="ignore"):
        clo, chi = np.fmin.reduce(lo, axis=1), np.fmax.reduce(hi, axis=1)
    flo = np.where(lo == clo[:, None], first_lo, n).min(axis=1)
    fhi = np.where(hi == chi[:, None], first_hi, n).min(axis=1)
    return clo, chi, flo, fhi


def _pack(ext: tuple) -> np.ndarray:
    lo, hi, first_lo, first_hi = ext
    lo_first = first_lo <= first_hi
    out = np.empty((lo.size, 2), dtype=np.float32)
    out[:, 0] = np.where(lo_first, lo, hi)
    out[:, 1] = np.where(lo_first, hi, lo)
    return out.ravel()


def envelope_level(y: np.ndarray, nb: int) -> np.ndarray:
    """The level of ``nb`` bins of ``y``: ``float32`` values, two per bin (its extremes in time order),
    or ``y`` itself (one per sample) when ``nb == len(y)``.  NaN samples are ignored (an all-NaN bin is NaN)."""
    y = np.asarray(y, dtype=np.float64)
    bin_edges(y.size, nb)  # checks nb
    return y.astype(np.float32) if nb == y.size else _pack(_extremes(y, nb))


def level_points(values: np.ndarray, nb: int, n: int, t0: float, dt: float) -> tuple:
    """The drawn points ``(x, y)`` of a level: a bin's first extreme at its first sample's time, its
    second at its last sample's time (one point per sample when ``nb == n``)."""
    edges = bin_edges(n, nb)
    if nb == n:
        return t0 + dt * np.arange(n), np.asarray(values, dtype=np.float64)
    x = np.empty(2 * nb)
    x[0::2] = t0 + dt * edges[:-1]
    x[1::2] = t0 + dt * (edges[1:] - 1)
    return x, np.asarray(values, dtype=np.float64)


def plan_levels(n: int, n_traces: int, data_budget: float, full_rate: bool = False) -> list:
    """Bins per level, coarse to fine: :data:`BASE_BINS` times powers of :data:`FACTOR` while all levels
    of all ``n_traces`` traces fit ``data_budget`` bytes; ``full_rate`` adds the trace itself (``n``).

    A trace of at most ``2 * BASE_BINS`` samples is stored as is (one level, ``n``).
    """
    if n <= 2 * BASE_BINS:
        return [n]
    per_trace = data_budget / max(1, n_traces) / BYTES_PER_VALUE  # values each trace may use
    levels, used, nb = [], 0, BASE_BINS
    while 2 * nb < n:  # an envelope of nb bins is cheaper than the trace itself
        if levels and used + 2 * nb > per_trace:
            break
        levels.append(nb)
        used += 2 * nb
        nb *= FACTOR
    else:
        if used + n <= per_trace:  # the next level would be the trace itself, and it fits
            levels.append(n)
    if full_rate and levels[-1] != n:
        levels.append(n)
    return levels


def trace_levels(y: np.ndarray, levels: list) -> list:
    """``[(nb, values)]`` of :func:`envelope_level` for every bin count in ``levels`` (coarse to fine): the
    finest envelope from the samples, each coarser one from the next finer when it divides it."""
    y = np.asarray(y, dtype=np.float64)
    n = y.size
    out, ext, prev = {}, None, None
    for nb in sorted(levels, reverse=True):
        if nb == n:
            out[nb] = y.astype(np.float32)
            continue
        ext = _coarsen(ext, prev // nb, n) if ext is not None and prev % nb == 0 else _extremes(y, nb)
        prev = nb
        out[nb] = _pack(ext)
    return [(nb, out[nb]) for nb in levels]
