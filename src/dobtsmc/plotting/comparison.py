"""Plot primitives (colours, labels, pyplot, envelopes, legends) and ``comparison.png``.

matplotlib (Agg).  Long signals are drawn as a min/max envelope.  This module imports
numpy only (matplotlib when drawing): :class:`PlotProcess` runs this file as a script in a
helper process that must not import dobtsmc or numba, so the primitives live here.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

__all__ = [
    "COLORS",
    "LABELS",
    "pyplot",
    "agg_figure",
    "decimate",
    "sample_bins",
    "bin_centres",
    "bin_means",
    "envelope_order",
    "envelope_line",
    "envelope",
    "axis_label",
    "comparison_panels",
    "LANES",
    "DEFAULT_LAYOUT",
    "panel_layout",
    "comparison_figure",
    "draw_comparison",
    "comparison_plots",
    "PlotProcess",
    "legend_outside",
]

if TYPE_CHECKING:  # matplotlib is imported lazily (pyplot()), in the process that draws
    import matplotlib.figure
    import matplotlib.legend

COLORS = {"tsmc": "tab:green", "esosmc": "tab:blue", "dobtsmc": "tab:red"}
LABELS = {"tsmc": "TSMC", "esosmc": "ESOSMC", "dobtsmc": "DOBTSMC"}


def pyplot() -> ModuleType:  # matplotlib.pyplot
    """``matplotlib.pyplot`` with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def agg_figure(**kw) -> "matplotlib.figure.Figure":
    """A figure on the Agg canvas, made without pyplot (its import, the backend machinery and the figure
    manager cost the helper process about 0.2 s; nothing here is shown): nothing to close, it is freed with
    its last reference."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def _bin_index(t: np.ndarray, nbins: int) -> np.ndarray:
    """The bin of each sample among ``nbins`` bins of equal width in time over ``[t[0], t[-1]]`` (bin ``i``:
    ``t[0] + i w <= t < t[0] + (i + 1) w``, ``w = (t[-1] - t[0]) / nbins``; the last sample in the last bin)."""
    span = float(t[-1] - t[0])
    if not span > 0:
        return np.zeros(t.size, dtype=np.int64)
    idx = np.floor((t - t[0]) * (nbins / span)).astype(np.int64)
    return np.clip(idx, 0, nbins - 1)


def decimate(t, y, nmax: int, *, keep_empty: bool = False, bins=None) -> "tuple[np.ndarray, np.ndarray, np.ndarray]":
    """The min/max decimation of a trace to at most ``nmax + 2`` points: ``(t_out, y_min, y_max)``.

    ``t_out[0] = t[0]`` and ``t_out[-1] = t[-1]`` are the first and the last samples themselves
    (``y_min = y_max =`` their values); between them one point per bin of ``nmax`` bins of equal
    width in time over the whole run, at the bin's centre, with the minimum and the maximum of the
    samples in the bin (NaN samples ignored; a bin without samples is left out, or with ``keep_empty`` kept
    as NaN, so that bin ``i`` is point ``i + 1``).  Every sample is in
    one bin, the last one included, so no extreme is dropped anywhere in the run.  A trace of at most
    ``nmax + 2`` samples is returned as it is (``y_min = y_max = y``).  ``t`` must be non-decreasing.
    ``bins``: :func:`sample_bins` of this ``t`` and ``nmax`` (traces of one time axis share it), else computed.

    >>> t = np.linspace(0.0, 8.0, 8001); y = np.zeros_like(t); y[-2] = 5.0
    >>> tt, lo, hi = decimate(t, y, 3000)
    >>> print(tt.size, tt[0], tt[-1], hi.max())
    3002 0.0 8.0 5.0
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"t and y must be 1-D of the same length (got {t.shape} and {y.shape})")
    nmax = int(nmax)
    if nmax < 1:
        raise ValueError(f"nmax must be at least 1 (got {nmax})")
    if t.size <= nmax + 2:
        return t.copy(), y.copy(), y.copy()
    idx, starts = sample_bins(t, nmax) if bins is None else bins
    with np.errstate(invalid="ignore"):
        lo = np.fmin.reduceat(y, starts)
        hi = np.fmax.reduceat(y, starts)
    centre = bin_centres(float(t[0]), float(t[-1]), nmax)
    if keep_empty:
        lo, hi = _spread(lo, idx[starts], nmax), _spread(hi, idx[starts], nmax)
    else:
        centre = centre[idx[starts]]
    return np.r_[t[0], centre, t[-1]], np.r_[y[0], lo, y[-1]], np.r_[y[0], hi, y[-1]]


