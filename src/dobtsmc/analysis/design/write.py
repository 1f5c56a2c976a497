"""What ``dobtsmc design`` writes: ``design.toml`` (the scenario with the design, runnable as is) and
``design.md`` (each number and why, the verification table, what limits the result)."""

from __future__ import annotations

import math

from ...controllers import bandwidth as bw
from ...status import counts
from .propose import NEIGHBOUR, describe

__all__ = ["design_markdown", "design_toml", "REASONS"]

REASONS = {  # why each key has its value (docs/design.md, "The formulas")
    "controller.c": "(p + w)^n: every root of the surface at -w (eqs. 36-37)",
    "controller.alpha": "eq. (37) from the chosen alpha_n",
    "controller.T": "the switching filter's T (eq. 22) of the chosen candidate: w x its factor",
    "controller.gain": f"{bw.GAIN_MARGIN} x the largest true-state rho + T phi (eq. 7 / 23) over the robustness set",
    "observer.dob.L": "1.25 x sup |d_i^(N-1)| of the observed disturbance's expression (Assumption 2)",
    "observer.dob.lambda": "the coefficients of (p + 1)...(p + N) (the paper's 6, 11, 6 for N = 3)",
    "observer.dob.mu": "eq. (35)'s linear part with every pole at -w_o, w_o = min(3 w, 0.1 / Ts)",
    "observer.dob2.L": "eq. (32)'s matched observer: the matched disturbance's scale at w_o",
    "observer.dob2.lambda": "the coefficients of (p + 1)(p + 2)(p + 3)",
    "observer.dob2.mu": "every pole at -w_o",
    "observer.eso.a1": "the ESO (eq. 39) linearised: p^2 + a1 p + a2 b = (p + w_o)^2",
    "observer.eso.a2": "the ESO's rate scale: the observed disturbance's sup |d'| or X w w_o",
    "observer.eso.b": "w_o^2 / a2 (the same linearisation)",
    "observer.kalman.bandwidth": "w x the chosen candidate's factor, w / 2 or w / 4 (the estimator's disturbance model)",
    "controller.dobtsmc.compensate_matched": "the chosen candidate subtracts eq. (32)'s estimate of d_n in DOBTSMC's "
    "u_eq (Remark 3's second DOB; TSMC and ESOSMC keep their own laws)",
    "sim.substeps": "|lambda|max Ts / substeps <= 0.5: one RK4 step accurate on the plant's fastest pole",
}


def design_toml(data: dict, out: str, source: str) -> str:
    """The TOML text of ``design.toml``: the resolved scenario with the design (every key, ``plant.file``
    relative to ``out``: :func:`~dobtsmc.scenario.portable_data`), its description naming ``source``."""
    import tomli_w

    from ...scenario import portable_data

    d = portable_data(data, out, diff=False)
    d["description"] = f"dobtsmc design of {source}"
    return tomli_w.dumps(d)


def _cell(text) -> str:
    """A table cell's text (a ``|`` escaped)."""
    return str(text).replace("|", "\\|")


def _v(x) -> str:
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(f"{float(v):.5g}" for v in x) + "]"
    return f"{x:.5g}" if isinstance(x, float) else str(x)


def design_markdown(source: str, inp: dict, cand, rows: list, tried: list, limits: list, seconds: float) -> str:
    """``design.md``: the wish, each number and why, the verification table, the candidates, the limits."""
    lines = [
        f"# Design of {source}",
        "",
        f"Bandwidth wish: w0 = {inp['omega']:.4g} rad/s ({inp['omega_source']}); sampling limit 0.1 / Ts = "
        f"{bw.sampling_limit(inp['dt']):.4g} rad/s; plant rates at x0: {_v(list(inp['rates']))} 1/s.",
        f"Chosen: {describe(cand)} ({len(tried)} candidates, {seconds:.0f} s).",
        "",
        "## Each number and why",
        "",
        "| key | value | why |",
        "|---|---|---|",
    ]
    lines += [f"| `{k}` | {_v(v)} | {_cell(REASONS.get(k, ''))} |" for k, v in cand.values.items()]
    lines += [
        "",
        "## Verification (the scenario's plant and the random plants over plant.variance)",
        "",
        "| plant | controller | status | window max abs(e1) | true-state rho + T phi | sign agreement |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r.plant} | {r.controller} | {r.status} | {r.window:.4g} | {r.need:.4g} | {r.sign:.3g} |")
    c = counts(r.status for r in rows)
    lines += ["", "Statuses: " + ", ".join(f"{k} {v}" for k, v in c.items() if v), ""]
    lines += ["## Candidates tried (DOBTSMC on the scenario's plant)", ""]
    lines += ["| w | alpha_n | T / w | Kalman bandwidth / w | eq. (32) compensation | window | judged | note |"]
    lines.append("|---|---|---|---|---|---|---|---|")
    for t in tried:
        score = f"{t.score:.4g}" if math.isfinite(t.score) else "not acceptable"
        comp = "yes" if t.compensate else "no"
        judged = "" if math.isnan(t.neighbours) else f"{t.robust:.4g}"
        lines.append(
            f"| {t.omega:.4g} | {t.alpha_n:.3g} | {t.t_factor:g} | {t.kalman_factor:g} | {comp} | {score} | {judged} "
            f"| {_cell(t.why)} |"
        )
    lines += [
        "",
        "judged: the worst DOBTSMC window of a finalist over the robustness set and with its gain, and the Kalman "
        f"estimator's bandwidth, {NEIGHBOUR:.0%} off either way (the smallest is chosen).",
    ]
    lines += ["", "## What limits the result", ""] + [f"- {x}" for x in limits]
    return "\n".join(lines) + "\n"
