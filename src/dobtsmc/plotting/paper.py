"""Look-alikes of the paper's figures: Figs. 1-6 (Sec. 4.1) and Figs. 8-13 (Sec. 4.2).

The report (:mod:`dobtsmc.report`) runs the simulations and passes the results in; nothing here
simulates or judges.
"""

from __future__ import annotations

import os

import numpy as np

from .comparison import COLORS, LABELS, envelope, legend_outside, pyplot

__all__ = ["numerical_figures", "fig6_figure", "eha_figures"]


# ----------------------------------------------------------------------------- Sec. 4.1, Figs. 1-6
def numerical_figures(res: dict, folder: str) -> list:
    """Look-alikes of Figs. 1-5 as PNG files in ``folder`` from the three default runs; their names."""
    plt = pyplot()
    names = []
    for draw in (_fig1, _fig2, _fig3, _fig4, _fig5):
        fig, name = draw(plt, res)
        fig.tight_layout()
        fig.savefig(os.path.join(folder, name))
        plt.close(fig)
        names.append(name)
    return names


def _line(ax, r, y, k, **kw):
    ts, ys = envelope(r.t, y, 2000)
    ax.plot(ts, ys, lw=0.9, color=COLORS[k], label=kw.pop("label", LABELS[k]), **kw)


def _fig1(plt, res):
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6), dpi=100)
    for k in ("tsmc", "esosmc", "dobtsmc"):
        _line(a, res[k], res[k]["x1"], k)
    a.axhline(0.01, color="k", lw=0.5, ls=":")
    a.set_ylim(-2.2, 2.2)
    a.set_title("Fig. 1: x1")
    a.set_ylabel("x1 (-)")
    a.set_xlabel("t (s)")
    legend_outside(a)
    for k in ("esosmc", "dobtsmc"):
        m = res[k].t >= 5
        ts, ys = envelope(res[k].t[m], np.abs(res[k]["x1"][m]) + 1e-16, 2000)
        b.semilogy(ts, ys, lw=0.8, color=COLORS[k], label=LABELS[k])
    b.set_title("|x1| after t = 5 s (log scale)")
    b.set_ylabel("|x1| (-)")
    b.set_xlabel("t (s)")
    legend_outside(b)
    return fig, "fig1_x1.png"


def _fig2(plt, res):
    fig, ax = plt.subplots(figsize=(7.5, 3.5), dpi=100)
    r = res["dobtsmc"]
    ax.plot(*envelope(r.t, r["d1"], 2000), "k--", lw=0.9, label="d1")
    for k in ("esosmc", "dobtsmc"):
        _line(ax, res[k], res[k]["x2"], k, label=f"x2 {LABELS[k]}")
    ax.set_title("Fig. 2: mismatched disturbance d1 and x2")
    ax.set_ylabel("d1, x2 (-)")
    legend_outside(ax)
    ax.set_xlabel("t (s)")
    return fig, "fig2_d1_x2.png"


def _fig3(plt, res):
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6), dpi=100)
    for k in ("esosmc", "dobtsmc"):
        _line(a, res[k], res[k]["u"], k)
    a.set_title("Fig. 3a: control u")
    a.set_ylabel("u (-)")
    a.set_xlabel("t (s)")
    legend_outside(a)
    r = res["dobtsmc"]
    m = (r.t >= 10) & (r.t <= 10.05)
    b.step(r.t[m], r["v"][m], where="post", color="0.6", lw=0.7, label="v (DOBTSMC)")
    b2 = b.twinx()
    b2.plot(r.t[m], r["un"][m], color=COLORS["dobtsmc"], lw=1.2, label="u_n (DOBTSMC)")
    b.set_title("Fig. 3b: switching term v and filtered u_n (50 ms zoom)")
    b.set_xlabel("t (s)")
    b.set_ylabel("v (-)")
    b2.set_ylabel("u_n (-)")
    legend_outside(b, extra=[b2])
    b.get_legend().set_bbox_to_anchor((1.2, 0.5))  # beyond the twin axis' labels
    return fig, "fig3_control.png"


def _fig4(plt, res):
    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6), dpi=100)
    for ax, k in ((a, "esosmc"), (b, "dobtsmc")):
        rr = res[k]
        _line(ax, rr, rr["d1_hat"] - rr["d1"], k)
        ax.set_title(f"Fig. 4: d1 estimation error, {LABELS[k]}")
        ax.set_ylabel("d1_hat - d1 (-)")
        ax.set_xlabel("t (s)")
        legend_outside(ax)
    b.set_ylim(-2e-6, 2e-6)
    b.set_xlabel("t (s)")
    return fig, "fig4_estimation_error.png"