def sample_bins(t: np.ndarray, nbins: int) -> tuple:
    """``(bin of each sample, first sample of each non-empty bin)`` of :func:`_bin_index`."""
    idx = _bin_index(t, nbins)
    return idx, np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])


def _spread(values: np.ndarray, bins: np.ndarray, nbins: int) -> np.ndarray:
    out = np.full(nbins, np.nan)
    out[bins] = values
    return out


def bin_centres(t0: float, t1: float, nbins: int) -> np.ndarray:
    """The centres of :func:`decimate`'s ``nbins`` bins over ``[t0, t1]`` (report.html computes the same)."""
    return t0 + (np.arange(nbins) + 0.5) * ((t1 - t0) / nbins)


def bin_means(t, y, nmax: int, bins=None) -> "tuple[np.ndarray, np.ndarray]":
    """``(t_out, y_mean)`` over the bins of :func:`decimate` (same points, every bin kept, NaN where empty):
    the step density of a sign lane (the mean of ``sgn`` per bin, -1 to +1); ``bins`` as :func:`decimate`'s."""
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if t.size <= int(nmax) + 2:
        return t.copy(), y.copy()
    idx, starts = sample_bins(t, int(nmax)) if bins is None else bins
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a diverged run's sums may overflow
        sums = np.add.reduceat(np.nan_to_num(y), starts)
        counts = np.add.reduceat(np.isfinite(y).astype(np.float64), starts)
        mean = _spread(sums / counts, idx[starts], int(nmax))
    return np.r_[t[0], bin_centres(float(t[0]), float(t[-1]), int(nmax)), t[-1]], np.r_[y[0], mean, y[-1]]


@np.errstate(over="ignore", invalid="ignore")  # extremes near the float limit (a diverged run): no warning
def envelope_order(y_min: np.ndarray, y_max: np.ndarray) -> np.ndarray:
    """``True`` where a bin of :func:`decimate` is drawn minimum first (the trace rises through it: the next
    bin's middle is above the previous one's), so a line through the bins' extremes follows the trace."""
    mid = 0.5 * (np.asarray(y_min) + np.asarray(y_max))
    if mid.size < 2:
        return np.ones(mid.size, dtype=bool)
    ahead = np.r_[mid[1:], mid[-1]]
    behind = np.r_[mid[0], mid[:-1]]
    return ~(ahead < behind)


def envelope_line(t_out, y_min, y_max) -> tuple:
    """The points ``(x, y)`` of a line through :func:`decimate`'s output: the first and the last sample,
    and per bin its minimum and maximum at the bin's centre (in the order of :func:`envelope_order`), so
    the line spans every bin's band."""
    t_out, y_min, y_max = (np.asarray(a, dtype=np.float64) for a in (t_out, y_min, y_max))
    if t_out.size <= 2:
        return t_out, y_min
    lo, hi = y_min[1:-1], y_max[1:-1]
    first = envelope_order(lo, hi)
    pairs = np.empty((lo.size, 2))
    pairs[:, 0] = np.where(first, lo, hi)
    pairs[:, 1] = np.where(first, hi, lo)
    x = np.r_[t_out[0], np.repeat(t_out[1:-1], 2), t_out[-1]]
    return x, np.r_[y_min[0], pairs.ravel(), y_min[-1]]


def envelope(t, y, nmax=3000) -> tuple:
    """The points ``(x, y)`` that draw ``y(t)`` as a line: the samples themselves when there are at most
    ``2 * nmax + 2``, else :func:`envelope_line` of :func:`decimate` with ``nmax`` bins (chattering stays
    visible as its band, a single-sample spike anywhere is drawn, and the line spans the whole run)."""
    t = np.asarray(t)
    y = np.asarray(y)
    if t.size <= 2 * nmax + 2:
        return t, y
    return envelope_line(*decimate(t, y, nmax))


def axis_label(name: str, unit: "str | None") -> str:
    """``"x1 (m)"``; a pure number (unit ``"1"``) gets ``"(-)"``, no unit (``""`` or ``None``) no brackets."""
    if unit in ("", None):
        return name
    return f"{name} ({'-' if unit == '1' else unit})"


