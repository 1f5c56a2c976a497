"""Section 4.2 judged: every ``eha.*`` claim and the choices made where the paper is silent, from the
measured runs (:class:`.eha_runs.Measured`).

Verdict rule for the quantitative claims (a band, a velocity, a voltage, an error):
the paper's numbers are read off figures and depend on settings it does not give
(T, switching gain, ESO gains, initial state, noise realisation), so a value counts
as *reproduced* when ours is within a factor :data:`TOL_FACTOR` = 2 of the paper's
(ratio in [1/2, 2]).  The factor is wider than what the noise realisation alone moves a
value from the middle of noise seeds 0-4 (the report measures the spread; the deployable
DOBTSMC band, the most seed-sensitive, spans a factor ~2.1 between its extreme seeds, i.e.
each seed within ~1.5 of their geometric middle) and much narrower than the
differences between the readings we compare (printed vs eq.-37 alpha order, Remark-3 vs
exact sign: factors of 10 and more), so it separates "same result" from "different".
"""

from __future__ import annotations

import math

import numpy as np

from ..plants import eha as eha_plant
from .claims import Claim, paper_statement, verdict

from .eha_runs import FAIL_BAND, MC_SEEDS, PAPER_C, sign_text

__all__ = [
    "TOL_FACTOR",
    "MODES",
    "VERDICT_BASIS",
    "MODE_LABEL",
    "MIRROR_CORR",
    "MIRROR_RESID",
    "LABEL",
    "CLAIMS",
    "choices_readings",
    "choices_settings",
    "deployable_text",
]

TOL_FACTOR = 2.0
# The three runs each claim shows, in the order printed (:mod:`.eha_runs`): the deployable default (built-in
# eha, sim.observer = "discrete": the mode the step API, C and FMU run), the same in the continuous mode (the
# paper's Simulink block, the scenario's default) and the idealised reference.  The verdict is the deployable
# one's (judged as deployed); the other two verdicts, by the same rule, are given beside it.
MODES = ("deployable", "continuous", "idealised")
VERDICT_BASIS = "deployable"
MODE_LABEL = {
    "deployable": "Deployable (discrete observer)",
    "continuous": "Continuous observer (the paper's Simulink block)",
    "idealised": "Idealised reference",
}
MIRROR_CORR = -0.9  # corr(x3, d1) must be below this ...
MIRROR_RESID = 0.1  # ... and rms(x3 + d1) / rms(d1) below this, over the metrics window


def _mm(x):
    return f"{x * 1e3:.3g} mm"


def _ratio(obtained, paper):
    return obtained / paper if paper else math.nan


def _verdict(obtained, paper):
    """The factor-TOL_FACTOR rule (module docstring; written out in report.md): (verdict, ratio ours/paper)."""
    r = _ratio(obtained, paper)
    ok = math.isfinite(r) and 1.0 / TOL_FACTOR <= r <= TOL_FACTOR
    return verdict(ok), r


def _tol_note(r):
    """The factor rule as the notes state it."""
    return (
        f"ratio ours/paper = {r:.2g}; tolerance: ratio in [1/{TOL_FACTOR:g}, {TOL_FACTOR:g}] (the paper's value "
        "is read off a figure and depends on settings it does not give; report.md, Tolerance rules)"
    )


# ----------------------------------------------------------------------------- the study
# ----------------------------------------------------------------------------- the claims
LABEL = {"tsmc": "TSMC", "esosmc": "ESOSMC", "dobtsmc": "DOBTSMC"}


