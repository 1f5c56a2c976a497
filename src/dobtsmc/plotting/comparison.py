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
    """Decimate to at most ~2*nmax points keeping each bin's min and max (chattering stays visible)."""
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
    ts = np.stack([tt[r, first], tt[r, second]], 1).ravel()
    ys = np.stack([yy[r, first], yy[r, second]], 1).ravel()
    return ts, ys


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


def comparison_figure(n_panels: int) -> tuple:
    """The empty figure of ``comparison.png`` (``(fig, axes)``) for ``n_panels`` panels."""
    return pyplot().subplots(n_panels, 1, figsize=(8, 2.0 * n_panels + 0.4), dpi=90, sharex=True)


def draw_comparison(panels: list, path: str, figure: "tuple | None" = None) -> str:
    """Draw :func:`comparison_panels` data into the PNG ``path``.

    A panel per signal, every axis labelled with its units, |x1| on a log axis, one legend
    above the panels (never over a trace); fixed margins and one savefig keep it fast.
    ``figure``: a ``(fig, axes)`` made beforehand by :func:`comparison_figure` (used if the
    number of panels matches).
    """
    plt = pyplot()
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

    if figure is not None and len(figure[1]) != len(panels):
        plt.close(figure[0])
        figure = None
    fig, axes = figure or comparison_figure(len(panels))
    for ax, (title, unit, log, lines) in zip(axes, panels):
        for name, ts, ys in lines:
            ax.plot(ts, ys, lw=0.8, color=COLORS.get(name), label=LABELS.get(name, name), antialiased=False)
        if log:
            pos = [float(ys[ys > 0].min()) for _, _, ys in lines if (ys > 0).any()]
            ax.set_yscale("log")
            if pos:
                ax.set_ylim(bottom=max(min(pos) * 0.5, 1e-300))
            ax.yaxis.set_major_locator(LogLocator(numticks=6))  # few labels: text layout is the cost
            ax.yaxis.set_minor_locator(NullLocator())
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"1e{np.log10(v):.0f}" if v > 0 else ""))
        else:
            ax.yaxis.set_major_locator(MaxNLocator(5))
        ax.set_ylabel(axis_label(title, unit), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)", fontsize=8)
    axes[-1].xaxis.set_major_locator(MaxNLocator(8, steps=[1, 2, 5, 10]))
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8, frameon=False)
    top = 1.0 - 0.35 / (2.0 * len(panels) + 0.4)
    fig.subplots_adjust(left=0.11, right=0.98, bottom=0.06, top=top, hspace=0.12)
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

    figure = comparison_figure(5)  # the usual layout, made while the parent still simulates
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
