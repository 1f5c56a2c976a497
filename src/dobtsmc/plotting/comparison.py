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

if TYPE_CHECKING:  # matplotlib is imported lazily (pyplot()), in the process that draws
    import matplotlib.legend

COLORS = {"tsmc": "tab:green", "esosmc": "tab:blue", "dobtsmc": "tab:red"}
LABELS = {"tsmc": "TSMC", "esosmc": "ESOSMC", "dobtsmc": "DOBTSMC"}


def pyplot() -> ModuleType:  # matplotlib.pyplot
    """``matplotlib.pyplot`` with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def envelope(t, y, nmax=3000) -> tuple:
    """Decimate to at most ~2*nmax + 4 points keeping each bin's min and max (chattering stays
    visible); the samples that do not fill a whole bin form a last, shorter bin, and the first
    and the last sample are always drawn (the line spans the whole run)."""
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
    ts = [t[:1], np.stack([tt[r, first], tt[r, second]], 1).ravel()]
    ys = [y[:1], np.stack([yy[r, first], yy[r, second]], 1).ravel()]
    if nb * k < t.size:  # the rest (t.size % nmax samples): its min and max, in time order
        tr, yr = t[nb * k :], y[nb * k :]
        i = np.sort([int(yr.argmin()), int(yr.argmax())])
        ts.append(tr[i])
        ys.append(yr[i])
    ts.append(t[-1:])
    ys.append(y[-1:])
    return np.concatenate(ts), np.concatenate(ys)


def axis_label(name: str, unit: str) -> str:
    """``"x1 (m)"``; dimensionless signals get ``"(-)"``."""
    return f"{name} ({'-' if unit in ('1', '', None) else unit})"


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
    fig, axes = pyplot().subplots(
        len(ratios),
        1,
        figsize=(8, 2.0 * sum(ratios) + 0.4),
        dpi=90,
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
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    layout = panel_layout(panels)
    if figure is not None and getattr(figure[0], "dobtsmc_layout", None) != layout:
        plt.close(figure[0])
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
    plt.close(fig)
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
