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
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis.metrics import default_window, settle_time
from ..errors import SimulationDiverged
from ..plants import eha as eha_plant
from ..scenario import load_scenario
from ..sim.engine import simulate
from .claims import Claim, paper_statement, verdict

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
    """The factor-TOL_FACTOR rule of the module docstring: (verdict, ratio ours/paper)."""
    r = _ratio(obtained, paper)
    ok = math.isfinite(r) and 1.0 / TOL_FACTOR <= r <= TOL_FACTOR
    return verdict(ok), r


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
@dataclass
class Measured:
    """Every closed-loop statistic the claims and choices quote (one :func:`stats` dict per run)."""

    scenario: Any                  # the resolved ``eha`` scenario
    gain: float                    # its switching gain rho2 + kT + eta
    default: dict                  # controller -> stats, the scenario as built in
    printed_alpha: dict            # tsmc, dobtsmc with the printed alpha order
    esosmc_paper_c: dict           # ESOSMC with the paper's c
    remark3: dict                  # esosmc, dobtsmc with Remark 3's sign
    remark3_gain3000: dict
    noise_free: dict
    position_noise_only: dict
    pressure_noise_1000: dict
    noise_as_variance: dict
    seeds: dict                    # controller -> [stats per noise seed in SEEDS]
    gain3000: dict
    T: dict                        # T -> stats
    T10_gain3000: dict
    eso_b5: dict
    x0_equal_pressures: dict
    x0_low_pressures: dict
    variation_nominal: dict
    observer_discrete: dict
    mc: dict                       # gain -> [stats per random parameter variation]

    @property
    def window(self):
        return self.default["dobtsmc"]["window"]

    @property
    def wtxt(self):
        return f"{self.window[0]:g}-{self.window[1]:g} s"

    def spread(self, key):
        """controller -> (min, max) of ``key`` over the noise seeds."""
        return {c: (min(s[key] for s in v), max(s[key] for s in v)) for c, v in self.seeds.items()}

    @property
    def mc_fail(self):
        """gain -> number of random variations that diverge or leave +-FAIL_BAND."""
        return {g: sum(1 for s in v if s["diverged"] or s["x1_hw"] > FAIL_BAND) for g, v in self.mc.items()}

    def numbers(self):
        """The statistics behind the text, as ``reproduce_eha`` returns them (SI units)."""
        return {"default": self.default, "printed_alpha": self.printed_alpha, "esosmc_paper_c": self.esosmc_paper_c,
                "remark3": self.remark3, "remark3_gain3000": self.remark3_gain3000, "noise_free": self.noise_free,
                "position_noise_only": self.position_noise_only, "pressure_noise_1000": self.pressure_noise_1000,
                "noise_as_variance": self.noise_as_variance, "gain3000": self.gain3000, "T": self.T,
                "T10_gain3000": self.T10_gain3000, "eso_b5": self.eso_b5,
                "x0_equal_pressures": self.x0_equal_pressures, "x0_low_pressures": self.x0_low_pressures,
                "variation_nominal": self.variation_nominal, "observer_discrete": self.observer_discrete,
                "mc_fail": self.mc_fail, "seed_spread_x1": self.spread("x1_hw"),
                "seed_spread_err": self.spread("err_hw")}


def _run_readings(runs):
    """The readings the paper leaves open: alpha order, ESOSMC's c, the sign source."""
    alpha_printed = f"controller.alpha=[{', '.join(repr(a) for a in PRINTED_ALPHA)}]"
    paper_c = f"controller.esosmc.c=[{', '.join(repr(c) for c in PAPER_C)}]"
    return {
        "printed_alpha": {c: runs.run(c, [alpha_printed], keep=f"{c}_printed") for c in ("tsmc", "dobtsmc")},
        "esosmc_paper_c": runs.run("esosmc", [paper_c]),
        "remark3": {c: runs.run(c, ["controller.sign=remark3"]) for c in ("esosmc", "dobtsmc")},
        "remark3_gain3000": runs.run("dobtsmc", ["controller.sign=remark3", "controller.gain=3000"]),
    }


