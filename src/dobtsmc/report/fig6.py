"""Section 4.1, Fig. 6: the L = 1, 3, 5 trade-off of the disturbance observer, as a study.

:func:`fig6_claim` runs the built-in ``fig6`` study (``src/dobtsmc/studies/fig6.toml``:
noise of variance 5e-3 on x1 and x2, sampling 0.01 s, z2(0) = 0.5, z1(0) = x1(0) = 1,
L = 1, 3, 5, 20 noise seeds shared by every L), draws a Fig. 6 look-alike and judges
claim ``num.L_tradeoff``.
"""

from __future__ import annotations

import os

import numpy as np

from ..analysis.study import load_study, run_study
from ..errors import ConfigError, SimulationDiverged
from ..outdir import OutputFolder
from ..scenario import load_scenario
from ..sim.engine import simulate
from .claims import Claim, paper_claim, verdict

CLAIM_ID = "num.L_tradeoff"
FIGURE = "fig6_L_tradeoff.png"
# (metric column, name in the claim, the paper's direction as L grows: -1 decreasing, +1 increasing)
CRITERIA = (("est_conv_time_s", "convergence time", -1), ("est_peak", "peak", +1), ("est_noise_rms", "noise RMS", +1))
EXTRA = (("est_overshoot", "overshoot", +1),)


def _monotone(values, direction):
    d = np.diff(np.asarray(values, dtype=float))
    return bool(np.all(d * direction > 0))


def fig6_claim(out_dir, workers=None, progress=True):
    """Run the fig6 study into ``out_dir/fig6/``, draw ``out_dir/fig6_L_tradeoff.png``, judge the claim.

    Parameters
    ----------
    out_dir : path
        Existing folder; ``fig6/`` inside it is replaced.
    workers : int or callable, optional
        As for :func:`~dobtsmc.analysis.study.run_study` (default: all cores).
    progress : bool
        Progress bar on stderr.

    Returns
    -------
    dict
        ``{"id", "paper", "obtained", "verdict", "note", "values"}``; ``values`` holds the
        medians per L (``{"1": {"est_conv_time_s": ..., ...}}``) and, per metric, the
        fraction of seeds for which the paper's ordering holds over L = 1, 3, 5 (paired:
        the same noise realisation for every L).
    """
    study = load_study("fig6")
    axis = study.grid[0]
    Ls = [float(v) for v in axis.values]
    with OutputFolder(os.path.join(out_dir, "fig6")) as folder:
        res = run_study(study, folder.tmp, workers=workers, progress=progress)
    cols = res.table.to_pydict()
    ok = [s == "ok" for s in cols["status"]]
    n_failed = len(ok) - sum(ok)

    per_L, per_seed = {}, {}
    for m, _, _ in CRITERIA + EXTRA:
        arr = np.full((len(Ls), study.samples), np.nan)
        for run, L, v, good in zip(cols["run"], cols[axis.label], cols[m], ok):
            if good and v is not None:
                arr[Ls.index(float(L)), run % study.samples] = v
        per_seed[m] = arr
    for i, L in enumerate(Ls):
        per_L[f"{L:g}"] = {
            m: float(np.nanmedian(per_seed[m][i])) if np.isfinite(per_seed[m][i]).any() else float("nan")
            for m, _, _ in CRITERIA + EXTRA
        }
    paired = {}
    for m, _, sgn in CRITERIA + EXTRA:
        a = per_seed[m]
        good = np.all(np.isfinite(a), axis=0)
        paired[m] = float(np.mean([_monotone(a[:, s], sgn) for s in np.nonzero(good)[0]])) if good.any() else 0.0

    holds = {m: _monotone([per_L[f"{L:g}"][m] for L in Ls], sgn) for m, _, sgn in CRITERIA + EXTRA}
    comparable = n_failed == 0 and all(np.isfinite(per_L[f"{L:g}"][m]) for L in Ls for m, _, _ in CRITERIA)
    judged = verdict(all(holds[m] for m, _, _ in CRITERIA), comparable)

    est = study.estimation
    obtained = "; ".join(
        f"L={L:g}: conv {per_L[f'{L:g}']['est_conv_time_s']:.3f} s, peak {per_L[f'{L:g}']['est_peak']:.3g}, "
        f"noise RMS {per_L[f'{L:g}']['est_noise_rms']:.3g}, overshoot {per_L[f'{L:g}']['est_overshoot']:.3g}"
        for L in Ls
    )
    obtained += f" (medians over {study.samples} noise seeds"
    obtained += f"; {n_failed} failed runs)" if n_failed else ")"
    order_txt = ", ".join(
        f"{name} {'holds' if holds[m] else 'FAILS'} (paired: {100 * paired[m]:.0f} % of seeds)"
        for m, name, _ in CRITERIA + EXTRA
    )
    note = (
        f"Ordering over L = {', '.join(f'{L:g}' for L in Ls)} of the medians: {order_txt}. "
        f"Criterion: reproduced if the median convergence time strictly decreases and the median peak and "
        f"noise RMS strictly increase with L (no tolerance); the paper gives no numbers. Error e = d1_hat - d1 "
        f"of DOBTSMC. Convergence time: first entry of e (centred {est.get('smooth_s', 0):g} s moving average) "
        f"into |e| <= {est.get('conv_band')} after the d1 switch-on at t = {est.get('t0', 0):g} s (the Sec. 4.1 "
        f"setup switches d1 on at 5 s; the initial mismatch |e(0)| = 0.5 lies inside the noise band of e and "
        f"cannot be timed in one noisy run). Peak: max |e| over [{est.get('t0', 0):g}, "
        f"{est.get('t0', 0) + est.get('horizon', 1):g}] s (the d1 jump of about 1.7 plus noise); overshoot: the "
        f"excursion beyond zero there. Noise RMS: RMS of e over {est.get('late')} s. Same 20 seeds for every L. "
        f"'L = 3 is the trade-off' follows from the orderings and is not judged separately."
    )
    sens = _conv_sensitivity(study, Ls)
    n_hold = sum(v["ordering_holds"] for v in sens.values())
    note += (
        f" Sensitivity of the convergence-time ordering to the two choices (band x smoothing, "
        f"{len(sens)} settings, same runs): holds in {n_hold} of {len(sens)}"
        + (
            f"; fails for {', '.join(k for k, v in sens.items() if not v['ordering_holds'])} (ties at the "
            f"0.01 s sample resolution or reversals)"
            if n_hold < len(sens)
            else ""
        )
        + "."
    )
    _figure(study, os.path.join(out_dir, FIGURE))
    values = {
        "median_per_L": per_L,
        "paired_fraction": paired,
        "n_seeds": study.samples,
        "n_failed": n_failed,
        "conv_time_sensitivity": sens,
    }
    return Claim(CLAIM_ID, paper_claim(CLAIM_ID)["text"], obtained, judged, note, values).as_dict()


