"""Section 4.1 reproduced: Figs. 1-5 look-alikes, the claims table and the choices' effects."""

from __future__ import annotations

import os

import numpy as np

from ..analysis.metrics import compute_metrics
from ..runner import run_controllers
from ..scenario import load_scenario
from ..sim.engine import simulate
from .claims import Claim, verdict
from .fig6 import FIGURE as FIG6_FIGURE
from .fig6 import fig6_claim
from ..plotting.paper import numerical_figures

__all__ = ["T_TOL", "REL", "claims_from_runs", "choice_effects", "STATIC_CHOICES", "reproduce_numerical"]

# Tolerances (see tests/report/test_numerical.py): times quoted to 0.1 s -> +-0.1 s; "about X"
# read off a plot with one significant digit -> +-25 %; stated intervals must contain ours.
T_TOL = 0.1
REL = 0.25


def _claim(cid, paper, obtained, ok, note, comparable=True):
    return Claim(cid, paper, obtained, verdict(ok, comparable), note).as_dict()


def _about(cid, band, target, fmt, note, paper=None):
    """An "about X" claim on a band ``[lo, hi]``: reproduced if max(-lo, hi) is within +-REL of X."""
    lo, hi = band
    paper = paper or f"about {target:g}"
    return _claim(cid, paper, f"[{lo:{fmt}}, {hi:{fmt}}]", abs(max(-lo, hi) - target) <= REL * target, note)


def claims_from_runs(res, met) -> list:
    """The Section 4.1 claims (except num.L_tradeoff) from the three default runs."""
    return [
        *_settle_claims(res, met),
        *_preservation_claims(res, met),
        *_band_claims(res, met),
        *_control_claims(res, met),
        *_estimation_claims(res, met),
    ]


def _settle_claims(res, met):
    """Settling times (Fig. 1)."""
    c = []
    se, st, sd = (met[k]["settle_time_s"] for k in ("esosmc", "tsmc", "dobtsmc"))
    c.append(
        _claim(
            "num.settle.esosmc",
            "about 3.4 s",
            f"{se:.3f} s",
            abs(se - 3.4) <= T_TOL,
            f"|x1| <= 0.01 reached and kept until d1 switches on; tolerance +-{T_TOL} s",
        )
    )
    c.append(
        _claim(
            "num.settle.tsmc_dobtsmc",
            "about 1.8 s",
            f"TSMC {st:.3f} s, DOBTSMC {sd:.3f} s",
            abs(st - 1.8) <= T_TOL and abs(sd - 1.8) <= T_TOL,
            f"tolerance +-{T_TOL} s",
        )
    )
    return c


def _preservation_claims(res, met):
    """Nominal performance preserved before d1 (Remark 4); TSMC fails after it."""
    c = []
    before = res["tsmc"].t < 5.0
    same = all(np.array_equal(res["tsmc"][s][before], res["dobtsmc"][s][before]) for s in ("x1", "x2", "u"))
    diff = float(np.abs(res["tsmc"]["x1"][before] - res["dobtsmc"]["x1"][before]).max())
    c.append(
        _claim(
            "num.nominal_preservation",
            "identical before t = 5 s",
            "bit-for-bit identical x1, x2, u for t < 5 s" if same else f"max |dx1| = {diff:.3g}",
            same,
            "Remark 4 initialisation z1(0) = x1(0), z2(0) = z3(0) = 0 keeps the observer error exactly 0",
        )
    )
    pk = met["tsmc"]["x1_peak"]
    c.append(
        _claim(
            "num.tsmc_fails",
            "TSMC fails after t = 5 s",
            f"TSMC max |x1| over the window = {pk:.3g}",
            pk > 0.1 and pk > 10 * met["esosmc"]["x1_peak"],
            "fails = leaves the 0.01 mark by more than 10x the ESOSMC band and does not return (eq. 14)",
        )
    )
    return c


def _band_claims(res, met):
    """The x1 bands after d1 (Fig. 1) and x2 mirroring d1 (Fig. 2)."""
    c = []
    c.append(
        _about(
            "num.band.esosmc",
            met["esosmc"]["x1_band"],
            0.08,
            ".3f",
            f"max |x1| in the window vs 0.08, tolerance +-{int(REL * 100)} %",
        )
    )
    lo, hi = met["dobtsmc"]["x1_band"]
    c.append(
        _claim(
            "num.band.dobtsmc",
            "[-2.5e-8, 1.5e-8]",
            f"[{lo:.2g}, {hi:.2g}]",
            -2.5e-8 <= lo and hi <= 1.5e-8,
            "ours lies inside the paper's interval (it is about 3x tighter)",
        )
    )
    r = res["dobtsmc"]
    m = r.t >= met["dobtsmc"]["window_s"][0]
    mis = float(np.abs(r["x2"][m] + r["d1"][m]).max())
    corr = float(np.corrcoef(r["x2"][m], r["d1"][m])[0, 1])
    c.append(
        _claim(
            "num.x2_mirrors_d1",
            "x2 + d1 -> 0",
            f"max |x2 + d1| = {mis:.2g}, corr(x2, d1) = {corr:.6f}",
            mis < 1e-3 and corr < -0.999,
            "DOBTSMC, metrics window",
        )
    )
    return c


