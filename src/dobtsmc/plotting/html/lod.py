"""A trace in levels of detail for report.html (numpy only): each level is :func:`~dobtsmc.plotting.decimate`.

A level of ``nb`` bins is :func:`~dobtsmc.plotting.decimate` of the trace with ``nmax = nb``: the first
and the last sample, and between them one point per bin of equal width in time at the bin's centre
with the bin's minimum and maximum, so no extreme is dropped anywhere in the run (the last sample
included).  A level with ``nb == n`` is the trace itself.  How a level is drawn (:data:`STYLES`):

- ``"line"``: a line through each bin's two extremes (:func:`~dobtsmc.plotting.comparison.envelope_order`);
- ``"band"``: the band between each bin's minimum and maximum, filled (a signal whose chattering fills
  its whole range, such as ``v``: a line through its extremes would be a block of solid colour);
- ``"density"``: the mean per bin (:func:`~dobtsmc.plotting.comparison.bin_means`): the step density of a
  sign lane (``sgn_used``: the mean sign, from -1 to +1);
- ``"absmax"``: the largest ``|y|`` per bin, for a view on a log axis.

The report draws the coarsest level that still has about :data:`VISIBLE_BINS` bins in the visible
time span, so zooming in shows finer envelopes, down to the finest level the file budget allows
(:func:`plan_levels`).  The browser places the points exactly as :func:`level_points` does.
"""

from __future__ import annotations

import numpy as np

from ..comparison import bin_centres, bin_means, decimate, envelope_order, sample_bins

__all__ = [
    "shared_bins",
    "BASE_BINS",
    "FACTOR",
    "VISIBLE_BINS",
    "BYTES_PER_VALUE",
    "STYLES",
    "SOLID",
    "values_per_level",
    "level_values",
    "level_points",
    "is_solid",
    "is_sign",
    "plan_levels",
    "trace_levels",
]

BASE_BINS = 1000  # the coarsest level: the whole run on a plot about 1000 px wide
FACTOR = 4  # each level has FACTOR times the bins of the previous one
VISIBLE_BINS = 800  # the browser picks the coarsest level with at least this many bins in view
BYTES_PER_VALUE = 4 * 4 / 3  # float32, base64
STYLES = ("line", "band", "density", "absmax")
SOLID = 0.1  # a trace whose median bin band (coarsest level) spans more than this fraction of its range is solid


def values_per_level(nb: int, n: int, style: str = "line") -> int:
    """How many values a level of ``nb`` bins stores (the trace itself: ``n``)."""
    if nb >= n:
        return n
    return 2 * nb + 2 if style in ("line", "band") else nb + 2