def _conv_sensitivity(study, Ls, bands=(0.1, 0.2, 0.3), smooths=(0.0, 0.05, 0.1)):
    """Median convergence time per L for other bands and smoothing widths (the study's runs, in-process)."""
    from ..analysis.metrics import estimation_error_metrics

    est = dict(study.estimation)
    times = {(b, w): [[] for _ in Ls] for b in bands for w in smooths}
    for i in range(study.n_runs):
        values, sets = study.run_values(i)
        k = Ls.index(float(values[study.grid[0].label]))
        try:
            r = simulate(load_scenario(study.scenario, sets), "dobtsmc")
        except (SimulationDiverged, ConfigError):  # failed runs are reported by the study itself
            continue
        for (b, w), acc in times.items():
            acc[k].append(estimation_error_metrics(r, **dict(est, conv_band=b, smooth_s=w))["est_conv_time_s"])
    out = {}
    for (b, w), acc in times.items():
        med = [float(np.nanmedian(a)) if len(a) and np.isfinite(a).any() else float("nan") for a in acc]
        out[f"band={b:g},smooth={w:g}s"] = {"median_per_L": med, "ordering_holds": _monotone(med, -1)}
    return out


def _figure(study, path):
    """Estimation error against t for every L, one noise seed (sample 0), with the noise-free run in black:
    the full run and the t = 5 s transient."""
    from ..plotting import envelope, pyplot

    plt = pyplot()
    axis = study.grid[0]
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
    fig, axes = plt.subplots(
        len(axis.values),
        2,
        figsize=(10, 2.0 * len(axis.values) + 0.6),
        dpi=100,
        sharex="col",
        sharey=True,
        gridspec_kw={"width_ratios": [2.2, 1]},
        squeeze=False,
    )
    seed = None
    for i, L in enumerate(axis.values):
        values, sets = study.run_values(i * study.samples)  # sample 0 of grid point i: the same seed for every L
        seed = values.get("noise.seed")
        r = simulate(load_scenario(study.scenario, sets), "dobtsmc")
        e = r["d1_hat"] - r["d1"]
        c = colors[i % len(colors)]
        ts, es = envelope(r.t, e, nmax=2000)
        axes[i, 0].plot(ts, es, lw=0.6, color=c, label=f"L = {L:g}")
        m = (r.t >= 4.8) & (r.t <= 6.0)
        axes[i, 1].plot(r.t[m], e[m], lw=0.9, color=c)
        clean = simulate(
            load_scenario(study.scenario, sets + [("noise.level", [0.0] * len(r.scenario["noise"]["level"]))]),
            "dobtsmc",
        )
        e0 = clean["d1_hat"] - clean["d1"]
        for ax, mm in ((axes[i, 0], slice(None)), (axes[i, 1], m)):
            ax.plot(clean.t[mm], e0[mm], lw=0.8, color="k", alpha=0.8, label="noise-free" if ax is axes[i, 0] else None)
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
