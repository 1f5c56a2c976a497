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

import dataclasses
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
from ..plotting.paper import eha_figures
from .claims import Claim, paper_statement, verdict

TOL_FACTOR = 2.0
PRINTED_ALPHA = [1.0 / 3.0, 1.0 / 5.0, 1.0 / 7.0]  # alpha1, alpha2, alpha3 as printed in Sec. 4.2
PAPER_C = [315.6, 500.0, 270.0]
MIRROR_CORR = -0.9  # corr(x3, d1) must be below this ...
MIRROR_RESID = 0.1  # ... and rms(x3 + d1) / rms(d1) below this, over the metrics window
FIGURES = (
    "fig8_position.png",
    "fig9_velocity.png",
    "fig10_x3_d1.png",
    "fig11_control.png",
    "fig12_estimation_error.png",
    "fig13_pressures.png",
)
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
        "pressures_in_range": bool(
            P1.min() >= eha_plant.P_MIN
            and P2.min() >= eha_plant.P_MIN
            and P1.max() <= eha_plant.P_MAX
            and P2.max() <= eha_plant.P_MAX
        ),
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
    return {
        "diverged": True,
        "why": str(exc),
        "window": (nan, nan),
        "x1_band": (-inf, inf),
        "x1_hw": inf,
        "x2_hw": inf,
        "u_hw": inf,
        "x2_peak": inf,
        "u_peak": inf,
        "x_max": nan,
        "P1": (nan, nan),
        "P2": (nan, nan),
        "p1_below_p2": False,
        "p1_below_p2_frac": nan,
        "pressures_in_range": False,
        "corr_x3_d1": nan,
        "mirror_resid": nan,
        "d1_hw": nan,
        "err_hw": inf,
        "err_rms": inf,
        "settle_s": nan,
    }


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
    """The factor rule as the notes state it."""
    return f"ratio ours/paper = {r:.2g}; tolerance: ratio in [1/{TOL_FACTOR:g}, {TOL_FACTOR:g}] (module docstring)"


def _hw(s, key, unit_scale=1.0, unit=""):
    if s.get("diverged"):
        return "diverged"
    return f"+-{s[key] * unit_scale:.3g}{unit}"


# ----------------------------------------------------------------------------- the study
def idealised_sets(sc) -> list[str]:
    """Settings that turn the built-in default into the idealised reference (the former default).

    The exact sgn(sigma) (true x3' of the simulated plant, which no sensor gives), no
    actuator limit, and the common switching gain ``controller.gain`` for every controller.
    """
    common = float(sc.data["controller"]["gain"])
    return ["controller.sign=exact", "plant.u_limit=0"] + [
        f"controller.{c}.gain={common!r}" for c in ("tsmc", "esosmc", "dobtsmc")
    ]


def _remark3_tau_ts_sets(sc) -> list[str]:
    """The idealised reference with the paper's literal Remark 3 (tau = Ts) instead of the exact sign."""
    sets = [s for s in idealised_sets(sc) if s != "controller.sign=exact"]
    return sets + ["controller.sign=remark3"] + [f"controller.{c}.sign_lag=1" for c in ("tsmc", "esosmc", "dobtsmc")]


def sign_text(spec) -> str:
    """The sign source of one controller spec in words."""
    if spec.sign == "remark3":
        return f"Remark 3 over tau = {spec.sign_lag} Ts"
    return {"exact": "exact sigma", "observer": "eq. (32) observer"}.get(spec.sign, spec.sign)