def _claim(cid, m, text, judge, note):
    """One claim: ``text(S)`` and ``judge(S) -> (verdict, ratio or None)`` on each of :data:`MODES` (S: controller
    -> stats); the verdict is that of :data:`VERDICT_BASIS`, the others' verdicts are in the note and ``values``."""
    judged = {mode: judge(getattr(m, mode)) for mode in MODES}
    v, r = judged[VERDICT_BASIS]
    others = []
    values = {"verdict_uses": VERDICT_BASIS}
    for mode in MODES:
        vm, rm = judged[mode]
        values[f"{mode}_value"] = text(getattr(m, mode))
        if mode != VERDICT_BASIS:
            values[f"{mode}_verdict"] = vm
            others.append(f"{MODE_LABEL[mode]}: {vm}" + (f" (ratio {rm:.2g})" if rm is not None else ""))
        if rm is not None:
            values[f"{mode}_ratio"] = rm
    return Claim(
        cid,
        paper_statement(cid),
        " | ".join(f"{mode}: {values[f'{mode}_value']}" for mode in MODES),
        v,
        (_tol_note(r) + ". " if r is not None else "") + note + " " + "; ".join(others) + ".",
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
    es, e_paper, spread = m.deployable["esosmc"], m.esosmc_paper_c, m.spread("x1_hw")
    return _claim(
        "eha.band.esosmc",
        m,
        lambda S: (
            f"ESOSMC x1 in [{_mm(S['esosmc']['x1_band'][0])}, {_mm(S['esosmc']['x1_band'][1])}] over "
            f"{m.wtxt}, +-{_mm(S['esosmc']['x1_hw'])}"
        ),
        _factor("x1_hw", "esosmc", 3.5e-3),
        f"3.5 mm read as +-3.5 mm (as a full width, ratio {es['x1_hw'] * 2 / 3.5e-3:.2g}). Retuned surface c = "
        f"{m.scenario.sections.controller.value('controller.c', 'esosmc')} (choice): the paper's c = {PAPER_C} make ESOSMC's linear "
        f"surface fail (x1 reaches {'divergence' if e_paper['diverged'] else _mm(e_paper['x1_hw'])}: static gain "
        f"c3/c1 = 0.86 m per m/s^2 of ESO error). Noise seeds 0-4: +-{_mm(spread['esosmc'][0])} to "
        f"+-{_mm(spread['esosmc'][1])}. Remark 3 with the paper's tau = Ts (idealised otherwise): "
        f"+-{_mm(m.remark3_tau_ts['esosmc']['x1_hw'])}.",
    )


def _claim_band_dobtsmc(m):
    pd, rd, spread = m.printed_alpha["dobtsmc"], m.remark3_tau_ts["dobtsmc"], m.spread("x1_hw")
    r = m.deployable["dobtsmc"]["x1_hw"] / 0.3e-3
    ratio_e_d = m.deployable["esosmc"]["x1_hw"] / m.deployable["dobtsmc"]["x1_hw"]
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
    es, ds = m.deployable["esosmc"], m.deployable["dobtsmc"]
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
    ds = m.deployable["dobtsmc"]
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
    es, ds = m.deployable["esosmc"], m.deployable["dobtsmc"]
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
    sc, err_spread, nd = m.scenario, m.spread("err_hw"), m.noise_deployable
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
        f"directly. In the paper's setting (continuous observer, the Simulink block) without noise "
        f"+-{m.noise_free['dobtsmc']['err_hw']:.2g}, with position noise only "
        f"+-{m.position_noise_only['dobtsmc']['err_hw']:.2g}, with 1000 Pa pressure noise "
        f"+-{m.pressure_noise_1000['err_hw']:.2g} m/s^2 (the paper's 0.6 fits ~1000 Pa, not 3500 Pa, as a standard "
        f"deviation). Deployed (discrete observer): without noise +-{nd['noise_free']['dobtsmc']['err_hw']:.2g} (the "
        f"forward-Euler update at Ts itself), 1000 Pa +-{nd['pressure_noise_1000']['err_hw']:.2g} m/s^2. Noise seeds 0-4 (deployable): +-{err_spread['dobtsmc'][0]:.3g}"
        f" to +-{err_spread['dobtsmc'][1]:.3g}. The paper's 'two-fold smaller than the ESO' is not reproduced "
        f"either: our ESO (our a1, a2, b) is at +-{m.deployable['esosmc']['err_hw']:.3g}. Printed alpha order: "
        f"+-{m.printed_alpha['dobtsmc']['err_hw']:.3g}.",
    )