def comparison_panels(results: dict) -> list:
    """The data of ``comparison.png``: ``[(label, unit, log, [(controller, t, y), ...]), ...]`` (envelopes).

    Cheap (numpy only); :func:`draw_comparison` draws it (here or in a helper process).
    """
    first = next(iter(results.values()))
    units, lab = first.units, first.labels
    named = {k: f"{k}, {v}" if v != k else k for k, v in lab.items()}  # "x1, angle": the state's own name too
    with_hat = {k: r for k, r in results.items() if any(n.endswith("_hat") for n in r.names)}
    hats = [n for n in next(iter(with_hat.values())).names if n.endswith("_hat")] if with_hat else []
    spec = [
        (
            "|" + named["x1"].replace(", ", "|, ", 1) + ("" if "," in named["x1"] else "|"),
            results,
            lambda r: np.abs(r["x1"]),
            units["x1"],
            True,
        ),
        (named["x2"], results, lambda r: r["x2"], units["x2"], False),
        ("control u", results, lambda r: r["u"], units["u"], False),
        ("sliding variable sigma", results, lambda r: r["sigma"], units["sigma"], False),
    ]
    if hats:
        true = hats[0][:-4]
        spec.append((f"{true}_hat - {true}", with_hat, lambda r: r[hats[0]] - r[true], units[true], False))
    return [
        (title, unit, log, [(name, *envelope(res.t, get(res), nmax=600)) for name, res in res_set.items()])
        for title, res_set, get, unit, log in spec
    ]


LANES = ("sliding variable sigma",)  # panels drawn as one lane per controller (their traces overlap)
DEFAULT_LAYOUT = (1, 1, 1, 3, 1)  # |x1|, x2, u, sigma of 3 controllers, estimation error


def panel_layout(panels: list) -> tuple:
    """Axes per panel of :func:`comparison_panels` data: one lane per controller for :data:`LANES`."""
    return tuple(len(lines) if title in LANES and len(lines) > 1 else 1 for title, _, _, lines in panels)


def comparison_figure(layout) -> tuple:
    """The empty figure of ``comparison.png`` (``(fig, axes)``): ``layout`` is a number of panels or
    :func:`panel_layout` (a lane is 0.55 of a panel's height)."""
    layout = (1,) * layout if isinstance(layout, int) else tuple(layout)
    ratios = [1.0 if k == 1 else 0.55 for k in layout for _ in range(k)]
    fig = agg_figure(figsize=(8, 2.0 * sum(ratios) + 0.4), dpi=90)
    axes = fig.subplots(
        len(ratios),
        1,
        sharex=True,
        squeeze=False,
        gridspec_kw={"height_ratios": ratios},
    )
    fig.dobtsmc_layout = layout
    return fig, list(axes[:, 0])


def _style_axis(ax, log, lines, lane: bool) -> None:
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

    if log:
        pos = [float(ys[ys > 0].min()) for _, _, ys in lines if (ys > 0).any()]
        ax.set_yscale("log")
        if pos:
            ax.set_ylim(bottom=max(min(pos) * 0.5, 1e-300))
        ax.yaxis.set_major_locator(LogLocator(numticks=6))  # few labels: text layout is the cost
        ax.yaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"1e{np.log10(v):.0f}" if v > 0 else ""))
    else:
        ax.yaxis.set_major_locator(MaxNLocator(3 if lane else 5))
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)