@dataclass
class Measured:
    """Every closed-loop statistic the claims and choices quote (one :func:`stats` dict per run).

    ``default`` is the built-in scenario (the deployable default, the verdicts' basis);
    ``idealised`` the same with :func:`idealised_sets`; the alternatives vary the default.
    """

    scenario: Any  # the resolved ``eha`` scenario (deployable default)
    default: dict  # controller -> stats
    idealised: dict  # controller -> stats, exact sign, no limit, common gain
    no_limit: dict  # esosmc, dobtsmc: the default without the actuator limit
    printed_alpha: dict  # tsmc, dobtsmc with the printed alpha order
    esosmc_paper_c: dict  # ESOSMC with the paper's c
    remark3_tau_ts: dict  # esosmc, dobtsmc: idealised but Remark 3 with tau = Ts (the paper's)
    remark3_tau_ts_gain3000: dict
    noise_free: dict
    position_noise_only: dict
    pressure_noise_1000: dict
    noise_as_variance: dict
    seeds: dict  # controller -> [stats per noise seed in SEEDS]
    gain3000: dict
    gain_common: dict  # DOBTSMC at the common gain controller.gain
    T: dict  # T -> stats
    T10_gain3000: dict
    eso_b5: dict
    x0_equal_pressures: dict
    x0_low_pressures: dict
    variation_nominal: dict
    observer_discrete: dict
    mc: dict  # DOBTSMC gain -> [stats per random parameter variation], default sign
    mc_idealised: list  # idealised DOBTSMC over the same variations

    @property
    def window(self):
        return self.default["dobtsmc"]["window"]

    @property
    def wtxt(self):
        return f"{self.window[0]:g}-{self.window[1]:g} s"

    def spec(self, controller):
        return self.scenario.specs[controller]

    @property
    def gain(self):
        """DOBTSMC's switching gain in the default."""
        return float(self.spec("dobtsmc").gain)

    @property
    def common_gain(self):
        return float(self.scenario.data["controller"]["gain"])

    def spread(self, key):
        """controller -> (min, max) of ``key`` over the noise seeds (deployable default)."""
        return {c: (min(s[key] for s in v), max(s[key] for s in v)) for c, v in self.seeds.items()}

    @property
    def mc_fail(self):
        """gain -> random variations that diverge or leave +-FAIL_BAND (``"idealised"``: the reference)."""

        def fails(v):
            return sum(1 for s in v if s["diverged"] or s["x1_hw"] > FAIL_BAND)

        return {**{g: fails(v) for g, v in self.mc.items()}, "idealised": fails(self.mc_idealised)}

    def numbers(self):
        """The statistics behind the text, as ``reproduce_eha`` returns them (SI units)."""
        skip = {"scenario", "seeds", "mc", "mc_idealised"}
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip}
        out.update(mc_fail=self.mc_fail, seed_spread_x1=self.spread("x1_hw"), seed_spread_err=self.spread("err_hw"))
        return out


def _run_references(runs):
    """The idealised reference, the paper's literal Remark 3 and the default without its actuator limit."""
    sc = runs.base
    r3 = _remark3_tau_ts_sets(sc)
    return {
        "idealised": {c: runs.run(c, idealised_sets(sc), keep=f"{c}_idealised") for c in ("tsmc", "esosmc", "dobtsmc")},
        "remark3_tau_ts": {c: runs.run(c, r3) for c in ("esosmc", "dobtsmc")},
        "remark3_tau_ts_gain3000": runs.run("dobtsmc", r3 + ["controller.dobtsmc.gain=3000"]),
        "no_limit": {c: runs.run(c, ["plant.u_limit=0"]) for c in ("esosmc", "dobtsmc")},
    }


def _run_readings(runs):
    """The readings the paper leaves open: alpha order, ESOSMC's c."""
    alpha_printed = f"controller.alpha=[{', '.join(repr(a) for a in PRINTED_ALPHA)}]"
    paper_c = f"controller.esosmc.c=[{', '.join(repr(c) for c in PAPER_C)}]"
    return {
        "printed_alpha": {c: runs.run(c, [alpha_printed], keep=f"{c}_printed") for c in ("tsmc", "dobtsmc")},
        "esosmc_paper_c": runs.run("esosmc", [paper_c]),
    }


def _run_noise(runs, default):
    """The noise readings (none, position only, 1000 Pa, as variances) and the noise seeds."""
    return {
        "noise_free": {c: runs.run(c, ["noise.level=[0.0, 0.0, 0.0, 0.0]"]) for c in ("esosmc", "dobtsmc")},
        "position_noise_only": {c: runs.run(c, ["noise.level=[0.0005, 0.0, 0.0, 0.0]"]) for c in ("esosmc", "dobtsmc")},
        "pressure_noise_1000": runs.run("dobtsmc", ["noise.level=[0.0005, 0.0, 1000.0, 1000.0]"]),
        "noise_as_variance": {c: runs.run(c, ["noise.kind=variance"]) for c in ("esosmc", "dobtsmc")},
        "seeds": {
            c: [default[c]] + [runs.run(c, [f"noise.seed={s}"]) for s in SEEDS[1:]] for c in ("esosmc", "dobtsmc")
        },
    }