@np.errstate(over="ignore", invalid="ignore")  # a diverged run near the float limit: inf, no warning
def level_values(t: np.ndarray, y: np.ndarray, nb: int, style: str = "line", bins: "dict | None" = None) -> np.ndarray:
    """The stored ``float32`` values of the level of ``nb`` bins: the first sample, the bins, the last sample.

    ``line`` / ``band``: two per bin, its extremes in the order a line draws them; ``density``: the mean
    per bin; ``absmax``: the largest ``|y|`` per bin.  ``nb == len(y)``: the samples (``|y|`` for ``absmax``).
    ``bins``: a cache of ``t``'s bins by their count (:func:`shared_bins`), for the traces of one time axis.
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if style not in STYLES:
        raise ValueError(f"style must be one of {', '.join(STYLES)} (got {style!r})")
    if not 1 <= nb <= y.size:
        raise ValueError(f"need 1 <= bins ({nb}) <= samples ({y.size})")
    if style == "absmax":
        y = np.abs(y)
    if nb == y.size:
        return y.astype(np.float32)
    if style == "density":
        return bin_means(t, y, nb, shared_bins(t, nb, bins))[1].astype(np.float32)
    _, lo, hi = decimate(t, y, nb, keep_empty=True, bins=shared_bins(t, nb, bins))
    if style == "absmax":
        return hi.astype(np.float32)
    first = envelope_order(lo[1:-1], hi[1:-1])
    pairs = np.empty((nb, 2))
    pairs[:, 0] = np.where(first, lo[1:-1], hi[1:-1])
    pairs[:, 1] = np.where(first, hi[1:-1], lo[1:-1])
    return np.r_[y[0], pairs.ravel(), y[-1]].astype(np.float32)


def level_points(values: np.ndarray, nb: int, n: int, t0: float, t1: float) -> tuple:
    """The drawn points ``(x, y)`` of a stored level: the first sample at ``t0``, each bin's values at its
    centre, the last sample at ``t1`` (every sample at its time when ``nb == n``)."""
    values = np.asarray(values, dtype=np.float64)
    if nb >= n:
        return (t0 + (t1 - t0) / (n - 1) * np.arange(n) if n > 1 else np.array([t0])), values
    per_bin = (values.size - 2) // nb
    x = np.r_[t0, np.repeat(bin_centres(t0, t1, nb), per_bin), t1]
    return x, values


@np.errstate(over="ignore", invalid="ignore")  # a diverged run near the float limit: inf, no warning
def is_solid(t: np.ndarray, y: np.ndarray, bins: "dict | None" = None) -> bool:
    """Whether a line through the extremes of :data:`BASE_BINS` bins fills its plot: the median bin's band
    spans more than :data:`SOLID` of the trace's range (a chattering switching signal)."""
    y = np.asarray(y, dtype=np.float64)
    fin = y[np.isfinite(y)]
    if y.size <= 2 * BASE_BINS or fin.size == 0:
        return False
    span = float(fin.max() - fin.min())
    if not span > 0:
        return False
    _, lo, hi = decimate(t, y, BASE_BINS, bins=shared_bins(t, BASE_BINS, bins))
    with np.errstate(invalid="ignore"):
        width = np.nanmedian(hi[1:-1] - lo[1:-1])
    return bool(width > SOLID * span)


def is_sign(y: np.ndarray) -> bool:
    """A sign lane: every finite value is -1, 0 or +1."""
    fin = np.asarray(y)[np.isfinite(y)]
    return fin.size > 0 and bool(np.all((fin == 1.0) | (fin == -1.0) | (fin == 0.0)))


def plan_levels(n: int, n_traces: int, data_budget: float, full_rate: bool = False) -> list:
    """Bins per level, coarse to fine: :data:`BASE_BINS` times powers of :data:`FACTOR` while all levels
    of all ``n_traces`` traces fit ``data_budget`` bytes; ``full_rate`` adds the trace itself (``n``).

    A trace of at most ``2 * BASE_BINS`` samples is stored as is (one level, ``n``).
    """
    if n <= 2 * BASE_BINS:
        return [n]
    per_trace = data_budget / max(1, n_traces) / BYTES_PER_VALUE  # values each trace may use
    levels, used, nb = [], 0, BASE_BINS
    while 2 * nb + 2 < n:  # an envelope of nb bins is cheaper than the trace itself
        if levels and used + 2 * nb + 2 > per_trace:
            break
        levels.append(nb)
        used += 2 * nb + 2
        nb *= FACTOR
    else:
        if used + n <= per_trace:  # the next level would be the trace itself, and it fits
            levels.append(n)
    if full_rate and levels[-1] != n:
        levels.append(n)
    return levels


def trace_levels(t: np.ndarray, y: np.ndarray, levels: list, style: str = "line", bins: "dict | None" = None) -> list:
    """``[(nb, values)]`` of :func:`level_values` for every bin count in ``levels`` (coarse to fine)."""
    return [(nb, level_values(t, y, nb, style, bins)) for nb in levels]


def shared_bins(t: np.ndarray, nb: int, cache: "dict | None") -> "tuple | None":
    """``t``'s bins of ``nb`` (:func:`~dobtsmc.plotting.comparison.sample_bins`), kept in ``cache`` by ``nb`` (the
    traces of one time axis share them); ``None`` (computed by the caller) without a cache or for a short ``t``."""
    if cache is None or t.size <= nb + 2:
        return None
    if nb not in cache:
        cache[nb] = sample_bins(np.asarray(t, dtype=np.float64), nb)
    return cache[nb]