def _run_noise(runs, default):
    """The noise readings (none, position only, 1000 Pa, as variances) and the noise seeds."""
    return {
        "noise_free": {c: runs.run(c, ["noise.level=[0.0, 0.0, 0.0, 0.0]"]) for c in ("esosmc", "dobtsmc")},
        "position_noise_only": {c: runs.run(c, ["noise.level=[0.0005, 0.0, 0.0, 0.0]"])
                                for c in ("esosmc", "dobtsmc")},
        "pressure_noise_1000": runs.run("dobtsmc", ["noise.level=[0.0005, 0.0, 1000.0, 1000.0]"]),
        "noise_as_variance": {c: runs.run(c, ["noise.kind=variance"]) for c in ("esosmc", "dobtsmc")},
        "seeds": {c: [default[c]] + [runs.run(c, [f"noise.seed={s}"]) for s in SEEDS[1:]]
                  for c in ("esosmc", "dobtsmc")},
    }


def _run_settings(runs):
    """The settings the paper does not give: gain, T, ESO, initial state, variation, observer block."""
    return {
        "gain3000": runs.run("dobtsmc", ["controller.gain=3000"]),
        "T": {T: runs.run("dobtsmc", [f"controller.T={T}"]) for T in (0.1, 10.0)},
        "T10_gain3000": runs.run("dobtsmc", ["controller.T=10", "controller.gain=3000"]),
        "eso_b5": runs.run("esosmc", ["observer.eso.b=5"]),
        "x0_equal_pressures": runs.run("dobtsmc", ["plant.x0=[0.05, 0.0, 3.0e6, 3.0e6]"]),
        "x0_low_pressures": runs.run("dobtsmc", ["plant.x0=[0.05, 0.0, 6.4e5, 1.0e6]"]),
        "variation_nominal": runs.run("dobtsmc", ["plant.variation=nominal"]),
        "observer_discrete": runs.run("dobtsmc", ["sim.observer=discrete"]),
    }


def _run_variations(runs, gain):
    """DOBTSMC over MC_SEEDS random parameter variations at gain 3000 and at the scenario's gain."""
    return {g: [runs.run("dobtsmc", ["plant.variation=random", f"plant.variation_seed={s}", f"controller.gain={g}"])
                for s in range(MC_SEEDS)]
            for g in (3000.0, gain)}


def _measure(runs, say):
    """Run every closed loop the claims and choices need (progress: five steps)."""
    sc = runs.base
    gain = float(sc.data["controller"]["gain"])
    say("EHA: default scenario (TSMC, ESOSMC, DOBTSMC)")
    default = {c: runs.run(c, keep=c) for c in ("tsmc", "esosmc", "dobtsmc")}
    say("EHA: printed alpha order, ESOSMC with the paper's c, Remark-3 sign")
    readings = _run_readings(runs)
    say("EHA: noise readings and noise seeds")
    noise = _run_noise(runs, default)
    say("EHA: switching gain, T, ESO and initial-state alternatives")
    settings = _run_settings(runs)
    say(f"EHA: {MC_SEEDS} random parameter variations at gain 3000 and {gain:g}")
    mc = _run_variations(runs, gain)
    return Measured(scenario=sc, gain=gain, default=default, mc=mc, **readings, **noise, **settings)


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
    runs = _Runs(say)
    m = _measure(runs, say)
    say(f"EHA: figures and claims ({runs.count} closed-loop runs)")
    figures = _figures(out_dir, runs, m.window)
    claims = [make(m).as_dict() for make in CLAIMS]
    return {"claims": claims, "choices": _choices_readings(m) + _choices_settings(m), "figures": figures,
            "numbers": m.numbers()}