def _run_settings(runs):
    """The settings the paper does not give: gain, T, ESO, initial state, variation, observer block."""
    common = float(runs.base.data["controller"]["gain"])
    return {
        "gain3000": runs.run("dobtsmc", ["controller.dobtsmc.gain=3000"]),
        "gain_common": runs.run("dobtsmc", [f"controller.dobtsmc.gain={common!r}"]),
        "T": {T: runs.run("dobtsmc", [f"controller.T={T}"]) for T in (0.1, 10.0)},
        "T10_gain3000": runs.run("dobtsmc", ["controller.T=10", "controller.dobtsmc.gain=3000"]),
        "eso_b5": runs.run("esosmc", ["observer.eso.b=5"]),
        "x0_equal_pressures": runs.run("dobtsmc", ["plant.x0=[0.05, 0.0, 3.0e6, 3.0e6]"]),
        "x0_low_pressures": runs.run("dobtsmc", ["plant.x0=[0.05, 0.0, 6.4e5, 1.0e6]"]),
        "variation_nominal": runs.run("dobtsmc", ["plant.variation=nominal"]),
        "observer_discrete": runs.run("dobtsmc", ["sim.observer=discrete"]),
    }


def _run_variations(runs, gains):
    """DOBTSMC over MC_SEEDS random parameter variations at each gain, and the idealised reference."""

    def over(sets):
        return [
            runs.run("dobtsmc", ["plant.variation=random", f"plant.variation_seed={s}"] + sets) for s in range(MC_SEEDS)
        ]

    return {
        "mc": {g: over([f"controller.dobtsmc.gain={g!r}"]) for g in gains},
        "mc_idealised": over(idealised_sets(runs.base)),
    }


def _measure(runs, say):
    """Run every closed loop the claims and choices need (progress: five steps)."""
    sc = runs.base
    gains = sorted({3000.0, float(sc.specs["dobtsmc"].gain), float(sc.data["controller"]["gain"])})
    say("EHA: deployable default and idealised reference (TSMC, ESOSMC, DOBTSMC)")
    default = {c: runs.run(c, keep=c) for c in ("tsmc", "esosmc", "dobtsmc")}
    references = _run_references(runs)
    say("EHA: printed alpha order, ESOSMC with the paper's c")
    readings = _run_readings(runs)
    say("EHA: noise readings and noise seeds")
    noise = _run_noise(runs, default)
    say("EHA: switching gain, T, ESO and initial-state alternatives")
    settings = _run_settings(runs)
    say(f"EHA: {MC_SEEDS} random parameter variations at DOBTSMC gain {', '.join(f'{g:g}' for g in gains)}")
    variations = _run_variations(runs, gains)
    return Measured(scenario=sc, default=default, **references, **readings, **noise, **settings, **variations)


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
        ``{"claims": [{"id", "paper", "obtained", "verdict", "note", "values"}, ...],
        "choices": [str, ...], "figures": [file name, ...], "summary": [str, ...],
        "numbers": {...}}``; each claim's ``obtained`` gives the deployable default's value
        and the idealised reference's, ``values`` both numbers and the idealised verdict;
        the verdict is the deployable default's.  The figures are file names inside
        ``out_dir`` (as :mod:`.reproduce` links them); ``numbers`` holds the measured
        statistics behind the text (SI units).
    """
    say = progress or (lambda msg: None)
    os.makedirs(out_dir, exist_ok=True)
    runs = _Runs(say)
    m = _measure(runs, say)
    say(f"EHA: figures and claims ({runs.count} closed-loop runs)")
    figures = eha_figures(out_dir, runs.kept, m.window, FIGURES)
    claims = [make(m).as_dict() for make in CLAIMS]
    return {
        "claims": claims,
        "choices": _choices_readings(m) + _choices_settings(m),
        "figures": figures,
        "summary": _summary(m),
        "numbers": m.numbers(),
    }


def _deployable_text(m):
    parts = [f"{LABEL[c]} {sign_text(m.spec(c))}, gain {m.spec(c).gain:g}" for c in ("dobtsmc", "esosmc", "tsmc")]
    lim = m.spec("dobtsmc").u_limit
    return "; ".join(parts) + (f"; |u| <= {lim:g} V" if lim else "; no actuator limit")


def _summary(m):
    """What the EHA verdicts are based on (a paragraph of the report)."""
    return [
        "Every EHA claim shows two values. **Deployable** (the built-in `eha` scenario, the verdict's basis): "
        f"sgn(sigma) from measured signals only ({_deployable_text(m)}). **Idealised** reference (the former "
        "default): the exact sgn(sigma) of eq. (49) with the noise-free x3' of the simulated plant, which no sensor "
        f"gives, no actuator limit and the common gain {m.common_gain:g} for every controller "
        f"(`{' '.join('--set ' + s for s in idealised_sets(m.scenario))}`). The verdict uses the deployable "
        "default; the note gives the idealised verdict by the same rule.",
    ]


# ----------------------------------------------------------------------------- the claims
LABEL = {"tsmc": "TSMC", "esosmc": "ESOSMC", "dobtsmc": "DOBTSMC"}


def _claim(cid, m, text, judge, note):
    """One claim: ``text(S)`` and ``judge(S) -> (verdict, ratio or None)`` on the deployable default and the
    idealised reference (S: controller -> stats); the verdict is the deployable default's."""
    v, r = judge(m.default)
    vi, ri = judge(m.idealised)
    ideal = f" Idealised reference: {vi}" + (f" (ratio {ri:.2g})" if ri is not None else "") + "."
    values = {"verdict_uses": "deployable", "idealised_verdict": vi}
    if r is not None:
        values.update(deployable_ratio=r, idealised_ratio=ri)
    return Claim(
        cid,
        paper_statement(cid),
        f"deployable: {text(m.default)} | idealised: {text(m.idealised)}",
        v,
        (_tol_note(r) + ". " if r is not None else "") + note + ideal,
        values,
    )


