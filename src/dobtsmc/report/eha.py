"""Section 4.2 of the paper: the EHA study, Figs. 8-13 look-alikes and every ``eha.*`` claim.

:func:`reproduce_eha` runs the built-in scenario ``eha`` (our default reading) and the
alternatives the paper leaves open, writes ``fig8_position.png`` ... ``fig13_pressures.png``
and returns the claims (paper value, our value, verdict, why) and the choices made
where the paper is silent, each with its measured effect.  Every number in the
returned text is measured by this run; nothing is copied from a previous run.

Verdict rule for the quantitative claims (a band, a velocity, a voltage, an error):
the paper's numbers are read off figures and depend on settings it does not give
(T, switching gain, ESO gains, initial state, noise realisation), so a value counts
as *reproduced* when ours is within a factor :data:`TOL_FACTOR` = 2 of the paper's
(ratio in [1/2, 2]).  The factor is wider than what the noise realisation alone moves
(the report measures the spread over noise seeds 0-4) and much narrower than the
differences between the readings we compare (printed vs eq.-37 alpha order, Remark-3 vs
exact sign: factors of 10 and more), so it separates "same result" from "different".
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..analysis.metrics import default_window, settle_time
from ..errors import SimulationDiverged
from ..plants import eha as eha_plant
from ..scenario import load_scenario
from ..sim.engine import simulate
from .reproduce import paper_claims

TOL_FACTOR = 2.0
PRINTED_ALPHA = [1.0 / 3.0, 1.0 / 5.0, 1.0 / 7.0]  # alpha1, alpha2, alpha3 as printed in Sec. 4.2
PAPER_C = [315.6, 500.0, 270.0]
MIRROR_CORR = -0.9  # corr(x3, d1) must be below this ...
MIRROR_RESID = 0.1  # ... and rms(x3 + d1) / rms(d1) below this, over the metrics window
FIGURES = ("fig8_position.png", "fig9_velocity.png", "fig10_x3_d1.png", "fig11_control.png",
           "fig12_estimation_error.png", "fig13_pressures.png")
MC_SEEDS = 20  # random parameter variations for the gain choice
SEEDS = (0, 1, 2, 3, 4)  # noise seeds for the tolerance check
FAIL_BAND = 5e-3  # a run "leaves the band" if |x1| > 5 mm in the window (> ESOSMC's whole band)


# ----------------------------------------------------------------------------- measurement
def stats(result):
    """The numbers the claims need, from one run (SI units; half-widths are max |.|)."""
    t = result.t
    w0, w1 = default_window(result.scenario, float(t[-1]))
    m = (t >= w0) & (t <= w1)
    x1, x2, x3, d1, u = (result[k] for k in ("x1", "x2", "x3", "d1", "u"))
    P1, P2, xp = result["plant_P1"], result["plant_P2"], result["plant_x"]
    s = {
        "window": (w0, w1),
        "x1_band": (float(x1[m].min()), float(x1[m].max())),
        "x1_hw": float(np.abs(x1[m]).max()),
        "x2_hw": float(np.abs(x2[m]).max()),
        "u_hw": float(np.abs(u[m]).max()),
        "x2_peak": float(np.abs(x2).max()),  # whole run: the transient peak
        "u_peak": float(np.abs(u).max()),
        "x_max": float(np.abs(xp).max()),
        "P1": (float(P1.min()), float(P1.max())),
        "P2": (float(P2.min()), float(P2.max())),
        "p1_below_p2": bool(np.all(P1 < P2)),
        "p1_below_p2_frac": float(np.mean(P1 < P2)),
        "pressures_in_range": bool(P1.min() >= eha_plant.P_MIN and P2.min() >= eha_plant.P_MIN
                                   and P1.max() <= eha_plant.P_MAX and P2.max() <= eha_plant.P_MAX),
        "corr_x3_d1": float(np.corrcoef(x3[m], d1[m])[0, 1]),
        "mirror_resid": float(np.sqrt(np.mean((x3[m] + d1[m]) ** 2)) / np.sqrt(np.mean(d1[m] ** 2))),
        "d1_hw": float(np.abs(d1[m]).max()),
        "err_hw": None,
        "settle_s": settle_time(t, x1, float(result.scenario["metrics"]["settle_band"])),
        "diverged": False,
    }
    if "d1_hat" in result:
        e = result["d1_hat"] - d1
        s["err_hw"] = float(np.abs(e[m]).max())
        s["err_rms"] = float(np.sqrt(np.mean(e[m] ** 2)))
    return s


def _diverged_stats(exc):
    """Stand-in statistics of a run that diverged: every band infinite, every check failed."""
    inf, nan = math.inf, math.nan
    return {"diverged": True, "why": str(exc), "window": (nan, nan), "x1_band": (-inf, inf), "x1_hw": inf,
            "x2_hw": inf, "u_hw": inf, "x2_peak": inf, "u_peak": inf, "x_max": nan, "P1": (nan, nan),
            "P2": (nan, nan), "p1_below_p2": False, "p1_below_p2_frac": nan, "pressures_in_range": False,
            "corr_x3_d1": nan, "mirror_resid": nan, "d1_hw": nan, "err_hw": inf, "err_rms": inf, "settle_s": nan}


class _Runs:
    """Run and remember (stats only, unless ``keep``) closed loops of the EHA scenario."""

    def __init__(self, progress):
        self.progress = progress or (lambda msg: None)
        self.base = load_scenario("eha")
        self.kept = {}
        self.count = 0

    def scenario(self, sets=()):
        return self.base.replace(list(sets)) if sets else self.base

    def run(self, controller, sets=(), keep=None):
        sc = self.scenario(sets)
        self.count += 1
        try:
            res = simulate(sc, controller)
        except SimulationDiverged as exc:
            return _diverged_stats(exc)
        if keep:
            self.kept[keep] = res
        return stats(res)


# ----------------------------------------------------------------------------- formatting
def _mm(x):
    return f"{x * 1e3:.3g} mm"


def _ratio(obtained, paper):
    return obtained / paper if paper else math.nan


def _verdict(obtained, paper):
    r = _ratio(obtained, paper)
    ok = math.isfinite(r) and 1.0 / TOL_FACTOR <= r <= TOL_FACTOR
    return ("reproduced" if ok else "not reproduced"), r


def _tol_note(r):
    return f"ratio ours/paper = {r:.2g}; tolerance: ratio in [1/{TOL_FACTOR:g}, {TOL_FACTOR:g}] (module docstring)"


def _hw(s, key, unit_scale=1.0, unit=""):
    if s.get("diverged"):
        return "diverged"
    return f"+-{s[key] * unit_scale:.3g}{unit}"


# ----------------------------------------------------------------------------- figures
def _figures(out_dir, runs, win):
    from .plots import COLORS, LABELS, _plt, envelope, legend_outside

    plt = _plt()
    d = runs.kept
    paths = []

    def line(ax, res, y, name, **kw):
        ts, ys = envelope(res.t, y, nmax=1500)
        ax.plot(ts, ys, lw=kw.pop("lw", 0.8), color=kw.pop("color", COLORS.get(name)),
                label=kw.pop("label", LABELS.get(name, name)), **kw)

    def zoom(ax, res, y, name, **kw):
        m = (res.t >= win[0]) & (res.t <= win[1])
        ts, ys = envelope(res.t[m], y[m], nmax=1500)
        ax.plot(ts, ys, lw=kw.pop("lw", 0.7), color=kw.pop("color", COLORS.get(name)),
                label=kw.pop("label", LABELS.get(name, name)), **kw)

    def finish(fig, axes, name, title):
        for ax in axes:
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                legend_outside(ax, fontsize=7)
        axes[-1].set_xlabel("t (s)")
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, name))
        plt.close(fig)
        paths.append(name)

    pair = [k for k in ("esosmc", "dobtsmc") if k in d]
    # Fig. 8: position
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), dpi=100)
    for k in ("tsmc", "esosmc", "dobtsmc"):
        if k in d:
            line(axes[0], d[k], d[k]["x1"] * 1e3, k)
    if "dobtsmc_printed" in d:
        line(axes[0], d["dobtsmc_printed"], d["dobtsmc_printed"]["x1"] * 1e3, "dobtsmc",
             color="0.4", ls="--", label="DOBTSMC, printed alpha order")
    axes[0].set_ylabel("x1 (mm)")
    for k in pair:
        zoom(axes[1], d[k], d[k]["x1"] * 1e3, k)
    axes[1].set_ylabel(f"x1 (mm), {win[0]:g}-{win[1]:g} s")
    finish(fig, axes, FIGURES[0], "Fig. 8 look-alike: position (stroke +-150 mm)")
    # Fig. 9: velocity
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), dpi=100)
    for k in pair:
        line(axes[0], d[k], d[k]["x2"] * 1e3, k)
        zoom(axes[1], d[k], d[k]["x2"] * 1e3, k)
    axes[0].set_ylabel("x2 (mm/s)")
    axes[1].set_ylabel(f"x2 (mm/s), {win[0]:g}-{win[1]:g} s")
    finish(fig, axes, FIGURES[1], "Fig. 9 look-alike: velocity")
    # Fig. 10: x3 and d1 (DOBTSMC)
    fig, axes = plt.subplots(1, 1, figsize=(8, 3.6), dpi=100)
    r = d["dobtsmc"]
    line(axes, r, r["d1"], "d1", color="k", label="mismatched disturbance d1")
    line(axes, r, r["x3"], "x3", color="tab:red", label="x3 (DOBTSMC)")
    axes.set_ylabel("m/s^2")
    finish(fig, [axes], FIGURES[2], "Fig. 10 look-alike: x3 mirrors d1")
    # Fig. 11: control voltage
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), dpi=100)
    for k in pair:
        line(axes[0], d[k], d[k]["u"], k)
        zoom(axes[1], d[k], d[k]["u"], k)
    axes[0].set_ylabel("u (V)")
    axes[1].set_ylabel(f"u (V), {win[0]:g}-{win[1]:g} s")
    finish(fig, axes, FIGURES[3], "Fig. 11 look-alike: control voltage")
    # Fig. 12: estimation error of d1, one panel per observer (they overlap otherwise)
    fig, axes = plt.subplots(len(pair), 1, figsize=(8, 6), dpi=100, sharex=True)
    axes = np.atleast_1d(axes)
    for ax, k in zip(axes, pair):
        e = d[k]["d1_hat"] - d[k]["d1"]
        lab = {"esosmc": "ESO (ESOSMC)", "dobtsmc": "DOB (DOBTSMC)"}[k]
        line(ax, d[k], e, k, label=lab)
        ax.set_ylim(-5, 5)
        ax.set_ylabel("d1_hat - d1 (m/s^2)")
    finish(fig, list(axes), FIGURES[4], "Fig. 12 look-alike: estimation error of d1 (clipped to +-5)")
    # Fig. 13: pressures (DOBTSMC)
    fig, axes = plt.subplots(1, 1, figsize=(8, 3.6), dpi=100)
    line(axes, r, r["plant_P1"] / 1e5, "P1", color="tab:blue", label="P1 (bore side)")
    line(axes, r, r["plant_P2"] / 1e5, "P2", color="tab:orange", label="P2 (rod side)")
    axes.set_ylabel("bar")
    finish(fig, [axes], FIGURES[5], "Fig. 13 look-alike: chamber pressures, DOBTSMC")
    return paths


# ----------------------------------------------------------------------------- the study
def reproduce_eha(out_dir, progress=None) -> dict:
    """Reproduce Section 4.2: figures into ``out_dir`` and every ``eha.*`` claim.

    Parameters
    ----------
    out_dir : path
        Folder for ``fig8_position.png`` ... ``fig13_pressures.png`` (created).
    progress : callable(str), optional
        Called with a short message at each step.

    Returns
    -------
    dict
        ``{"claims": [{"id", "paper", "obtained", "verdict", "note"}, ...],
        "choices": [str, ...], "figures": [file name, ...], "numbers": {...}}``; the
        figures are file names inside ``out_dir`` (as :mod:`.reproduce` links them);
        ``numbers`` holds the measured statistics behind the text (SI units).
    """
    say = progress or (lambda msg: None)
    os.makedirs(out_dir, exist_ok=True)
    R = _Runs(say)
    sc = R.base
    alpha_printed = f"controller.alpha=[{', '.join(repr(a) for a in PRINTED_ALPHA)}]"
    paper_c = f"controller.esosmc.c=[{', '.join(repr(c) for c in PAPER_C)}]"
    gain = float(sc.data["controller"]["gain"])

    say("EHA: default scenario (TSMC, ESOSMC, DOBTSMC)")
    S = {c: R.run(c, keep=c) for c in ("tsmc", "esosmc", "dobtsmc")}
    win = S["dobtsmc"]["window"]
    say("EHA: printed alpha order, ESOSMC with the paper's c, Remark-3 sign")
    P = {c: R.run(c, [alpha_printed], keep=f"{c}_printed") for c in ("tsmc", "dobtsmc")}
    E_paper = R.run("esosmc", [paper_c])
    RM = {c: R.run(c, ["controller.sign=remark3"]) for c in ("esosmc", "dobtsmc")}
    RM_low = R.run("dobtsmc", ["controller.sign=remark3", "controller.gain=3000"])
    say("EHA: noise readings and noise seeds")
    NF = {c: R.run(c, ["noise.level=[0.0, 0.0, 0.0, 0.0]"]) for c in ("esosmc", "dobtsmc")}
    NP = {c: R.run(c, ["noise.level=[0.0005, 0.0, 0.0, 0.0]"]) for c in ("esosmc", "dobtsmc")}
    N1000 = R.run("dobtsmc", ["noise.level=[0.0005, 0.0, 1000.0, 1000.0]"])
    NVAR = {c: R.run(c, ["noise.kind=variance"]) for c in ("esosmc", "dobtsmc")}
    SEED = {c: [S[c]] + [R.run(c, [f"noise.seed={s}"]) for s in SEEDS[1:]] for c in ("esosmc", "dobtsmc")}
    say("EHA: switching gain, T, ESO and initial-state alternatives")
    G_low = R.run("dobtsmc", ["controller.gain=3000"])
    T_alt = {T: R.run("dobtsmc", [f"controller.T={T}"]) for T in (0.1, 10.0)}
    T10_low = R.run("dobtsmc", ["controller.T=10", "controller.gain=3000"])
    ESO_b5 = R.run("esosmc", ["observer.eso.b=5"])
    X0_eq = R.run("dobtsmc", ["plant.x0=[0.05, 0.0, 3.0e6, 3.0e6]"])
    X0_low = R.run("dobtsmc", ["plant.x0=[0.05, 0.0, 6.4e5, 1.0e6]"])
    VAR_nom = R.run("dobtsmc", ["plant.variation=nominal"])
    DISC = R.run("dobtsmc", ["sim.observer=discrete"])
    say(f"EHA: {MC_SEEDS} random parameter variations at gain 3000 and {gain:g}")
    mc = {}
    for g in (3000.0, gain):
        mc[g] = [R.run("dobtsmc", ["plant.variation=random", f"plant.variation_seed={s}", f"controller.gain={g}"])
                 for s in range(MC_SEEDS)]
    mc_fail = {g: sum(1 for s in v if s["diverged"] or s["x1_hw"] > FAIL_BAND) for g, v in mc.items()}

    say(f"EHA: figures and claims ({R.count} closed-loop runs)")
    figures = _figures(out_dir, R, win)

    # ------------------------------------------------------------------ numbers used below
    ds, es, ts = S["dobtsmc"], S["esosmc"], S["tsmc"]
    spread = {c: (min(s["x1_hw"] for s in v), max(s["x1_hw"] for s in v)) for c, v in SEED.items()}
    err_spread = {c: (min(s["err_hw"] for s in v), max(s["err_hw"] for s in v)) for c, v in SEED.items()}
    wtxt = f"{win[0]:g}-{win[1]:g} s"
    claims_src = {c["id"]: c for c in paper_claims()["claim"] if c["id"].startswith("eha.")}
    out = []

    def add(cid, obtained, verdict, note):
        c = claims_src[cid]
        paper = c.get("value", c["text"])
        if "unit" in c and "value" in c:
            paper = f"{c['value']:g} {c['unit']} ({c['text']})"
        out.append({"id": cid, "paper": paper if isinstance(paper, str) else c["text"], "obtained": obtained,
                    "verdict": verdict, "note": note})

    # eha.tsmc_fails
    fails = ts["diverged"] or ts["x1_hw"] >= float(sc.x0[0])
    pf = P["tsmc"]
    add("eha.tsmc_fails",
        f"TSMC: |x1| up to {_mm(ts['x1_hw'])} in {wtxt} (stroke end {_mm(eha_plant.STROKE)}; |x| max over the run "
        f"{_mm(ts['x_max'])}), DOBTSMC +-{_mm(ds['x1_hw'])}",
        "reproduced" if fails else "not reproduced",
        f"criterion: not stabilised = |x1| in the window at least x(0) = {_mm(sc.x0[0])} (it ends farther out than it "
        f"started). TSMC has no estimate of d1 (eq. 14): the position is pushed into the end stops. Printed alpha "
        f"order: TSMC |x1| up to {_mm(pf['x1_hw'])}.")

    # eha.band.esosmc  (3.5 mm read as the half-width +-3.5 mm: "10 times" the +-0.3 mm of DOBTSMC)
    v, r = _verdict(es["x1_hw"], 3.5e-3)
    add("eha.band.esosmc",
        f"ESOSMC (retuned surface c = {sc.data['controller']['esosmc']['c']}): x1 in [{_mm(es['x1_band'][0])}, "
        f"{_mm(es['x1_band'][1])}] over {wtxt}, +-{_mm(es['x1_hw'])}; with the paper's c: "
        + ("diverged" if E_paper["diverged"] else f"+-{_mm(E_paper['x1_hw'])}"),
        v,
        f"{_tol_note(r)}; 3.5 mm read as +-3.5 mm (as a full width, ratio {es['x1_hw'] * 2 / 3.5e-3:.2g}). "
        f"The paper's c = {PAPER_C} make ESOSMC's linear surface fail (x1 reaches "
        f"{'divergence' if E_paper['diverged'] else _mm(E_paper['x1_hw'])}: static gain c3/c1 = 0.86 m per m/s^2 of "
        f"ESO error); the value compared is the retuned surface's (choice). Noise seeds 0-4: "
        f"+-{_mm(spread['esosmc'][0])} to +-{_mm(spread['esosmc'][1])}. Remark-3 sign: +-{_mm(RM['esosmc']['x1_hw'])}.")

    # eha.band.dobtsmc
    v, r = _verdict(ds["x1_hw"], 0.3e-3)
    ratio_e_d = es["x1_hw"] / ds["x1_hw"]
    add("eha.band.dobtsmc",
        f"+-{_mm(ds['x1_hw'])} (x1 in [{_mm(ds['x1_band'][0])}, {_mm(ds['x1_band'][1])}] over {wtxt}); "
        f"ESOSMC/DOBTSMC = {ratio_e_d:.3g}",
        v,
        f"{_tol_note(r)}. Ours is {'tighter' if r < 1 else 'wider'} than the paper's; the ranking (DOBTSMC much more "
        f"precise than ESOSMC, paper: 10 times) holds with a factor {ratio_e_d:.3g}. Noise seeds 0-4: "
        f"+-{_mm(spread['dobtsmc'][0])} to +-{_mm(spread['dobtsmc'][1])}. Printed alpha order: x1 in "
        f"[{_mm(P['dobtsmc']['x1_band'][0])}, {_mm(P['dobtsmc']['x1_band'][1])}] (does not converge). Remark-3 sign "
        f"(same gain): +-{_mm(RM['dobtsmc']['x1_hw'])}, {_verdict(RM['dobtsmc']['x1_hw'], 0.3e-3)[0]} by the same "
        f"rule (ratio {RM['dobtsmc']['x1_hw'] / 0.3e-3:.3g}).")

    # eha.vel.dobtsmc
    v, r = _verdict(ds["x2_hw"], 2.3e-3)
    add("eha.vel.dobtsmc", f"+-{ds['x2_hw'] * 1e3:.3g} mm/s over {wtxt}", v,
        f"{_tol_note(r)}. Printed alpha order: +-{P['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s; Remark-3 sign: "
        f"+-{RM['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s.")

    # eha.vel.esosmc
    v, r = _verdict(es["x2_hw"], 5e-3)
    peak_ok = es["x2_peak"] > ds["x2_peak"]
    add("eha.vel.esosmc",
        f"+-{es['x2_hw'] * 1e3:.3g} mm/s over {wtxt}; transient peak |x2| ESOSMC {es['x2_peak'] * 1e3:.3g} mm/s vs "
        f"DOBTSMC {ds['x2_peak'] * 1e3:.3g} mm/s",
        v if peak_ok else "not reproduced",
        f"{_tol_note(r)}; the 'larger peak in the transient' part is "
        f"{'reproduced' if peak_ok else 'not reproduced'} (peak over the whole run from x = 50 mm). "
        f"Remark-3 sign: +-{RM['esosmc']['x2_hw'] * 1e3:.3g} mm/s.")

    # eha.x3_mirrors_d1
    ok = ds["corr_x3_d1"] < MIRROR_CORR and ds["mirror_resid"] < MIRROR_RESID
    add("eha.x3_mirrors_d1",
        f"DOBTSMC over {wtxt}: corr(x3, d1) = {ds['corr_x3_d1']:.4f}, rms(x3 + d1)/rms(d1) = "
        f"{ds['mirror_resid']:.2e}; ESOSMC: {es['corr_x3_d1']:.4f}, {es['mirror_resid']:.2e}",
        "reproduced" if ok else "not reproduced",
        f"criterion: corr < {MIRROR_CORR} and relative residual < {MIRROR_RESID}. x2' = x3 + d1 and x2 -> ~0 force "
        f"x3 = -d1 (eq. 46, as eq. 41 in Sec. 4.1); |d1| reaches {ds['d1_hw']:.3g} m/s^2. Printed alpha order: "
        f"corr {P['dobtsmc']['corr_x3_d1']:.4f}.")

    # eha.u.esosmc
    v, r = _verdict(es["u_hw"], 0.5)
    upeak_ok = es["u_peak"] > ds["u_peak"]
    add("eha.u.esosmc",
        f"+-{es['u_hw']:.3g} V over {wtxt}; transient peak |u| ESOSMC {es['u_peak']:.3g} V vs DOBTSMC "
        f"{ds['u_peak']:.3g} V",
        v if upeak_ok else "not reproduced",
        f"{_tol_note(r)}; the 'larger transient peaking' part is {'reproduced' if upeak_ok else 'not reproduced'}. "
        f"Remark-3 sign: +-{RM['esosmc']['u_hw']:.3g} V.")

    # eha.u.dobtsmc
    v, r = _verdict(ds["u_hw"], 0.3)
    add("eha.u.dobtsmc", f"+-{ds['u_hw']:.3g} V over {wtxt}", v,
        f"{_tol_note(r)}. Printed alpha order: +-{P['dobtsmc']['u_hw']:.3g} V; Remark-3 sign: "
        f"+-{RM['dobtsmc']['u_hw']:.3g} V.")

    # eha.est_err.dob
    v, r = _verdict(ds["err_hw"], 0.6)
    add("eha.est_err.dob",
        f"+-{ds['err_hw']:.3g} m/s^2 over {wtxt} (rms {ds['err_rms']:.3g}); DOB/ESO = "
        f"{ds['err_hw'] / es['err_hw']:.2g} (paper 0.5)",
        v,
        f"{_tol_note(r)}. The error is the pressure noise: x3 = (P1 A1 - P2 A2)/m carries "
        f"{3500 * math.hypot(sc.pn[1], sc.pn[2]) / sc.pn[0]:.2f} m/s^2 of noise per sample and enters eq. (48) "
        f"directly; without noise +-{NF['dobtsmc']['err_hw']:.2g}, with position noise only "
        f"+-{NP['dobtsmc']['err_hw']:.2g}, with 1000 Pa pressure noise +-{N1000['err_hw']:.2g} m/s^2 (the paper's "
        f"0.6 fits ~1000 Pa, not 3500 Pa, as a standard deviation). Noise seeds 0-4: +-{err_spread['dobtsmc'][0]:.3g}"
        f" to +-{err_spread['dobtsmc'][1]:.3g}. The paper's 'two-fold smaller than the ESO' is not reproduced "
        f"either: our ESO (our a1, a2, b) is at +-{es['err_hw']:.3g}. Printed alpha order: "
        f"+-{P['dobtsmc']['err_hw']:.3g}.")

    # eha.est_err.eso
    v, r = _verdict(es["err_hw"], 1.2)
    add("eha.est_err.eso", f"+-{es['err_hw']:.3g} m/s^2 over {wtxt} (rms {es['err_rms']:.3g})", v,
        f"{_tol_note(r)}. ESO gains are our choice (not given). Without noise +-{NF['esosmc']['err_hw']:.2g} "
        f"(lag of eq. 39 behind the friction term), so the ESO error is mostly lag, the DOB error mostly noise. "
        f"b = 5 instead of 20: +-{ESO_b5['err_hw']:.3g}.")

    # eha.pressures
    okp = ds["p1_below_p2"] and ds["pressures_in_range"]
    add("eha.pressures",
        f"DOBTSMC: P1 in [{ds['P1'][0] / 1e5:.4g}, {ds['P1'][1] / 1e5:.4g}] bar, P2 in [{ds['P2'][0] / 1e5:.4g}, "
        f"{ds['P2'][1] / 1e5:.4g}] bar, P1 < P2 at every sample: {ds['p1_below_p2']}; ESOSMC: P1 < P2 at every "
        f"sample: {es['p1_below_p2']}",
        "reproduced" if okp else "not reproduced",
        "criterion: P1 < P2 at every sample and both in [0, 150 bar]. It depends on our initial pressure level "
        "(x0: P2 = 30 bar, P1 = P2 A2/A1): the loop holds x3 = -d1, |d1| <= ~130 m/s^2, i.e. |P1 A1 - P2 A2| <= "
        "~1.2 kN, so P1 < P2 follows when P2 > ~17 bar; the paper's reason (A1 > A2) alone does not imply it. "
        f"Started from P1 = P2 = 30 bar: P1 < P2 at {100 * X0_eq.get('p1_below_p2_frac', float('nan')):.1f} % of the "
        f"samples; from P1 = 6.4, P2 = 10 bar: {100 * X0_low.get('p1_below_p2_frac', float('nan')):.1f} %.")

    # ------------------------------------------------------------------ choices
    mc_mid = {g: float(np.median([s["x1_hw"] for s in v if not s["diverged"]] or [math.nan])) for g, v in mc.items()}
    choices = [
        "Noise: the paper's 'covariance {0.0005 m, 3500 Pa, 3500 Pa}' is read as standard deviations; velocity is "
        f"measured noise-free. Read as variances (position std 22 mm, pressure std 59 Pa): DOBTSMC x1 in "
        f"[{_mm(NVAR['dobtsmc']['x1_band'][0])}, {_mm(NVAR['dobtsmc']['x1_band'][1])}], ESOSMC +-"
        f"{_mm(NVAR['esosmc']['x1_hw'])}, DOB error +-{NVAR['dobtsmc']['err_hw']:.2g} m/s^2 - no figure of the "
        "paper looks like that, so the standard-deviation reading is kept.",
        f"alpha: eq. (37) order alpha = [1/7, 1/5, 1/3] (default) instead of the printed [1/3, 1/5, 1/7]. Printed "
        f"order: DOBTSMC x1 stays in [{_mm(P['dobtsmc']['x1_band'][0])}, {_mm(P['dobtsmc']['x1_band'][1])}] over "
        f"{wtxt} (no convergence, against Fig. 8); eq.-37 order: +-{_mm(ds['x1_hw'])}.",
        f"sgn(sigma): the exact sigma of eq. (49) (x3' noise-free from the simulated plant), as eqs. (50)-(51) with "
        f"(22)-(23) state. Remark 3's sgn(h(t) - h(t - Ts)) at the same gain: DOBTSMC +-{_mm(RM['dobtsmc']['x1_hw'])},"
        f" +-{RM['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s, +-{RM['dobtsmc']['u_hw']:.3g} V; ESOSMC "
        f"+-{_mm(RM['esosmc']['x1_hw'])}; at gain 3000 DOBTSMC "
        + ("diverges" if RM_low["diverged"] else f"+-{_mm(RM_low['x1_hw'])}")
        + " (the pressure noise makes the increment of h mostly noise).",
        f"Switching gain rho2 + kT + eta = {gain:g} with T = {sc.data['controller']['T']:g}. Design rule of eq. (7) "
        f"after the transient: >= ~2.7e3. With the listed variation gain 3000 gives +-{_mm(G_low['x1_hw'])} "
        f"(default +-{_mm(ds['x1_hw'])}); over {MC_SEEDS} random +-5 % parameter variations "
        f"{mc_fail[3000.0]}/{MC_SEEDS} runs leave +-{_mm(FAIL_BAND)} at gain 3000 and {mc_fail[gain]}/{MC_SEEDS} at "
        f"{gain:g} (median band +-{_mm(mc_mid[3000.0])} vs +-{_mm(mc_mid[gain])}): a stiffness residual ~ dk x2 "
        "in the matched disturbance needs the larger gain in the transient.",
        f"T = {sc.data['controller']['T']:g} (not given): T = 0.1 gives +-{_mm(T_alt[0.1]['x1_hw'])}, T = 10 gives "
        f"+-{_mm(T_alt[10.0]['x1_hw'])} at gain {gain:g} and "
        + ("diverges" if T10_low["diverged"] else f"+-{_mm(T10_low['x1_hw'])}")
        + " at gain 3000 (kT >= T phi2 violated).",
        f"ESO (eq. 39, not given): a1 = {sc.data['observer']['eso']['a1']:g}, a2 = {sc.data['observer']['eso']['a2']:g}"
        f", b = {sc.data['observer']['eso']['b']:g} (linearised bandwidth 200 rad/s, a2 above |d1'|). Error "
        f"+-{es['err_hw']:.3g} m/s^2; b = 5: +-{ESO_b5['err_hw']:.3g} m/s^2 and ESOSMC +-{_mm(ESO_b5['x1_hw'])}.",
        f"ESOSMC surface retuned to c = {sc.data['controller']['esosmc']['c']} ((p + 20)^3, a decade below the ESO): "
        f"+-{_mm(es['x1_hw'])}. The paper's c = {PAPER_C}: "
        + ("diverged" if E_paper["diverged"] else f"+-{_mm(E_paper['x1_hw'])}, |x| max {_mm(E_paper['x_max'])}")
        + ".",
        f"Initial state x0 = [50 mm, 0, {sc.x0[2] / 1e5:.4g} bar, {sc.x0[3] / 1e5:.4g} bar] (x3(0) = 0). DOBTSMC enters "
        f"and stays in +-{_mm(float(sc.data['metrics']['settle_band']))} at t = {ds['settle_s']:.3g} s. From "
        f"P1 = P2 = 30 bar: band +-{_mm(X0_eq['x1_hw'])}, P1 < P2 at {100 * X0_eq.get('p1_below_p2_frac', 0):.1f} % "
        f"of the samples; from 6.4/10 bar: band +-{_mm(X0_low['x1_hw'])}, "
        f"{100 * X0_low.get('p1_below_p2_frac', 0):.1f} %.",
        f"Simulated time t_end = {sc.t_end:g} s, metrics over the last half ({wtxt}).",
        "Parameter variation 'listed' (Table 4 as printed, every variance '+'): the listed variances are nearly "
        "proportional (A1, A2, V10, V20, m, D1 all +~5 %), so A/m, A/V and D/m change by < 0.1 % and the plant "
        f"barely differs from the nominal model: nominal plant +-{VAR_nom['x1_hw'] * 1e3:.4g} mm vs listed "
        f"+-{ds['x1_hw'] * 1e3:.4g} mm. Random variations are harder (see the gain choice).",
        f"Observer integrated with the plant in the RK4 stages (continuous block); as a discrete block (forward "
        f"Euler at 1 ms): DOBTSMC +-{_mm(DISC['x1_hw'])}, DOB error +-{DISC['err_hw']:.3g} m/s^2.",
        f"Verdict tolerance: factor {TOL_FACTOR:g} on each quantitative value; noise seeds 0-4 move the DOBTSMC band "
        f"between +-{_mm(spread['dobtsmc'][0])} and +-{_mm(spread['dobtsmc'][1])}, the ESOSMC band between "
        f"+-{_mm(spread['esosmc'][0])} and +-{_mm(spread['esosmc'][1])}.",
    ]
    numbers = {"default": S, "printed_alpha": P, "esosmc_paper_c": E_paper, "remark3": RM,
               "remark3_gain3000": RM_low, "noise_free": NF, "position_noise_only": NP,
               "pressure_noise_1000": N1000, "noise_as_variance": NVAR, "gain3000": G_low, "T": T_alt,
               "T10_gain3000": T10_low, "eso_b5": ESO_b5, "x0_equal_pressures": X0_eq, "x0_low_pressures": X0_low,
               "variation_nominal": VAR_nom, "observer_discrete": DISC, "mc_fail": mc_fail,
               "seed_spread_x1": spread, "seed_spread_err": err_spread}
    return {"claims": out, "choices": choices, "figures": figures, "numbers": numbers}