def _fig5(plt, res):
    fig, ax = plt.subplots(figsize=(7.5, 3.5), dpi=100)
    _line(ax, res["dobtsmc"], res["dobtsmc"]["sigma"], "dobtsmc")
    ax.axhline(0.005, color="k", lw=0.5, ls=":")
    ax.axhline(-0.005, color="k", lw=0.5, ls=":")
    ax.set_ylim(-0.02, 0.02)
    ax.set_title("Fig. 5: sliding variable sigma (DOBTSMC)")
    ax.set_ylabel("sigma (-)")
    ax.set_xlabel("t (s)")
    return fig, "fig5_sigma.png"


def fig6_figure(traces: list, seed: object, path: str) -> str:
    """Fig. 6 look-alike: the estimation error against t for every L, the full run and the t = 5 s transient.

    ``traces``: one ``(L, t, e, t_clean, e_clean)`` per L (``e = d1_hat - d1`` of one noise seed and of the
    noise-free run); ``seed`` names the noise seed on the axis.  Returns ``path``.
    """
    plt = pyplot()
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
    fig, axes = plt.subplots(
        len(traces),
        2,
        figsize=(10, 2.0 * len(traces) + 0.6),
        dpi=100,
        sharex="col",
        sharey=True,
        gridspec_kw={"width_ratios": [2.2, 1]},
        squeeze=False,
    )
    for i, (L, t, e, t0, e0) in enumerate(traces):
        c = colors[i % len(colors)]
        ts, es = envelope(t, e, nmax=2000)
        axes[i, 0].plot(ts, es, lw=0.6, color=c, label=f"L = {L:g}")
        m = (t >= 4.8) & (t <= 6.0)
        axes[i, 1].plot(t[m], e[m], lw=0.9, color=c)
        m0 = (t0 >= 4.8) & (t0 <= 6.0)
        for ax, mm in ((axes[i, 0], slice(None)), (axes[i, 1], m0)):
            ax.plot(t0[mm], e0[mm], lw=0.8, color="k", alpha=0.8, label="noise-free" if ax is axes[i, 0] else None)
        for ax in axes[i]:
            ax.axhline(0, color="k", lw=0.4)
            ax.grid(alpha=0.3)
        axes[i, 1].legend(
            *axes[i, 0].get_legend_handles_labels(),
            loc="center left",
            bbox_to_anchor=(1.01, 0.5),
            fontsize=8,
            frameon=False,
        )  # beside the panels, never over a trace
        axes[i, 0].set_ylabel("d1_hat - d1 (-)", fontsize=8)
    axes[0, 0].set_title(
        "Fig. 6 look-alike: DOB estimation error (noise var 5e-3, ts = 0.01 s, z2(0) = 0.5)", fontsize=9
    )
    axes[0, 1].set_title("d1 switch-on, t = 4.8-6 s", fontsize=9)
    axes[-1, 0].set_xlabel(f"t (s)   [noise seed {seed}]")
    axes[-1, 1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- Sec. 4.2, Figs. 8-13
class _EhaCanvas:
    """Drawing helpers shared by the Figs. 8-13 look-alikes: envelopes, zooms, one save per figure."""

    def __init__(self, out_dir, win, names):
        self.plt = pyplot()
        self.out_dir, self.win, self.names, self.paths = out_dir, win, names, []

    def line(self, ax, res, y, name, **kw):
        """The whole run's envelope of ``y``."""
        self._draw(ax, res.t, y, name, 0.8, kw)

    def zoom(self, ax, res, y, name, **kw):
        """The envelope of ``y`` over the metrics window."""
        m = (res.t >= self.win[0]) & (res.t <= self.win[1])
        self._draw(ax, res.t[m], y[m], name, 0.7, kw)

    def _draw(self, ax, t, y, name, lw, kw):
        ts, ys = envelope(t, y, nmax=1500)
        color = kw.pop("color", COLORS.get(name))
        label = kw.pop("label", LABELS.get(name, name))
        ax.plot(ts, ys, lw=kw.pop("lw", lw), color=color, label=label, **kw)

    def finish(self, fig, axes, name, title):
        for ax in axes:
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                legend_outside(ax, fontsize=7)
        axes[-1].set_xlabel("t (s)")
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        fig.savefig(os.path.join(self.out_dir, name))
        self.plt.close(fig)
        self.paths.append(name)


def _fig_position(cv, d):
    fig, axes = cv.plt.subplots(2, 1, figsize=(8, 6), dpi=100)
    for k in ("tsmc", "esosmc", "dobtsmc"):
        if k in d:
            cv.line(axes[0], d[k], d[k]["x1"] * 1e3, k)
    if "dobtsmc_printed" in d:
        cv.line(
            axes[0],
            d["dobtsmc_printed"],
            d["dobtsmc_printed"]["x1"] * 1e3,
            "dobtsmc",
            color="0.4",
            ls="--",
            label="DOBTSMC, printed alpha order",
        )
    axes[0].set_ylabel("x1 (mm)")
    for k in ("esosmc", "dobtsmc"):
        cv.zoom(axes[1], d[k], d[k]["x1"] * 1e3, k)
    if "dobtsmc_idealised" in d:
        cv.zoom(
            axes[1],
            d["dobtsmc_idealised"],
            d["dobtsmc_idealised"]["x1"] * 1e3,
            "dobtsmc",
            color="k",
            lw=0.5,
            label="DOBTSMC, idealised (exact sign)",
        )
    axes[1].set_ylabel(f"x1 (mm), {cv.win[0]:g}-{cv.win[1]:g} s")
    cv.finish(fig, axes, cv.names[0], "Fig. 8 look-alike: position (stroke +-150 mm), deployable default")


def _fig_pair(cv, d, signal, scale, ylabel, name, title):
    """Figs. 9 and 11: ESOSMC and DOBTSMC, the whole run and the window."""
    fig, axes = cv.plt.subplots(2, 1, figsize=(8, 6), dpi=100)
    for k in ("esosmc", "dobtsmc"):
        cv.line(axes[0], d[k], d[k][signal] * scale, k)
        cv.zoom(axes[1], d[k], d[k][signal] * scale, k)
    axes[0].set_ylabel(ylabel)
    axes[1].set_ylabel(f"{ylabel}, {cv.win[0]:g}-{cv.win[1]:g} s")
    cv.finish(fig, axes, name, title)


def _fig_dobtsmc_only(cv, r):
    """Figs. 10 and 13: x3 against d1, and the chamber pressures, of DOBTSMC."""
    fig, ax = cv.plt.subplots(1, 1, figsize=(8, 3.6), dpi=100)
    cv.line(ax, r, r["d1"], "d1", color="k", label="mismatched disturbance d1")
    cv.line(ax, r, r["x3"], "x3", color="tab:red", label="x3 (DOBTSMC)")
    ax.set_ylabel("m/s^2")
    cv.finish(fig, [ax], cv.names[2], "Fig. 10 look-alike: x3 mirrors d1")
    fig, ax = cv.plt.subplots(1, 1, figsize=(8, 3.6), dpi=100)
    cv.line(ax, r, r["plant_P1"] / 1e5, "P1", color="tab:blue", label="P1 (bore side)")
    cv.line(ax, r, r["plant_P2"] / 1e5, "P2", color="tab:orange", label="P2 (rod side)")
    ax.set_ylabel("bar")
    cv.finish(fig, [ax], cv.names[5], "Fig. 13 look-alike: chamber pressures, DOBTSMC")


def _fig_estimation_error(cv, d):
    """Fig. 12: one panel per observer (they overlap otherwise)."""
    pair = {"esosmc": "ESO (ESOSMC)", "dobtsmc": "DOB (DOBTSMC)"}
    fig, axes = cv.plt.subplots(len(pair), 1, figsize=(8, 6), dpi=100, sharex=True)
    for ax, (k, label) in zip(np.atleast_1d(axes), pair.items()):
        cv.line(ax, d[k], d[k]["d1_hat"] - d[k]["d1"], k, label=label)
        ax.set_ylim(-5, 5)
        ax.set_ylabel("d1_hat - d1 (m/s^2)")
    cv.finish(
        fig, list(np.atleast_1d(axes)), cv.names[4], "Fig. 12 look-alike: estimation error of d1 (clipped to +-5)"
    )


def eha_figures(out_dir: str, runs: dict, win: tuple, names: tuple) -> list:
    """Figs. 8-13 look-alikes of the deployable default (``runs``: controller or variant -> result) into
    ``out_dir``, under ``names`` (Figs. 8, 9, 10, 11, 12, 13 in order); the file names written."""
    cv, d = _EhaCanvas(out_dir, win, names), runs
    _fig_position(cv, d)
    _fig_pair(cv, d, "x2", 1e3, "x2 (mm/s)", names[1], "Fig. 9 look-alike: velocity")
    _fig_dobtsmc_only(cv, d["dobtsmc"])
    _fig_pair(cv, d, "u", 1.0, "u (V)", names[3], "Fig. 11 look-alike: control voltage")
    _fig_estimation_error(cv, d)
    order = {name: i for i, name in enumerate(names)}
    return sorted(cv.paths, key=order.get)