def _factor(key, controller, paper):
    """judge(S): the factor-TOL_FACTOR rule on S[controller][key] against the paper's value."""
    return lambda S: _verdict(S[controller][key], paper)


def _claim_tsmc_fails(m):
    x0 = float(m.scenario.x0[0])
    pf = m.printed_alpha["tsmc"]
    return _claim(
        "eha.tsmc_fails",
        m,
        lambda S: (
            f"TSMC: |x1| up to {_mm(S['tsmc']['x1_hw'])} in {m.wtxt} (stroke end {_mm(eha_plant.STROKE)}; "
            f"|x| max over the run {_mm(S['tsmc']['x_max'])}), DOBTSMC +-{_mm(S['dobtsmc']['x1_hw'])}"
        ),
        lambda S: (verdict(S["tsmc"]["diverged"] or S["tsmc"]["x1_hw"] >= x0), None),
        f"criterion: not stabilised = |x1| in the window at least x(0) = {_mm(x0)} (it ends farther out than it "
        f"started). TSMC has no estimate of d1 (eq. 14): the position is pushed into the end stops. Printed alpha "
        f"order: TSMC |x1| up to {_mm(pf['x1_hw'])}.",
    )


def _claim_band_esosmc(m):
    # 3.5 mm read as the half-width +-3.5 mm: "10 times" the +-0.3 mm of DOBTSMC
    es, e_paper, spread = m.default["esosmc"], m.esosmc_paper_c, m.spread("x1_hw")
    return _claim(
        "eha.band.esosmc",
        m,
        lambda S: (
            f"ESOSMC x1 in [{_mm(S['esosmc']['x1_band'][0])}, {_mm(S['esosmc']['x1_band'][1])}] over "
            f"{m.wtxt}, +-{_mm(S['esosmc']['x1_hw'])}"
        ),
        _factor("x1_hw", "esosmc", 3.5e-3),
        f"3.5 mm read as +-3.5 mm (as a full width, ratio {es['x1_hw'] * 2 / 3.5e-3:.2g}). Retuned surface c = "
        f"{m.scenario.data['controller']['esosmc']['c']} (choice): the paper's c = {PAPER_C} make ESOSMC's linear "
        f"surface fail (x1 reaches {'divergence' if e_paper['diverged'] else _mm(e_paper['x1_hw'])}: static gain "
        f"c3/c1 = 0.86 m per m/s^2 of ESO error). Noise seeds 0-4: +-{_mm(spread['esosmc'][0])} to "
        f"+-{_mm(spread['esosmc'][1])}. Remark 3 with the paper's tau = Ts (idealised otherwise): "
        f"+-{_mm(m.remark3_tau_ts['esosmc']['x1_hw'])}.",
    )


