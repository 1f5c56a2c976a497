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
from ..plotting import COLORS, LABELS, envelope, legend_outside, pyplot

# Tolerances (see tests/test_numerical.py): times quoted to 0.1 s -> +-0.1 s; "about X"
# read off a plot with one significant digit -> +-25 %; stated intervals must contain ours.
T_TOL = 0.1
REL = 0.25


def _claim(cid, paper, obtained, ok, note, comparable=True):
    return Claim(cid, paper, obtained, verdict(ok, comparable), note).as_dict()


def claims_from_runs(res, met):
    """The Section 4.1 claims (except num.L_tradeoff) from the three default runs."""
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
    lo, hi = met["esosmc"]["x1_band"]
    c.append(
        _claim(
            "num.band.esosmc",
            "about 0.08",
            f"[{lo:.3f}, {hi:.3f}]",
            abs(max(-lo, hi) - 0.08) <= REL * 0.08,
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
    lo, hi = met["esosmc"]["d1_error_band"]
    c.append(
        _claim(
            "num.est_err.eso",
            "about 0.1",
            f"[{lo:.3f}, {hi:.3f}]",
            abs(max(-lo, hi) - 0.1) <= REL * 0.1,
            f"tolerance +-{int(REL * 100)} %",
        )
    )
    lo, hi = met["dobtsmc"]["d1_error_band"]
    c.append(
        _claim(
            "num.est_err.dob",
            "about +-5e-7",
            f"[{lo:.2g}, {hi:.2g}]",
            abs(max(-lo, hi) - 5e-7) <= REL * 5e-7,
            f"tolerance +-{int(REL * 100)} %; needs the observer integrated with the plant (see choices)",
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


def choice_effects(progress=None):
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


def figures(res, folder):
    """Look-alikes of Figs. 1-5 as PNG files in ``folder``; returns their names."""
    plt = pyplot()
    names = []

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(os.path.join(folder, name))
        plt.close(fig)
        names.append(name)

    def line(ax, r, y, k, **kw):
        ts, ys = envelope(r.t, y, 2000)
        ax.plot(ts, ys, lw=0.9, color=COLORS[k], label=kw.pop("label", LABELS[k]), **kw)

    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6), dpi=100)
    for k in ("tsmc", "esosmc", "dobtsmc"):
        line(a, res[k], res[k]["x1"], k)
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
    save(fig, "fig1_x1.png")

    fig, ax = plt.subplots(figsize=(7.5, 3.5), dpi=100)
    r = res["dobtsmc"]
    ax.plot(*envelope(r.t, r["d1"], 2000), "k--", lw=0.9, label="d1")
    for k in ("esosmc", "dobtsmc"):
        line(ax, res[k], res[k]["x2"], k, label=f"x2 {LABELS[k]}")
    ax.set_title("Fig. 2: mismatched disturbance d1 and x2")
    ax.set_ylabel("d1, x2 (-)")
    legend_outside(ax)
    ax.set_xlabel("t (s)")
    save(fig, "fig2_d1_x2.png")

    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6), dpi=100)
    for k in ("esosmc", "dobtsmc"):
        line(a, res[k], res[k]["u"], k)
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
    save(fig, "fig3_control.png")

    fig, (a, b) = plt.subplots(2, 1, figsize=(7.5, 6), dpi=100)
    for ax, k in ((a, "esosmc"), (b, "dobtsmc")):
        rr = res[k]
        line(ax, rr, rr["d1_hat"] - rr["d1"], k)
        ax.set_title(f"Fig. 4: d1 estimation error, {LABELS[k]}")
        ax.set_ylabel("d1_hat - d1 (-)")
        ax.set_xlabel("t (s)")
        legend_outside(ax)
    b.set_ylim(-2e-6, 2e-6)
    b.set_xlabel("t (s)")
    save(fig, "fig4_estimation_error.png")

    fig, ax = plt.subplots(figsize=(7.5, 3.5), dpi=100)
    line(ax, res["dobtsmc"], res["dobtsmc"]["sigma"], "dobtsmc")
    ax.axhline(0.005, color="k", lw=0.5, ls=":")
    ax.axhline(-0.005, color="k", lw=0.5, ls=":")
    ax.set_ylim(-0.02, 0.02)
    ax.set_title("Fig. 5: sliding variable sigma (DOBTSMC)")
    ax.set_ylabel("sigma (-)")
    ax.set_xlabel("t (s)")
    save(fig, "fig5_sigma.png")
    return names


def reproduce_numerical(folder, progress=None, *, fig6=True, workers=None):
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
    figs = figures(res, folder)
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