# ----------------------------------------------------------------------------- the claims
def _claim(cid, obtained, judged, note):
    return Claim(cid, paper_statement(cid), obtained, judged, note)


def _claim_tsmc_fails(m):
    sc, ts, ds, pf = m.scenario, m.default["tsmc"], m.default["dobtsmc"], m.printed_alpha["tsmc"]
    fails = ts["diverged"] or ts["x1_hw"] >= float(sc.x0[0])
    return _claim(
        "eha.tsmc_fails",
        f"TSMC: |x1| up to {_mm(ts['x1_hw'])} in {m.wtxt} (stroke end {_mm(eha_plant.STROKE)}; |x| max over the run "
        f"{_mm(ts['x_max'])}), DOBTSMC +-{_mm(ds['x1_hw'])}",
        verdict(fails),
        f"criterion: not stabilised = |x1| in the window at least x(0) = {_mm(sc.x0[0])} (it ends farther out than it "
        f"started). TSMC has no estimate of d1 (eq. 14): the position is pushed into the end stops. Printed alpha "
        f"order: TSMC |x1| up to {_mm(pf['x1_hw'])}.")


def _claim_band_esosmc(m):
    # 3.5 mm read as the half-width +-3.5 mm: "10 times" the +-0.3 mm of DOBTSMC
    es, e_paper, spread = m.default["esosmc"], m.esosmc_paper_c, m.spread("x1_hw")
    v, r = _verdict(es["x1_hw"], 3.5e-3)
    return _claim(
        "eha.band.esosmc",
        f"ESOSMC (retuned surface c = {m.scenario.data['controller']['esosmc']['c']}): x1 in "
        f"[{_mm(es['x1_band'][0])}, {_mm(es['x1_band'][1])}] over {m.wtxt}, +-{_mm(es['x1_hw'])}; with the paper's c: "
        + ("diverged" if e_paper["diverged"] else f"+-{_mm(e_paper['x1_hw'])}"),
        v,
        f"{_tol_note(r)}; 3.5 mm read as +-3.5 mm (as a full width, ratio {es['x1_hw'] * 2 / 3.5e-3:.2g}). "
        f"The paper's c = {PAPER_C} make ESOSMC's linear surface fail (x1 reaches "
        f"{'divergence' if e_paper['diverged'] else _mm(e_paper['x1_hw'])}: static gain c3/c1 = 0.86 m per m/s^2 of "
        f"ESO error); the value compared is the retuned surface's (choice). Noise seeds 0-4: "
        f"+-{_mm(spread['esosmc'][0])} to +-{_mm(spread['esosmc'][1])}. Remark-3 sign: "
        f"+-{_mm(m.remark3['esosmc']['x1_hw'])}.")


def _claim_band_dobtsmc(m):
    ds, es, pd, rd = m.default["dobtsmc"], m.default["esosmc"], m.printed_alpha["dobtsmc"], m.remark3["dobtsmc"]
    spread = m.spread("x1_hw")
    v, r = _verdict(ds["x1_hw"], 0.3e-3)
    ratio_e_d = es["x1_hw"] / ds["x1_hw"]
    return _claim(
        "eha.band.dobtsmc",
        f"+-{_mm(ds['x1_hw'])} (x1 in [{_mm(ds['x1_band'][0])}, {_mm(ds['x1_band'][1])}] over {m.wtxt}); "
        f"ESOSMC/DOBTSMC = {ratio_e_d:.3g}",
        v,
        f"{_tol_note(r)}. Ours is {'tighter' if r < 1 else 'wider'} than the paper's; the ranking (DOBTSMC much more "
        f"precise than ESOSMC, paper: 10 times) holds with a factor {ratio_e_d:.3g}. Noise seeds 0-4: "
        f"+-{_mm(spread['dobtsmc'][0])} to +-{_mm(spread['dobtsmc'][1])}. Printed alpha order: x1 in "
        f"[{_mm(pd['x1_band'][0])}, {_mm(pd['x1_band'][1])}] (does not converge). Remark-3 sign "
        f"(same gain): +-{_mm(rd['x1_hw'])}, {_verdict(rd['x1_hw'], 0.3e-3)[0]} by the same "
        f"rule (ratio {rd['x1_hw'] / 0.3e-3:.3g}).")