def _claim_band_dobtsmc(m):
    pd, rd, spread = m.printed_alpha["dobtsmc"], m.remark3_tau_ts["dobtsmc"], m.spread("x1_hw")
    r = m.default["dobtsmc"]["x1_hw"] / 0.3e-3
    ratio_e_d = m.default["esosmc"]["x1_hw"] / m.default["dobtsmc"]["x1_hw"]
    return _claim(
        "eha.band.dobtsmc",
        m,
        lambda S: (
            f"+-{_mm(S['dobtsmc']['x1_hw'])} (x1 in [{_mm(S['dobtsmc']['x1_band'][0])}, "
            f"{_mm(S['dobtsmc']['x1_band'][1])}] over {m.wtxt}); ESOSMC/DOBTSMC = "
            f"{S['esosmc']['x1_hw'] / S['dobtsmc']['x1_hw']:.3g}"
        ),
        _factor("x1_hw", "dobtsmc", 0.3e-3),
        f"Ours is {'tighter' if r < 1 else 'wider'} than the paper's; the ranking (DOBTSMC much more "
        f"precise than ESOSMC, paper: 10 times) holds with a factor {ratio_e_d:.3g}. Noise seeds 0-4: "
        f"+-{_mm(spread['dobtsmc'][0])} to +-{_mm(spread['dobtsmc'][1])}. Printed alpha order: x1 in "
        f"[{_mm(pd['x1_band'][0])}, {_mm(pd['x1_band'][1])}] (does not converge). Remark 3 with the paper's tau = Ts "
        f"(idealised otherwise): +-{_mm(rd['x1_hw'])}, {_verdict(rd['x1_hw'], 0.3e-3)[0]} by the same "
        f"rule (ratio {rd['x1_hw'] / 0.3e-3:.3g}).",
    )


def _claim_vel_dobtsmc(m):
    return _claim(
        "eha.vel.dobtsmc",
        m,
        lambda S: f"+-{S['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s over {m.wtxt}",
        _factor("x2_hw", "dobtsmc", 2.3e-3),
        f"Printed alpha order: +-{m.printed_alpha['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s; Remark 3 with tau = Ts: "
        f"+-{m.remark3_tau_ts['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s.",
    )


def _judge_with_peak(key, paper, peak):
    """The factor rule on ESOSMC's band, and ESOSMC's transient peak of ``peak`` above DOBTSMC's."""

    def judge(S):
        v, r = _verdict(S["esosmc"][key], paper)
        return (v if S["esosmc"][peak] > S["dobtsmc"][peak] else verdict(False)), r

    return judge


def _claim_vel_esosmc(m):
    es, ds = m.default["esosmc"], m.default["dobtsmc"]
    return _claim(
        "eha.vel.esosmc",
        m,
        lambda S: (
            f"+-{S['esosmc']['x2_hw'] * 1e3:.3g} mm/s over {m.wtxt}; transient peak |x2| ESOSMC "
            f"{S['esosmc']['x2_peak'] * 1e3:.3g} mm/s vs DOBTSMC {S['dobtsmc']['x2_peak'] * 1e3:.3g} mm/s"
        ),
        _judge_with_peak("x2_hw", 5e-3, "x2_peak"),
        f"The 'larger peak in the transient' part is {verdict(es['x2_peak'] > ds['x2_peak'])} (peak over the whole "
        f"run from x = 50 mm). Remark 3 with tau = Ts: +-{m.remark3_tau_ts['esosmc']['x2_hw'] * 1e3:.3g} mm/s.",
    )


def _claim_x3_mirrors_d1(m):
    ds = m.default["dobtsmc"]
    return _claim(
        "eha.x3_mirrors_d1",
        m,
        lambda S: (
            f"DOBTSMC over {m.wtxt}: corr(x3, d1) = {S['dobtsmc']['corr_x3_d1']:.4f}, rms(x3 + d1)/rms(d1) "
            f"= {S['dobtsmc']['mirror_resid']:.2e}; ESOSMC: {S['esosmc']['corr_x3_d1']:.4f}, "
            f"{S['esosmc']['mirror_resid']:.2e}"
        ),
        lambda S: (
            verdict(S["dobtsmc"]["corr_x3_d1"] < MIRROR_CORR and S["dobtsmc"]["mirror_resid"] < MIRROR_RESID),
            None,
        ),
        f"criterion: corr < {MIRROR_CORR} and relative residual < {MIRROR_RESID}. x2' = x3 + d1 and x2 -> ~0 force "
        f"x3 = -d1 (eq. 46, as eq. 41 in Sec. 4.1); |d1| reaches {ds['d1_hw']:.3g} m/s^2. Printed alpha order: "
        f"corr {m.printed_alpha['dobtsmc']['corr_x3_d1']:.4f}.",
    )