def _control_claims(res, met):
    """The control: u smooth, v chattering, u_n smooth, the same peaking at 5 s (Fig. 3)."""
    c = []
    tv = {}
    for k in ("esosmc", "dobtsmc"):
        rr = res[k]
        mm = rr.t >= met[k]["window_s"][0]
        tv[k] = (float(np.abs(np.diff(rr["v"][mm])).sum()), float(np.abs(np.diff(rr["un"][mm])).sum()))
    w = (res["esosmc"].t >= 5) & (res["esosmc"].t <= 6)
    pe = float(np.abs(res["esosmc"]["u"][w]).max())
    pdb = float(np.abs(res["dobtsmc"]["u"][w]).max())
    ok = all(a > 1000 * b for a, b in tv.values()) and abs(pe - pdb) <= REL * max(pe, pdb)
    c.append(
        _claim(
            "num.control_smooth",
            "u smooth; v chatters, u_n smooth; same peaking at 5 s",
            f"TV(v)/TV(u_n) = {tv['esosmc'][0] / tv['esosmc'][1]:.0f} (ESOSMC), "
            f"{tv['dobtsmc'][0] / tv['dobtsmc'][1]:.0f} (DOBTSMC); peak |u| after 5 s: "
            f"{pe:.3g} vs {pdb:.3g}; u_tv: {met['esosmc']['u_tv_per_s']:.3g}/s vs "
            f"{met['dobtsmc']['u_tv_per_s']:.3g}/s",
            ok,
            "v switches +-3 every sample while u_n varies > 1000x less; peaks within 25 %. DOBTSMC's u "
            "varies more than ESOSMC's (z3 of the DOB carries the observer's switching), still smooth",
        )
    )
    return c


def _estimation_claims(res, met):
    """The estimation errors (Fig. 4) and the sliding band (Fig. 5)."""
    c = []
    c.append(_about("num.est_err.eso", met["esosmc"]["d1_error_band"], 0.1, ".3f", f"tolerance +-{int(REL * 100)} %"))
    c.append(
        _about(
            "num.est_err.dob",
            met["dobtsmc"]["d1_error_band"],
            5e-7,
            ".2g",
            f"tolerance +-{int(REL * 100)} %; needs the observer integrated with the plant (see choices)",
            paper="about +-5e-7",
        )
    )
    lo, hi = met["dobtsmc"]["sigma_band"]
    c.append(
        _claim(
            "num.sigma_band",
            "[-0.005, 0.005]",
            f"[{lo:.2g}, {hi:.2g}]",
            -0.005 <= lo and hi <= 0.005,
            "exact sigma (true x2') recorded while the controller uses Remark 3's sign",
        )
    )
    return c


def choice_effects(progress=None) -> list:
    """Measured effect of each option where the paper is silent (DOBTSMC, Sec. 4.1 setup)."""
    rows = []
    variants = [
        (
            "default: observer integrated with the plant (sim.observer = continuous), Remark-3 sign, 1 RK4 step per sample",
            [],
        ),
        ("observer as a discrete block at Ts, forward Euler (sim.observer = discrete)", ["sim.observer=discrete"]),
        ("exact sigma for the sign instead of Remark 3 (controller.sign = exact)", ["controller.sign=exact"]),
        ("4 RK4 substeps per sample (sim.substeps = 4)", ["sim.substeps=4"]),
    ]
    for label, sets in variants:
        if progress:
            progress(f"choice: {label}")
        r = simulate(load_scenario("numerical", sets), "dobtsmc")
        m = compute_metrics(r)
        e = max(abs(v) for v in m["d1_error_band"])
        x = max(abs(v) for v in m["x1_band"])
        rows.append(f"{label}: DOB error +-{e:.2g}, DOBTSMC x1 band +-{x:.2g}, settle {m['settle_time_s']:.3f} s")
    return rows


STATIC_CHOICES = [
    "ESOSMC's control law is not printed; we use u = g^-1(-f - c2 (x2 + Z2) - c1 x1 - dZ2/dt + u_n) with "
    "dZ2/dt = -a2 tanh(b (Z1 - x1)) from eq. (39), and the same c, T and gain as the others (the paper says so).",
    "Run length 20 s and metrics window = the last half of the run [10, 20] s: the paper gives neither "
    "(its figures span 20 s).",
    "Settle time = first time after which |x1| <= 0.01 holds until d1 switches on at 5 s.",
    "Initial observer states per Remark 4 (z1(0) = x1(0), z2(0) = z3(0) = 0; Z1(0) = x1(0), Z2(0) = 0); "
    "u_n(0) = 0; the first Remark-3 sign is sgn(0) = 0.",
    "The switching filter u_n' + T u_n = v is discretised exactly for v held over a sample.",
    "sgn(0) = 0 everywhere; sgn(NaN) = 0 but the engine stops on any non-finite signal.",
]


def reproduce_numerical(folder, progress=None, *, fig6=True, workers=None) -> dict:
    """Run Section 4.1 and write its figures into ``folder``.

    Returns ``{"claims": [...], "choices": [...], "figures": [...], "metrics": {...}}``.
    """
    say = progress or (lambda s: None)
    sc = load_scenario("numerical")
    with open(os.path.join(folder, "scenario_numerical.toml"), "w") as fh:
        fh.write(sc.to_toml())
    say("numerical: simulating TSMC, ESOSMC, DOBTSMC")
    res = run_controllers(sc)
    met = {k: compute_metrics(r) for k, r in res.items()}
    say("numerical: figures 1-5")
    figs = numerical_figures(res, folder)
    claims = claims_from_runs(res, met)
    choices = list(STATIC_CHOICES) + choice_effects(say)
    if fig6:
        say("numerical: Fig. 6 study (L = 1, 3, 5 over 20 noise seeds)")
        claims.append(fig6_claim(folder, workers=workers, progress=False))
        figs.append(FIG6_FIGURE)
    else:
        claims.append(
            _claim(
                "num.L_tradeoff",
                "larger L: faster, more peaking, more noise-sensitive; L = 3 trade-off",
                "skipped (--quick)",
                False,
                "run without --quick for the fig6 study",
                comparable=False,
            )
        )
    return {"claims": claims, "choices": choices, "figures": figs, "metrics": met}