def _claim_vel_dobtsmc(m):
    ds = m.default["dobtsmc"]
    v, r = _verdict(ds["x2_hw"], 2.3e-3)
    return _claim(
        "eha.vel.dobtsmc", f"+-{ds['x2_hw'] * 1e3:.3g} mm/s over {m.wtxt}", v,
        f"{_tol_note(r)}. Printed alpha order: +-{m.printed_alpha['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s; Remark-3 sign: "
        f"+-{m.remark3['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s.")


def _claim_vel_esosmc(m):
    es, ds = m.default["esosmc"], m.default["dobtsmc"]
    v, r = _verdict(es["x2_hw"], 5e-3)
    peak_ok = es["x2_peak"] > ds["x2_peak"]
    return _claim(
        "eha.vel.esosmc",
        f"+-{es['x2_hw'] * 1e3:.3g} mm/s over {m.wtxt}; transient peak |x2| ESOSMC {es['x2_peak'] * 1e3:.3g} mm/s vs "
        f"DOBTSMC {ds['x2_peak'] * 1e3:.3g} mm/s",
        v if peak_ok else verdict(False),
        f"{_tol_note(r)}; the 'larger peak in the transient' part is "
        f"{verdict(peak_ok)} (peak over the whole run from x = 50 mm). "
        f"Remark-3 sign: +-{m.remark3['esosmc']['x2_hw'] * 1e3:.3g} mm/s.")


def _claim_x3_mirrors_d1(m):
    ds, es, pd = m.default["dobtsmc"], m.default["esosmc"], m.printed_alpha["dobtsmc"]
    ok = ds["corr_x3_d1"] < MIRROR_CORR and ds["mirror_resid"] < MIRROR_RESID
    return _claim(
        "eha.x3_mirrors_d1",
        f"DOBTSMC over {m.wtxt}: corr(x3, d1) = {ds['corr_x3_d1']:.4f}, rms(x3 + d1)/rms(d1) = "
        f"{ds['mirror_resid']:.2e}; ESOSMC: {es['corr_x3_d1']:.4f}, {es['mirror_resid']:.2e}",
        verdict(ok),
        f"criterion: corr < {MIRROR_CORR} and relative residual < {MIRROR_RESID}. x2' = x3 + d1 and x2 -> ~0 force "
        f"x3 = -d1 (eq. 46, as eq. 41 in Sec. 4.1); |d1| reaches {ds['d1_hw']:.3g} m/s^2. Printed alpha order: "
        f"corr {pd['corr_x3_d1']:.4f}.")


def _claim_u_esosmc(m):
    es, ds = m.default["esosmc"], m.default["dobtsmc"]
    v, r = _verdict(es["u_hw"], 0.5)
    upeak_ok = es["u_peak"] > ds["u_peak"]
    return _claim(
        "eha.u.esosmc",
        f"+-{es['u_hw']:.3g} V over {m.wtxt}; transient peak |u| ESOSMC {es['u_peak']:.3g} V vs DOBTSMC "
        f"{ds['u_peak']:.3g} V",
        v if upeak_ok else verdict(False),
        f"{_tol_note(r)}; the 'larger transient peaking' part is {verdict(upeak_ok)}. "
        f"Remark-3 sign: +-{m.remark3['esosmc']['u_hw']:.3g} V.")


def _claim_u_dobtsmc(m):
    ds = m.default["dobtsmc"]
    v, r = _verdict(ds["u_hw"], 0.3)
    return _claim(
        "eha.u.dobtsmc", f"+-{ds['u_hw']:.3g} V over {m.wtxt}", v,
        f"{_tol_note(r)}. Printed alpha order: +-{m.printed_alpha['dobtsmc']['u_hw']:.3g} V; Remark-3 sign: "
        f"+-{m.remark3['dobtsmc']['u_hw']:.3g} V.")