def _claim_u_esosmc(m):
    es, ds = m.default["esosmc"], m.default["dobtsmc"]
    return _claim(
        "eha.u.esosmc",
        m,
        lambda S: (
            f"+-{S['esosmc']['u_hw']:.3g} V over {m.wtxt}; transient peak |u| ESOSMC "
            f"{S['esosmc']['u_peak']:.3g} V vs DOBTSMC {S['dobtsmc']['u_peak']:.3g} V"
        ),
        _judge_with_peak("u_hw", 0.5, "u_peak"),
        f"The 'larger transient peaking' part is {verdict(es['u_peak'] > ds['u_peak'])}; with the "
        f"actuator limit ESOSMC's peak is the limit itself (without it: {m.no_limit['esosmc']['u_peak']:.3g} V). "
        f"Remark 3 with tau = Ts: +-{m.remark3_tau_ts['esosmc']['u_hw']:.3g} V.",
    )


def _claim_u_dobtsmc(m):
    return _claim(
        "eha.u.dobtsmc",
        m,
        lambda S: f"+-{S['dobtsmc']['u_hw']:.3g} V over {m.wtxt}",
        _factor("u_hw", "dobtsmc", 0.3),
        f"Printed alpha order: +-{m.printed_alpha['dobtsmc']['u_hw']:.3g} V; Remark 3 with tau = Ts: "
        f"+-{m.remark3_tau_ts['dobtsmc']['u_hw']:.3g} V.",
    )


def _claim_est_err_dob(m):
    sc, err_spread = m.scenario, m.spread("err_hw")
    return _claim(
        "eha.est_err.dob",
        m,
        lambda S: (
            f"+-{S['dobtsmc']['err_hw']:.3g} m/s^2 over {m.wtxt} (rms {S['dobtsmc']['err_rms']:.3g}); "
            f"DOB/ESO = {S['dobtsmc']['err_hw'] / S['esosmc']['err_hw']:.2g} (paper 0.5)"
        ),
        _factor("err_hw", "dobtsmc", 0.6),
        f"The error is the pressure noise: x3 = (P1 A1 - P2 A2)/m carries "
        f"{3500 * math.hypot(sc.pn[1], sc.pn[2]) / sc.pn[0]:.2f} m/s^2 of noise per sample and enters eq. (48) "
        f"directly; without noise +-{m.noise_free['dobtsmc']['err_hw']:.2g}, with position noise only "
        f"+-{m.position_noise_only['dobtsmc']['err_hw']:.2g}, with 1000 Pa pressure noise "
        f"+-{m.pressure_noise_1000['err_hw']:.2g} m/s^2 (the paper's "
        f"0.6 fits ~1000 Pa, not 3500 Pa, as a standard deviation). Noise seeds 0-4: +-{err_spread['dobtsmc'][0]:.3g}"
        f" to +-{err_spread['dobtsmc'][1]:.3g}. The paper's 'two-fold smaller than the ESO' is not reproduced "
        f"either: our ESO (our a1, a2, b) is at +-{m.default['esosmc']['err_hw']:.3g}. Printed alpha order: "
        f"+-{m.printed_alpha['dobtsmc']['err_hw']:.3g}.",
    )


def _claim_est_err_eso(m):
    return _claim(
        "eha.est_err.eso",
        m,
        lambda S: f"+-{S['esosmc']['err_hw']:.3g} m/s^2 over {m.wtxt} (rms {S['esosmc']['err_rms']:.3g})",
        _factor("err_hw", "esosmc", 1.2),
        f"ESO gains are our choice (not given). Without noise +-{m.noise_free['esosmc']['err_hw']:.2g} "
        f"(lag of eq. 39 behind the friction term), so the ESO error is mostly lag, the DOB error mostly noise. "
        f"b = 5 instead of 20: +-{m.eso_b5['err_hw']:.3g}.",
    )