def _claim_est_err_eso(m):
    return _claim(
        "eha.est_err.eso",
        m,
        lambda S: f"+-{S['esosmc']['err_hw']:.3g} m/s^2 over {m.wtxt} (rms {S['esosmc']['err_rms']:.3g})",
        _factor("err_hw", "esosmc", 1.2),
        f"ESO gains are our choice (not given). Without noise +-{m.noise_free['esosmc']['err_hw']:.2g} (continuous "
        f"observer; discrete +-{m.noise_deployable['noise_free']['esosmc']['err_hw']:.2g}: the lag of eq. 39 behind "
        f"the friction term), so the ESO error is mostly lag, the DOB error mostly noise. "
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
def choices_readings(m) -> list:
    """How we read the paper where it is ambiguous (noise, alpha) and the sign source."""
    ds, di, nv, pd, rm, rl = (
        m.deployable["dobtsmc"],
        m.idealised["dobtsmc"],
        m.noise_as_variance,
        m.printed_alpha["dobtsmc"],
        m.remark3_tau_ts,
        m.remark3_tau_ts_gain3000,
    )
    es, ei = m.deployable["esosmc"], m.idealised["esosmc"]
    dc, ec = m.continuous["dobtsmc"], m.continuous["esosmc"]
    return [
        "Noise: the paper's 'covariance {0.0005 m, 3500 Pa, 3500 Pa}' is read as standard deviations; velocity is "
        f"measured noise-free. Read as variances (position std 22 mm, pressure std 59 Pa; continuous observer, the "
        f"paper's setting, as the paper's figures are compared): DOBTSMC x1 in "
        f"[{_mm(nv['dobtsmc']['x1_band'][0])}, {_mm(nv['dobtsmc']['x1_band'][1])}], ESOSMC +-"
        f"{_mm(nv['esosmc']['x1_hw'])}, DOB error +-{nv['dobtsmc']['err_hw']:.2g} m/s^2 - no figure of the "
        "paper looks like that, so the standard-deviation reading is kept.",
        f"alpha: eq. (37) order alpha = [1/7, 1/5, 1/3] (default) instead of the printed [1/3, 1/5, 1/7]. Printed "
        f"order: DOBTSMC x1 stays in [{_mm(pd['x1_band'][0])}, {_mm(pd['x1_band'][1])}] over "
        f"{m.wtxt} (no convergence, against Fig. 8); eq.-37 order: +-{_mm(ds['x1_hw'])}.",
        f"sgn(sigma), deployable default: {deployable_text(m)} (study eha-sensing, docs/sensing.md). DOBTSMC "
        f"+-{_mm(ds['x1_hw'])}, +-{ds['x2_hw'] * 1e3:.3g} mm/s, +-{ds['u_hw']:.3g} V; ESOSMC +-{_mm(es['x1_hw'])}, "
        f"+-{es['x2_hw'] * 1e3:.3g} mm/s, +-{es['u_hw']:.3g} V (continuous observer: DOBTSMC +-{_mm(dc['x1_hw'])}, "
        f"+-{dc['x2_hw'] * 1e3:.3g} mm/s, +-{dc['u_hw']:.3g} V; ESOSMC +-{_mm(ec['x1_hw'])}, "
        f"+-{ec['x2_hw'] * 1e3:.3g} mm/s, +-{ec['u_hw']:.3g} V). Idealised reference (exact sigma of eq. 49 with "
        f"x3' noise-free from the simulated plant, as eqs. (50)-(51) with (22)-(23) state; no limit; gain "
        f"{m.common_gain:g}): DOBTSMC +-{_mm(di['x1_hw'])}, +-{di['x2_hw'] * 1e3:.3g} mm/s, +-{di['u_hw']:.3g} V; "
        f"ESOSMC +-{_mm(ei['x1_hw'])}. Remark 3 with the paper's tau = Ts at gain {m.common_gain:g}: DOBTSMC "
        f"+-{_mm(rm['dobtsmc']['x1_hw'])}, +-{rm['dobtsmc']['x2_hw'] * 1e3:.3g} mm/s, "
        f"+-{rm['dobtsmc']['u_hw']:.3g} V; ESOSMC +-{_mm(rm['esosmc']['x1_hw'])}; at gain 3000 DOBTSMC "
        + ("diverges" if rl["diverged"] else f"+-{_mm(rl['x1_hw'])}")
        + " (the pressure noise makes the one-sample increment of h mostly noise; a lag of m samples averages it).",
    ]


def _choice_gain(m):
    gain, ds, mc_fail = m.gain, m.deployable["dobtsmc"], m.mc_fail
    mc_mid = {g: float(np.median([s["x1_hw"] for s in v if not s["diverged"]] or [math.nan])) for g, v in m.mc.items()}
    per_gain = ", ".join(f"{mc_fail[g]}/{MC_SEEDS} at gain {g:g} (median +-{_mm(mc_mid[g])})" for g in m.mc)
    return (
        f"Switching gain rho2 + kT + eta: DOBTSMC {gain:g}, ESOSMC {m.spec('esosmc').gain:g}, TSMC "
        f"{m.spec('tsmc').gain:g} (common controller.gain) with T = {m.scenario.sections.controller.value('controller.T'):g}. Design "
        f"rule of eq. (7) after the transient: >= ~2.7e3. DOBTSMC with the listed variation: gain 3000 gives "
        f"+-{_mm(m.gain3000['x1_hw'])}, {m.common_gain:g} gives +-{_mm(m.gain_common['x1_hw'])} (default "
        f"+-{_mm(ds['x1_hw'])}). Over {MC_SEEDS} random +-5 % parameter variations the runs that leave "
        f"+-{_mm(FAIL_BAND)}: {per_gain}; idealised reference {mc_fail['idealised']}/{MC_SEEDS}. A stiffness "
        "residual ~ dk x2 in the matched disturbance needs a large gain in the transient, and the deployable sign "
        "(m samples old) is less robust to it than the exact one."
    )


def choices_settings(m) -> list:
    """The settings the paper does not give, each with its measured effect."""
    sc, gain, ds, es = m.scenario, m.gain, m.deployable["dobtsmc"], m.deployable["esosmc"]
    ctl = sc.sections.controller
    spread, nl = m.spread("x1_hw"), m.no_limit
    x0_eq, x0_low, e_paper = m.x0_equal_pressures, m.x0_low_pressures, m.esosmc_paper_c
    return [
        f"Actuator limit |u| <= {m.spec('dobtsmc').u_limit:g} V (a servo-drive command; the paper gives none). "
        f"DOBTSMC peaks at {ds['u_peak']:.3g} V and never reaches it (without it: band +-{_mm(nl['dobtsmc']['x1_hw'])},"
        f" settle {nl['dobtsmc']['settle_s']:.3g} s vs {ds['settle_s']:.3g} s); ESOSMC's transient peak "
        f"{nl['esosmc']['u_peak']:.3g} V is clipped (transient |x2| peak {nl['esosmc']['x2_peak'] * 1e3:.3g} -> "
        f"{es['x2_peak'] * 1e3:.3g} mm/s, band +-{_mm(nl['esosmc']['x1_hw'])} -> +-{_mm(es['x1_hw'])}).",
        _choice_gain(m),
        f"T = {ctl.value('controller.T'):g} (not given): T = 0.1 gives +-{_mm(m.T[0.1]['x1_hw'])}, T = 10 gives "
        f"+-{_mm(m.T[10.0]['x1_hw'])} at gain {gain:g} and "
        + ("diverges" if m.T10_gain3000["diverged"] else f"+-{_mm(m.T10_gain3000['x1_hw'])}")
        + " at gain 3000 (kT >= T phi2 violated).",
        f"ESO (eq. 39, not given): a1 = {ctl.value('observer.eso.a1'):g}, a2 = {ctl.value('observer.eso.a2'):g}"
        f", b = {ctl.value('observer.eso.b'):g} (linearised bandwidth 200 rad/s, a2 above |d1'|). Error "
        f"+-{es['err_hw']:.3g} m/s^2; b = 5: +-{m.eso_b5['err_hw']:.3g} m/s^2 and ESOSMC +-{_mm(m.eso_b5['x1_hw'])}.",
        f"ESOSMC surface retuned to c = {ctl.value('controller.c', 'esosmc')} ((p + 20)^3, a decade below the ESO): "
        f"+-{_mm(es['x1_hw'])}. The paper's c = {PAPER_C}: "
        + ("diverged" if e_paper["diverged"] else f"+-{_mm(e_paper['x1_hw'])}, |x| max {_mm(e_paper['x_max'])}")
        + ".",
        f"Initial state x0 = [50 mm, 0, {sc.x0[2] / 1e5:.4g} bar, {sc.x0[3] / 1e5:.4g} bar] (x3(0) = 0). "
        f"DOBTSMC enters and stays in +-{_mm(sc.sections.metrics.settle_band)} at t = {ds['settle_s']:.3g} s. "
        f"From P1 = P2 = 30 bar: band +-{_mm(x0_eq['x1_hw'])}, P1 < P2 at "
        f"{100 * x0_eq.get('p1_below_p2_frac', 0):.1f} % of the samples; from 6.4/10 bar: band "
        f"+-{_mm(x0_low['x1_hw'])}, {100 * x0_low.get('p1_below_p2_frac', 0):.1f} %.",
        f"Simulated time t_end = {sc.t_end:g} s, metrics over the last half ({m.wtxt}).",
        "Parameter variation 'listed' (Table 4 as printed, every variance '+'): the listed variances are nearly "
        "proportional (A1, A2, V10, V20, m, D1 all +~5 %), so A/m, A/V and D/m change by < 0.1 % and the plant "
        f"barely differs from the nominal model: nominal plant +-{m.variation_nominal['x1_hw'] * 1e3:.4g} mm vs listed "
        f"+-{ds['x1_hw'] * 1e3:.4g} mm. Random variations are harder (see the gain choice).",
        _choice_observer(m),
        f"Verdict tolerance: factor {TOL_FACTOR:g} on each quantitative value; noise seeds 0-4 move the deployable "
        f"DOBTSMC band between +-{_mm(spread['dobtsmc'][0])} and +-{_mm(spread['dobtsmc'][1])}, the ESOSMC band "
        f"between +-{_mm(spread['esosmc'][0])} and +-{_mm(spread['esosmc'][1])}.",
    ]


def _choice_observer(m):
    """The observer's mode: the deployable values are the discrete block's, the continuous ones beside them."""
    dd, dc = m.deployable["dobtsmc"], m.continuous["dobtsmc"]
    ed, ec = m.deployable["esosmc"], m.continuous["esosmc"]
    return (
        "Observer mode (the paper's Simulink model integrates it with the plant; a deployed controller cannot): "
        'the deployable values and every EHA verdict use `sim.observer = "discrete"` (each observer updated at '
        "the samples by forward Euler at 1 ms from the held measurement, as the step API, the exported C and the "
        'FMU run it); the built-in scenario keeps `"continuous"` (integrated with the plant in the RK4 stages, '
        f"the paper's Simulink block) for the paper's reproduction, and each claim shows that value beside. "
        f"Discrete / continuous at seed 0: DOBTSMC +-{_mm(dd['x1_hw'])} / +-{_mm(dc['x1_hw'])}, "
        f"+-{dd['x2_hw'] * 1e3:.3g} / +-{dc['x2_hw'] * 1e3:.3g} mm/s, DOB error +-{dd['err_hw']:.3g} / "
        f"+-{dc['err_hw']:.3g} m/s^2; ESOSMC +-{_mm(ed['x1_hw'])} / +-{_mm(ec['x1_hw'])}, ESO error "
        f"+-{ed['err_hw']:.3g} / +-{ec['err_hw']:.3g} m/s^2."
    )


def deployable_text(m) -> str:
    """The deployable default's sign sources, gains and actuator limit, in one line."""
    parts = [f"{LABEL[c]} {sign_text(m.spec(c))}, gain {m.spec(c).gain:g}" for c in ("dobtsmc", "esosmc", "tsmc")]
    lim = m.spec("dobtsmc").u_limit
    return "; ".join(parts) + (f"; |u| <= {lim:g} V" if lim else "; no actuator limit")