def _claim_est_err_dob(m):
    sc, ds, es, err_spread = m.scenario, m.default["dobtsmc"], m.default["esosmc"], m.spread("err_hw")
    v, r = _verdict(ds["err_hw"], 0.6)
    return _claim(
        "eha.est_err.dob",
        f"+-{ds['err_hw']:.3g} m/s^2 over {m.wtxt} (rms {ds['err_rms']:.3g}); DOB/ESO = "
        f"{ds['err_hw'] / es['err_hw']:.2g} (paper 0.5)",
        v,
        f"{_tol_note(r)}. The error is the pressure noise: x3 = (P1 A1 - P2 A2)/m carries "
        f"{3500 * math.hypot(sc.pn[1], sc.pn[2]) / sc.pn[0]:.2f} m/s^2 of noise per sample and enters eq. (48) "
        f"directly; without noise +-{m.noise_free['dobtsmc']['err_hw']:.2g}, with position noise only "
        f"+-{m.position_noise_only['dobtsmc']['err_hw']:.2g}, with 1000 Pa pressure noise "
        f"+-{m.pressure_noise_1000['err_hw']:.2g} m/s^2 (the paper's "
        f"0.6 fits ~1000 Pa, not 3500 Pa, as a standard deviation). Noise seeds 0-4: +-{err_spread['dobtsmc'][0]:.3g}"
        f" to +-{err_spread['dobtsmc'][1]:.3g}. The paper's 'two-fold smaller than the ESO' is not reproduced "
        f"either: our ESO (our a1, a2, b) is at +-{es['err_hw']:.3g}. Printed alpha order: "
        f"+-{m.printed_alpha['dobtsmc']['err_hw']:.3g}.")


def _claim_est_err_eso(m):
    es = m.default["esosmc"]
    v, r = _verdict(es["err_hw"], 1.2)
    return _claim(
        "eha.est_err.eso", f"+-{es['err_hw']:.3g} m/s^2 over {m.wtxt} (rms {es['err_rms']:.3g})", v,
        f"{_tol_note(r)}. ESO gains are our choice (not given). Without noise "
        f"+-{m.noise_free['esosmc']['err_hw']:.2g} "
        f"(lag of eq. 39 behind the friction term), so the ESO error is mostly lag, the DOB error mostly noise. "
        f"b = 5 instead of 20: +-{m.eso_b5['err_hw']:.3g}.")


def _claim_pressures(m):
    ds, es, x0_eq, x0_low = m.default["dobtsmc"], m.default["esosmc"], m.x0_equal_pressures, m.x0_low_pressures
    okp = ds["p1_below_p2"] and ds["pressures_in_range"]
    return _claim(
        "eha.pressures",
        f"DOBTSMC: P1 in [{ds['P1'][0] / 1e5:.4g}, {ds['P1'][1] / 1e5:.4g}] bar, P2 in [{ds['P2'][0] / 1e5:.4g}, "
        f"{ds['P2'][1] / 1e5:.4g}] bar, P1 < P2 at every sample: {ds['p1_below_p2']}; ESOSMC: P1 < P2 at every "
        f"sample: {es['p1_below_p2']}",
        verdict(okp),
        "criterion: P1 < P2 at every sample and both in [0, 150 bar]. It depends on our initial pressure level "
        "(x0: P2 = 30 bar, P1 = P2 A2/A1): the loop holds x3 = -d1, |d1| <= ~130 m/s^2, i.e. |P1 A1 - P2 A2| <= "
        "~1.2 kN, so P1 < P2 follows when P2 > ~17 bar; the paper's reason (A1 > A2) alone does not imply it. "
        f"Started from P1 = P2 = 30 bar: P1 < P2 at {100 * x0_eq.get('p1_below_p2_frac', float('nan')):.1f} % of the "
        f"samples; from P1 = 6.4, P2 = 10 bar: {100 * x0_low.get('p1_below_p2_frac', float('nan')):.1f} %.")