def _claim_pressures(m):
    x0_eq, x0_low = m.x0_equal_pressures, m.x0_low_pressures
    return _claim(
        "eha.pressures",
        m,
        lambda S: (
            f"DOBTSMC: P1 in [{S['dobtsmc']['P1'][0] / 1e5:.4g}, {S['dobtsmc']['P1'][1] / 1e5:.4g}] bar, "
            f"P2 in [{S['dobtsmc']['P2'][0] / 1e5:.4g}, {S['dobtsmc']['P2'][1] / 1e5:.4g}] bar, P1 < P2 at "
            f"every sample: {S['dobtsmc']['p1_below_p2']}; ESOSMC: P1 < P2 at every sample: "
            f"{S['esosmc']['p1_below_p2']}"
        ),
        lambda S: (verdict(S["dobtsmc"]["p1_below_p2"] and S["dobtsmc"]["pressures_in_range"]), None),
        "criterion: P1 < P2 at every sample and both in [0, 150 bar]. It depends on our initial pressure level "
        "(x0: P2 = 30 bar, P1 = P2 A2/A1): the loop holds x3 = -d1, |d1| <= ~130 m/s^2, i.e. |P1 A1 - P2 A2| <= "
        "~1.2 kN, so P1 < P2 follows when P2 > ~17 bar; the paper's reason (A1 > A2) alone does not imply it. "
        f"Started from P1 = P2 = 30 bar: P1 < P2 at {100 * x0_eq.get('p1_below_p2_frac', float('nan')):.1f} % of the "
        f"samples; from P1 = 6.4, P2 = 10 bar: {100 * x0_low.get('p1_below_p2_frac', float('nan')):.1f} %.",
    )


CLAIMS = (
    _claim_tsmc_fails,
    _claim_band_esosmc,
    _claim_band_dobtsmc,
    _claim_vel_dobtsmc,
    _claim_vel_esosmc,
    _claim_x3_mirrors_d1,
    _claim_u_esosmc,
    _claim_u_dobtsmc,
    _claim_est_err_dob,
    _claim_est_err_eso,
    _claim_pressures,
)


# ----------------------------------------------------------------------------- the choices
def _choices_readings(m):
    """How we read the paper where it is ambiguous (noise, alpha) and the sign source."""
    ds, di, nv, pd, rm, rl = (
        m.default["dobtsmc"],
        m.idealised["dobtsmc"],
        m.noise_as_variance,
        m.printed_alpha["dobtsmc"],
        m.remark3_tau_ts,
        m.remark3_tau_ts_gain3000,
    )
    es, ei = m.default["esosmc"], m.idealised["esosmc"]
    return [
        "Noise: the paper's 'covariance {0.0005 m, 3500 Pa, 3500 Pa}' is read as standard deviations; velocity is "
        f"measured noise-free. Read as variances (position std 22 mm, pressure std 59 Pa): DOBTSMC x1 in "
        f"[{_mm(nv['dobtsmc']['x1_band'][0])}, {_mm(nv['dobtsmc']['x1_band'][1])}], ESOSMC +-"
        f"{_mm(nv['esosmc']['x1_hw'])}, DOB error +-{nv['dobtsmc']['err_hw']:.2g} m/s^2 - no figure of the "
        "paper looks like that, so the standard-deviation reading is kept.",
        f"alpha: eq. (37) order alpha = [1/7, 1/5, 1/3] (default) instead of the printed [1/3, 1/5, 1/7]. Printed "
        f"order: DOBTSMC x1 stays in [{_mm(pd['x1_band'][0])}, {_mm(pd['x1_band'][1])}] over "
        f"{m.wtxt} (no convergence, against Fig. 8); eq.-37 order: +-{_mm(ds['x1_hw'])}.",
        f"sgn(sigma), deployable default: {_deployable_text(m)} (study eha-sensing, docs/sensing.md). DOBTSMC "
        f"+-{_mm(ds['x1_hw'])}, +-{ds['x2_hw'] * 1e3:.3g} mm/s, +-{ds['u_hw']:.3g} V; ESOSMC +-{_mm(es['x1_hw'])}, "
        f"+-{es['x2_hw'] * 1e3:.3g} mm/s, +-{es['u_hw']:.3g} V. Idealised reference (exact sigma of eq. 49 with "
        f"x3' noise-free from the simulated plant, as eqs. (50)-(51) with (22)-(23) state; no limit; gain "
        f"{m.common_gain:g}): DOBTSMC +-{_mm(di['x1_hw'])}, +-{di['x2_hw'] * 1e3:.3g} mm/s, +-{di['u_hw']:.3g} V; "
        f"ESOSMC +-{_mm(ei['x1_hw'])}. Remark 3 with the paper's tau = Ts at gain {m.common_gain:g}: DOBTSMC "
        f"+-{_mm(rm['dobtsmc']['x1_hw'])}, +-{rm['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s, "
        f"+-{rm['dobtsmc']['u_hw']:.3g} V; ESOSMC +-{_mm(rm['esosmc']['x1_hw'])}; at gain 3000 DOBTSMC "
        + ("diverges" if rl["diverged"] else f"+-{_mm(rl['x1_hw'])}")
        + " (the pressure noise makes the one-sample increment of h mostly noise; a lag of m samples averages it).",
    ]


