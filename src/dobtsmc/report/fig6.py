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
from ..scenario import load_scenario
from ..sim.engine import simulate
from .claims import Claim, paper_claim, verdict

__all__ = ["CLAIM_ID", "FIGURE", "CRITERIA", "EXTRA", "fig6_claim"]

CLAIM_ID = "num.L_tradeoff"
FIGURE = "fig6_L_tradeoff.png"
# (metric column, name in the claim, the paper's direction as L grows: -1 decreasing, +1 increasing)
CRITERIA = (("est_conv_time_s", "convergence time", -1), ("est_peak", "peak", +1), ("est_noise_rms", "noise RMS", +1))
EXTRA = (("est_overshoot", "overshoot", +1),)


def _monotone(values, direction):
    d = np.diff(np.asarray(values, dtype=float))
    return bool(np.all(d * direction > 0))


def fig6_claim(out_dir, workers=None, progress=True) -> dict:
    """Run the fig6 study into ``out_dir/fig6/``, draw ``out_dir/fig6_L_tradeoff.png``, judge the claim.

    Parameters
    ----------
    out_dir : path
        Existing folder; ``fig6/`` inside it must be new (a sweep folder, see :mod:`dobtsmc.outdir`).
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
    res = run_study(study, os.path.join(out_dir, "fig6"), workers=workers, progress=progress, report=False)
    cols = res.table.to_pydict()
    ok = [s == "ok" for s in cols["status"]]
    n_failed = len(ok) - sum(ok)
    per_seed = _per_seed(cols, ok, axis.label, Ls, study.samples)
    per_L = {f"{L:g}": {m: _median(per_seed[m][i]) for m, _, _ in CRITERIA + EXTRA} for i, L in enumerate(Ls)}
    paired = {m: _paired_fraction(per_seed[m], sgn) for m, _, sgn in CRITERIA + EXTRA}
    holds = {m: _monotone([per_L[f"{L:g}"][m] for L in Ls], sgn) for m, _, sgn in CRITERIA + EXTRA}
    comparable = n_failed == 0 and all(np.isfinite(per_L[f"{L:g}"][m]) for L in Ls for m, _, _ in CRITERIA)
    judged = verdict(all(holds[m] for m, _, _ in CRITERIA), comparable)
    obtained = _obtained_text(per_L, Ls, study.samples, n_failed)
    sens = _conv_sensitivity(study, Ls)
    note = _note_text(study.estimation, Ls, holds, paired) + _sensitivity_text(sens)
    _figure(study, os.path.join(out_dir, FIGURE))
    values = {
        "median_per_L": per_L,
        "paired_fraction": paired,
        "n_seeds": study.samples,
        "n_failed": n_failed,
        "conv_time_sensitivity": sens,
    }
    return Claim(CLAIM_ID, paper_claim(CLAIM_ID)["text"], obtained, judged, note, values).as_dict()


def _per_seed(cols, ok, label, Ls, samples):
    """Per metric, an (L, seed) array of the study's values (NaN for a failed run or a missing value)."""
    out = {}
    for m, _, _ in CRITERIA + EXTRA:
        arr = np.full((len(Ls), samples), np.nan)
        for run, L, v, good in zip(cols["run"], cols[label], cols[m], ok):
            if good and v is not None:
                arr[Ls.index(float(L)), run % samples] = v
        out[m] = arr
    return out


def _median(values):
    return float(np.nanmedian(values)) if np.isfinite(values).any() else float("nan")


def _paired_fraction(a, direction):
    """The fraction of seeds (with every L finite) whose values over L are ordered as the paper says."""
    good = np.all(np.isfinite(a), axis=0)
    return float(np.mean([_monotone(a[:, s], direction) for s in np.nonzero(good)[0]])) if good.any() else 0.0


def _obtained_text(per_L, Ls, samples, n_failed):
    obtained = "; ".join(
        f"L={L:g}: conv {per_L[f'{L:g}']['est_conv_time_s']:.3f} s, peak {per_L[f'{L:g}']['est_peak']:.3g}, "
        f"noise RMS {per_L[f'{L:g}']['est_noise_rms']:.3g}, overshoot {per_L[f'{L:g}']['est_overshoot']:.3g}"
        for L in Ls
    )
    obtained += f" (medians over {samples} noise seeds"
    return obtained + (f"; {n_failed} failed runs)" if n_failed else ")")


def _note_text(est, Ls, holds, paired):
    order_txt = ", ".join(
        f"{name} {'holds' if holds[m] else 'FAILS'} (paired: {100 * paired[m]:.0f} % of seeds)"
        for m, name, _ in CRITERIA + EXTRA
    )
    return (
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


def _sensitivity_text(sens):
    n_hold = sum(v["ordering_holds"] for v in sens.values())
    fails = ", ".join(k for k, v in sens.items() if not v["ordering_holds"])
    return (
        f" Sensitivity of the convergence-time ordering to the two choices (band x smoothing, "
        f"{len(sens)} settings, same runs): holds in {n_hold} of {len(sens)}"
        + (f"; fails for {fails} (ties at the 0.01 s sample resolution or reversals)" if n_hold < len(sens) else "")
        + "."
    )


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
    """Estimation error against t for every L, one noise seed (sample 0), with the noise-free run."""
    traces, seed = [], None
    for i, L in enumerate(study.grid[0].values):
        values, sets = study.run_values(i * study.samples)  # sample 0 of grid point i: the same seed for every L
        seed = values.get("noise.seed")
        r = simulate(load_scenario(study.scenario, sets), "dobtsmc")
        quiet = sets + [("noise.level", [0.0] * len(r.sections.noise.level))]
        clean = simulate(load_scenario(study.scenario, quiet), "dobtsmc")
        traces.append((float(L), r.t, r["d1_hat"] - r["d1"], clean.t, clean["d1_hat"] - clean["d1"]))
    from ..plotting.paper import fig6_figure

    return fig6_figure(traces, seed, path)