CLAIMS = (_claim_tsmc_fails, _claim_band_esosmc, _claim_band_dobtsmc, _claim_vel_dobtsmc, _claim_vel_esosmc,
          _claim_x3_mirrors_d1, _claim_u_esosmc, _claim_u_dobtsmc, _claim_est_err_dob, _claim_est_err_eso,
          _claim_pressures)


# ----------------------------------------------------------------------------- the choices
def _choices_readings(m):
    """How we read the paper where it is ambiguous: noise, alpha, sgn(sigma)."""
    ds, nv, pd, rm, rl = (m.default["dobtsmc"], m.noise_as_variance, m.printed_alpha["dobtsmc"], m.remark3,
                          m.remark3_gain3000)
    return [
        "Noise: the paper's 'covariance {0.0005 m, 3500 Pa, 3500 Pa}' is read as standard deviations; velocity is "
        f"measured noise-free. Read as variances (position std 22 mm, pressure std 59 Pa): DOBTSMC x1 in "
        f"[{_mm(nv['dobtsmc']['x1_band'][0])}, {_mm(nv['dobtsmc']['x1_band'][1])}], ESOSMC +-"
        f"{_mm(nv['esosmc']['x1_hw'])}, DOB error +-{nv['dobtsmc']['err_hw']:.2g} m/s^2 - no figure of the "
        "paper looks like that, so the standard-deviation reading is kept.",
        f"alpha: eq. (37) order alpha = [1/7, 1/5, 1/3] (default) instead of the printed [1/3, 1/5, 1/7]. Printed "
        f"order: DOBTSMC x1 stays in [{_mm(pd['x1_band'][0])}, {_mm(pd['x1_band'][1])}] over "
        f"{m.wtxt} (no convergence, against Fig. 8); eq.-37 order: +-{_mm(ds['x1_hw'])}.",
        f"sgn(sigma): the exact sigma of eq. (49) (x3' noise-free from the simulated plant), as eqs. (50)-(51) with "
        f"(22)-(23) state. Remark 3's sgn(h(t) - h(t - Ts)) at the same gain: DOBTSMC +-{_mm(rm['dobtsmc']['x1_hw'])},"
        f" +-{rm['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s, +-{rm['dobtsmc']['u_hw']:.3g} V; ESOSMC "
        f"+-{_mm(rm['esosmc']['x1_hw'])}; at gain 3000 DOBTSMC "
        + ("diverges" if rl["diverged"] else f"+-{_mm(rl['x1_hw'])}")
        + " (the pressure noise makes the increment of h mostly noise).",
    ]