def _choice_gain(m):
    gain, ds, mc_fail = m.gain, m.default["dobtsmc"], m.mc_fail
    mc_mid = {g: float(np.median([s["x1_hw"] for s in v if not s["diverged"]] or [math.nan])) for g, v in m.mc.items()}
    per_gain = ", ".join(f"{mc_fail[g]}/{MC_SEEDS} at gain {g:g} (median +-{_mm(mc_mid[g])})" for g in m.mc)
    return (
        f"Switching gain rho2 + kT + eta: DOBTSMC {gain:g}, ESOSMC {m.spec('esosmc').gain:g}, TSMC "
        f"{m.spec('tsmc').gain:g} (common controller.gain) with T = {m.scenario.data['controller']['T']:g}. Design "
        f"rule of eq. (7) after the transient: >= ~2.7e3. DOBTSMC with the listed variation: gain 3000 gives "
        f"+-{_mm(m.gain3000['x1_hw'])}, {m.common_gain:g} gives +-{_mm(m.gain_common['x1_hw'])} (default "
        f"+-{_mm(ds['x1_hw'])}). Over {MC_SEEDS} random +-5 % parameter variations the runs that leave "
        f"+-{_mm(FAIL_BAND)}: {per_gain}; idealised reference {mc_fail['idealised']}/{MC_SEEDS}. A stiffness "
        "residual ~ dk x2 in the matched disturbance needs a large gain in the transient, and the deployable sign "
        "(m samples old) is less robust to it than the exact one."
    )


def _choices_settings(m):
    """The settings the paper does not give, each with its measured effect."""
    sc, gain, ds, es = m.scenario, m.gain, m.default["dobtsmc"], m.default["esosmc"]
    spread, nl = m.spread("x1_hw"), m.no_limit
    x0_eq, x0_low, e_paper = m.x0_equal_pressures, m.x0_low_pressures, m.esosmc_paper_c
    return [
        f"Actuator limit |u| <= {m.spec('dobtsmc').u_limit:g} V (a servo-drive command; the paper gives none). "
        f"DOBTSMC peaks at {ds['u_peak']:.3g} V and never reaches it (without it: band +-{_mm(nl['dobtsmc']['x1_hw'])},"
        f" settle {nl['dobtsmc']['settle_s']:.3g} s vs {ds['settle_s']:.3g} s); ESOSMC's transient peak "
        f"{nl['esosmc']['u_peak']:.3g} V is clipped (transient |x2| peak {nl['esosmc']['x2_peak'] * 1e3:.3g} -> "
        f"{es['x2_peak'] * 1e3:.3g} mm/s, band +-{_mm(nl['esosmc']['x1_hw'])} -> +-{_mm(es['x1_hw'])}).",
        _choice_gain(m),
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
        f"From P1 = P2 = 30 bar: band +-{_mm(x0_eq['x1_hw'])}, P1 < P2 at "
        f"{100 * x0_eq.get('p1_below_p2_frac', 0):.1f} % of the samples; from 6.4/10 bar: band "
        f"+-{_mm(x0_low['x1_hw'])}, {100 * x0_low.get('p1_below_p2_frac', 0):.1f} %.",
        f"Simulated time t_end = {sc.t_end:g} s, metrics over the last half ({m.wtxt}).",
        "Parameter variation 'listed' (Table 4 as printed, every variance '+'): the listed variances are nearly "
        "proportional (A1, A2, V10, V20, m, D1 all +~5 %), so A/m, A/V and D/m change by < 0.1 % and the plant "
        f"barely differs from the nominal model: nominal plant +-{m.variation_nominal['x1_hw'] * 1e3:.4g} mm vs listed "
        f"+-{ds['x1_hw'] * 1e3:.4g} mm. Random variations are harder (see the gain choice).",
        f"Observer integrated with the plant in the RK4 stages (continuous block); as a discrete block (forward "
        f"Euler at 1 ms): DOBTSMC +-{_mm(m.observer_discrete['x1_hw'])}, DOB error "
        f"+-{m.observer_discrete['err_hw']:.3g} m/s^2.",
        f"Verdict tolerance: factor {TOL_FACTOR:g} on each quantitative value; noise seeds 0-4 move the deployable "
        f"DOBTSMC band between +-{_mm(spread['dobtsmc'][0])} and +-{_mm(spread['dobtsmc'][1])}, the ESOSMC band "
        f"between +-{_mm(spread['esosmc'][0])} and +-{_mm(spread['esosmc'][1])}.",
    ]
