"""The eha-sensing study's figure: the bands against Remark 3's lag m, one line per sign source."""

from __future__ import annotations

import numpy as np

from .comparison import pyplot

__all__ = ["sensing_figure"]


def sensing_figure(table: dict, path: str, bands: tuple, style: dict) -> str:
    """Three panels (the x1, x2 and u bands) against Remark 3's lag m on a log axis; returns ``path``.

    ``table``: ``{source: {m: {metric: (median, worst)}}}`` (:func:`dobtsmc.report.sensing.sensing_table`);
    ``bands``: ``(metric, axis label, scale, the paper's value or None, the target)`` per panel;
    ``style``: ``{source: (colour, name)}``.
    """
    from matplotlib.ticker import FuncFormatter

    plt = pyplot()

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), dpi=100, sharex=True)
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    sparse = FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else "")  # minor ticks: 2 and 5 only
    lags = sorted(table.get("remark3", {})) or [1]
    for ax, (key, label, scale, paper, target) in zip(axes, bands):
        for src, pts in table.items():
            color, name = style.get(src, ("0.5", src))
            med = np.array([pts[m][key][0] for m in sorted(pts)]) * scale
            worst = np.array([pts[m][key][1] for m in sorted(pts)]) * scale
            if src == "remark3":
                ax.plot(lags, med, "o-", color=color, label=f"{name} (median)")
                ax.fill_between(lags, med, worst, color=color, alpha=0.2, label=f"{name} (to the worst seed)")
            else:
                ax.axhline(med[0], color=color, lw=1.2, label=f"{name} (median)")
                ax.axhline(worst[0], color=color, lw=0.8, ls="--", label=f"{name} (worst seed)")
        if paper is not None:
            ax.axhline(paper, color="0.3", lw=0.8, ls=":", label=f"the paper's +-{paper:g}")
        ax.axhline(target, color="tab:green", lw=0.8, ls="-.", label=f"target {target:g}")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(sparse)
        ax.tick_params(axis="y", which="minor", labelsize=7)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7, frameon=False)  # beside, never over
    axes[-1].set_xscale("log", base=2)
    axes[-1].set_xticks(lags, [str(m) for m in lags])
    axes[-1].set_xlabel("Remark 3's lag m (tau = m Ts, Ts = 1 ms)")
    axes[0].set_title("eha-sensing: DOBTSMC bands (max |.| over the window), 10 noise seeds per point", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