def _choices_settings(m):
    """The settings the paper does not give, each with its measured effect."""
    sc, gain, ds, es = m.scenario, m.gain, m.default["dobtsmc"], m.default["esosmc"]
    mc_fail, spread = m.mc_fail, m.spread("x1_hw")
    mc_mid = {g: float(np.median([s["x1_hw"] for s in v if not s["diverged"]] or [math.nan])) for g, v in m.mc.items()}
    x0_eq, x0_low, e_paper = m.x0_equal_pressures, m.x0_low_pressures, m.esosmc_paper_c
    return [
        f"Switching gain rho2 + kT + eta = {gain:g} with T = {sc.data['controller']['T']:g}. Design rule of eq. (7) "
        f"after the transient: >= ~2.7e3. With the listed variation gain 3000 gives +-{_mm(m.gain3000['x1_hw'])} "
        f"(default +-{_mm(ds['x1_hw'])}); over {MC_SEEDS} random +-5 % parameter variations "
        f"{mc_fail[3000.0]}/{MC_SEEDS} runs leave +-{_mm(FAIL_BAND)} at gain 3000 and {mc_fail[gain]}/{MC_SEEDS} at "
        f"{gain:g} (median band +-{_mm(mc_mid[3000.0])} vs +-{_mm(mc_mid[gain])}): a stiffness residual ~ dk x2 "
        "in the matched disturbance needs the larger gain in the transient.",
        f"T = {sc.data['controller']['T']:g} (not given): T = 0.1 gives +-{_mm(m.T[0.1]['x1_hw'])}, T = 10 gives "
        f"+-{_mm(m.T[10.0]['x1_hw'])} at gain {gain:g} and "
        + ("diverges" if m.T10_gain3000["diverged"] else f"+-{_mm(m.T10_gain3000['x1_hw'])}")
        + " at gain 3000 (kT >= T phi2 violated).",
        f"ESO (eq. 39, not given): a1 = {sc.data['observer']['eso']['a1']:g}, a2 = {sc.data['observer']['eso']['a2']:g}"
        f", b = {sc.data['observer']['eso']['b']:g} (linearised bandwidth 200 rad/s, a2 above |d1'|). Error "
        f"+-{es['err_hw']:.3g} m/s^2; b = 5: +-{m.eso_b5['err_hw']:.3g} m/s^2 and ESOSMC +-{_mm(m.eso_b5['x1_hw'])}.",
        f"ESOSMC surface retuned to c = {sc.data['controller']['esosmc']['c']} ((p + 20)^3, a decade below the ESO): "
        f"+-{_mm(es['x1_hw'])}. The paper's c = {PAPER_C}: "
        + ("diverged" if e_paper["diverged"] else f"+-{_mm(e_paper['x1_hw'])}, |x| max {_mm(e_paper['x_max'])}")
        + ".",
        f"Initial state x0 = [50 mm, 0, {sc.x0[2] / 1e5:.4g} bar, {sc.x0[3] / 1e5:.4g} bar] (x3(0) = 0). "
        f"DOBTSMC enters and stays in +-{_mm(float(sc.data['metrics']['settle_band']))} at t = {ds['settle_s']:.3g} s. "
        f"From "
        f"P1 = P2 = 30 bar: band +-{_mm(x0_eq['x1_hw'])}, P1 < P2 at {100 * x0_eq.get('p1_below_p2_frac', 0):.1f} % "
        f"of the samples; from 6.4/10 bar: band +-{_mm(x0_low['x1_hw'])}, "
        f"{100 * x0_low.get('p1_below_p2_frac', 0):.1f} %.",
        f"Simulated time t_end = {sc.t_end:g} s, metrics over the last half ({m.wtxt}).",
        "Parameter variation 'listed' (Table 4 as printed, every variance '+'): the listed variances are nearly "
        "proportional (A1, A2, V10, V20, m, D1 all +~5 %), so A/m, A/V and D/m change by < 0.1 % and the plant "
        f"barely differs from the nominal model: nominal plant +-{m.variation_nominal['x1_hw'] * 1e3:.4g} mm vs listed "
        f"+-{ds['x1_hw'] * 1e3:.4g} mm. Random variations are harder (see the gain choice).",
        f"Observer integrated with the plant in the RK4 stages (continuous block); as a discrete block (forward "
        f"Euler at 1 ms): DOBTSMC +-{_mm(m.observer_discrete['x1_hw'])}, DOB error "
        f"+-{m.observer_discrete['err_hw']:.3g} m/s^2.",
        f"Verdict tolerance: factor {TOL_FACTOR:g} on each quantitative value; noise seeds 0-4 move the DOBTSMC band "
        f"between +-{_mm(spread['dobtsmc'][0])} and +-{_mm(spread['dobtsmc'][1])}, the ESOSMC band between "
        f"+-{_mm(spread['esosmc'][0])} and +-{_mm(spread['esosmc'][1])}.",
    ]