def draw_comparison(panels: list, path: str, figure: "tuple | None" = None) -> str:
    """Draw :func:`comparison_panels` data into the PNG ``path``.

    A panel per signal, every axis labelled with its units, |x1| on a log axis, the sliding
    variable as one lane per controller (their chattering bands would hide each other), one
    legend above the panels (never over a trace); fixed margins and one savefig keep it fast.
    ``figure``: a ``(fig, axes)`` made beforehand by :func:`comparison_figure` (used if its
    layout matches).
    """
    from matplotlib.ticker import MaxNLocator

    layout = panel_layout(panels)
    if figure is not None and getattr(figure[0], "dobtsmc_layout", None) != layout:
        figure = None
    fig, axes = figure or comparison_figure(layout)
    i = 0
    for (title, unit, log, lines), k in zip(panels, layout):
        groups = [[ln] for ln in lines] if k > 1 else [lines]
        for group in groups:
            ax = axes[i]
            i += 1
            for name, ts, ys in group:
                ax.plot(ts, ys, lw=0.8, color=COLORS.get(name), label=LABELS.get(name, name), antialiased=False)
            _style_axis(ax, log, group, k > 1)
            name = LABELS.get(group[0][0], group[0][0])
            label = axis_label(title, unit) if k == 1 else f"sigma {name}\n({'-' if unit in ('1', '') else unit})"
            ax.set_ylabel(label, fontsize=8 if k == 1 else 7)
    axes[-1].set_xlabel("t (s)", fontsize=8)
    axes[-1].xaxis.set_major_locator(MaxNLocator(8, steps=[1, 2, 5, 10]))
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8, frameon=False)
    top = 1.0 - 0.35 / fig.get_figheight()
    fig.subplots_adjust(left=0.11, right=0.98, bottom=0.62 / fig.get_figheight(), top=top, hspace=0.12)
    fig.savefig(path, pil_kwargs={"compress_level": 1})  # fast PNG compression (the file is ~1.4x larger)
    return path


def comparison_plots(results: dict, folder: str) -> list:
    """The standard figure of ``dobtsmc simulate`` (``comparison.png`` in ``folder``): |x1| (log
    axis), x2, u, sigma and the estimation error.  Returns ``[path]``."""
    import os

    return [draw_comparison(comparison_panels(results), os.path.join(folder, "comparison.png"))]


class PlotProcess:
    """Draw ``comparison.png`` in a helper process started early, so that importing matplotlib
    (about 0.3 s) and drawing run on another core while this process loads the engine,
    simulates and writes the series.  Falls back to drawing here if the helper cannot run.
    """

    def __init__(self) -> None:
        import os
        import subprocess
        import sys

        try:
            # this file run as a script: the helper imports numpy and matplotlib only (not dobtsmc or numba)
            self.proc = subprocess.Popen(
                [sys.executable, os.path.abspath(__file__)],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )
        except OSError:
            self.proc = None

    def draw(self, results: dict, folder: str) -> Callable[[], None]:
        """Send the panels; returns a callable that waits for the PNG (raising if it failed)."""
        import os
        import pickle

        panels = comparison_panels(results)
        path = os.path.join(folder, "comparison.png")
        if self.proc is not None:
            import threading

            def send():  # in a thread: the pipe blocks until the helper has imported matplotlib
                try:
                    pickle.dump((panels, path), self.proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
                    self.proc.stdin.close()
                except (OSError, ValueError):
                    pass

            self.sender = threading.Thread(target=send, daemon=True)
            self.sender.start()
            return lambda: self._wait(panels, path)
        draw_comparison(panels, path)
        return lambda: None

    def _wait(self, panels, path):
        import os

        self.sender.join()
        self.proc.stderr.read()
        if self.proc.wait() != 0 or not os.path.isfile(path):  # the helper failed: draw here instead
            draw_comparison(panels, path)

    def close(self) -> None:
        """Stop the helper (e.g. when the run failed before anything was drawn)."""
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            for pipe in (self.proc.stdin, self.proc.stderr):
                try:
                    pipe.close()
                except (OSError, ValueError):
                    pass
        self.proc = None


def _child():
    """The helper process of :class:`PlotProcess`: import matplotlib, then draw what the parent sends."""
    import pickle
    import sys

    figure = comparison_figure(DEFAULT_LAYOUT)  # the usual layout, made while the parent still simulates
    data = sys.stdin.buffer.read()
    if not data:  # the parent gave up
        return
    panels, path = pickle.loads(data)  # from our own parent process only
    draw_comparison(panels, path, figure)


def legend_outside(ax, *, extra=None, fontsize: float = 8) -> "matplotlib.legend.Legend":
    """A legend to the right of the axes (never over a trace); ``extra``: more axes (twinx) to include."""
    handles, labels = ax.get_legend_handles_labels()
    for other in extra or ():
        h, lab = other.get_legend_handles_labels()
        handles += h
        labels += lab
    return ax.legend(handles, labels, loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=fontsize, frameon=False)


if __name__ == "__main__":  # the helper process of PlotProcess
    import sys

    if sys.path and sys.path[0] == __import__("os").path.dirname(__file__):
        del sys.path[0]  # this folder's modules must not shadow any that matplotlib imports
    _child()
