"""Design checks: the paper's conditions against a scenario and one measured run (``dobtsmc check``).

The paper's proofs need (Sec. 2-3):

* ``p^n + c_n p^(n-1) + ... + c_2 p + c_1`` Hurwitz (below eq. 7, eq. 37);
* ``alpha_k`` in (0, 1) and, for the full-order surface, the exponent rule of eq. (8)
  (``n = 2``) / eq. (37) (any ``n``): ``alpha_n = alpha``, ``alpha_{n+1} = 1``,
  ``alpha_{k-1} = alpha_k alpha_{k+1} / (2 alpha_{k+1} - alpha_k)``;
* Assumption 1 (eq. 2): ``|d_i| <= phi_i``, ``|d_i'| <= rho_i``;
* Assumption 2: the observed mismatched disturbance has a bounded derivative of the
  order the observer needs, with the Lipschitz constant ``L`` of eq. (15) / (35): with
  ``N = n + 1`` observer states per channel (eq. 34) that is ``|d_i^(N-1)| <= L``
  (``n = 2``: ``|d1''| <= L``, eq. 18's last line);
* the switching gain ``rho_n + k_T + eta`` with ``k_T >= T phi_n`` and ``eta > 0``
  (eq. 7 / eq. 23), i.e. ``gain > rho_n + T phi_n``.

The bounds ``phi``, ``rho`` and the derivative bound are *measured* on one simulated run
(the recorded true lumped disturbances, by finite differences); they are not proven
bounds.  Where the paper is silent (how fast to sample) the rules below are choices,
documented in docs/design.md.  The library never prints: :func:`format_table` gives text.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..controllers.params import PARAMS, lookup
from ..controllers.spec import CONTROLLERS, alpha_eq37
from ..errors import ConfigError, SimulationDiverged
from ..expr import on_grid
from ..plants import registry
from ..scenario import load_scenario, resolve

PASS, WARN, FAIL, INFO, SKIP = "pass", "warn", "fail", "info", "skipped"
SAMPLING_PASS = 0.1  # choice: Ts * rate <= 0.1 passes (sample at least 10x faster than the fastest rate)
SAMPLING_FAIL = 1.0  # choice: Ts * rate > 1 fails (RK4 / Euler stability edges are 2.8 / 2); between: warn
ALPHA_TOL = 1e-6  # choice: |alpha_k - eq.(37)_k| tolerated (rounding of printed fractions)
COARSE = 10  # choice: the derivative is also measured at 10x the recorded spacing (smoothness test)
SUGGEST_MARGIN = 1.25  # choice: suggested bounds are 25 % above the measured ones
NOTE = (
    "phi, rho and the derivative bound are measured on this one run (finite differences of the "
    "recorded true disturbances); they are not proven bounds: other initial states, plants or "
    "noise can exceed them."
)


@dataclass
class CheckItem:
    """One check: ``status`` is pass, warn, fail, info or skipped; ``margin`` >= 0 means it holds."""

    name: str
    status: str
    summary: str
    measured: dict = field(default_factory=dict)
    margin: float | None = None
    suggestion: str = ""


@dataclass
class CheckReport:
    """All checks of one scenario and controller (see :func:`check_design`)."""

    scenario: str
    controller: str
    items: list
    note: str = NOTE

    @property
    def ok(self) -> bool:
        """True if no check failed (warnings and skipped checks do not count)."""
        return not any(i.status == FAIL for i in self.items)

    def to_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "ok": self.ok,
            "note": self.note,
            "checks": [_jsonable(asdict(i)) for i in self.items],
        }


def _jsonable(v):
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


# ----------------------------------------------------------------------------- the controller keys
def controller_keys(data: dict, controller: str) -> dict:
    """The controller's effective ``c``, ``alpha``, ``T``, ``gain`` from resolved data.

    Read without building a :class:`~dobtsmc.controllers.spec.ControllerSpec` (which
    refuses a non-Hurwitz ``c``), so the check can report such a ``c`` with its roots.
    Per-controller tables (``controller.<name>.c``) override the shared keys.
    """
    if controller not in CONTROLLERS:
        raise ConfigError("--controller", controller, f"must be one of {', '.join(CONTROLLERS)}")
    rows = {p.field: p for p in PARAMS}
    return {k: lookup(data, controller, rows[k]) for k in ("c", "alpha", "T", "gain")}


def _numbers(key, v, n):
    if (
        not isinstance(v, list)
        or len(v) != n
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
    ):
        raise ConfigError(key, v, f"must be a list of {n} finite numbers")
    return [float(x) for x in v]


# ----------------------------------------------------------------------------- static checks
def hurwitz_item(key: str, c: list) -> CheckItem:
    """Roots of ``p^n + c_n p^(n-1) + ... + c_1`` (below eq. 7, eq. 37), damping ratios, margin."""
    n = len(c)
    roots = np.roots([1.0] + list(reversed(c)))
    margin = float(-roots.real.max())
    zeta = [float(-r.real / abs(r)) if abs(r) > 0 else float("nan") for r in roots]
    shown = [_fmt_root(r) for r in roots]
    meas = {
        "key": key,
        "c": c,
        "roots": shown,
        "damping": [round(z, 4) for z in zeta],
        "fastest_rate": float(np.abs(roots).max()),
        "margin": margin,
    }
    if margin > 0:
        return CheckItem(
            "hurwitz",
            PASS,
            f"{key} = {c}: roots {', '.join(shown)} (all Re < 0; margin {margin:.4g} = -max Re)",
            meas,
            margin,
        )
    omega = abs(c[0]) ** (1.0 / n) if c[0] != 0 else 1.0
    sug = pole_c(omega, n)
    return CheckItem(
        "hurwitz",
        FAIL,
        f"{key} = {c}: roots {', '.join(shown)}; a root has Re >= 0, the surface is not stable (not Hurwitz)",
        meas,
        margin,
        f"{key} = {_fmt_list(sug)}  ((p + {omega:.4g})^{n}: same c_1, all roots at -{omega:.4g})",
    )


def pole_c(omega: float, n: int) -> list:
    """``c_1..c_n`` of ``(p + omega)^n = p^n + c_n p^(n-1) + ... + c_1`` (all roots at -omega)."""
    coeffs = np.poly(-omega * np.ones(n))  # [1, c_n, ..., c_1]
    return [float(x) for x in reversed(coeffs[1:])]


def alpha_item(key: str, alpha: list) -> CheckItem:
    """``alpha_k`` in (0, 1) and the exponent rule of eq. (8) / eq. (37) from ``alpha_n``."""
    n = len(alpha)
    bad = [a for a in alpha if not 0 < a < 1]
    meas = {"key": key, "alpha": alpha}
    if bad:
        return CheckItem(
            "alpha",
            FAIL,
            f"{key} = {alpha}: {bad} outside (0, 1)",
            meas,
            None,
            f"{key} = {_fmt_list(alpha_eq37(0.6, n))}  (eq. 37 with alpha_n = 0.6)",
        )
    want = [float(a) for a in alpha_eq37(alpha[-1], n)]  # eq. (37)
    dev = max(abs(a - w) for a, w in zip(alpha, want))
    meas.update(eq37=want, deviation=dev)
    eq = "eq. (8)" if n == 2 else "eq. (37)"
    if dev <= ALPHA_TOL:
        return CheckItem(
            "alpha",
            PASS,
            f"{key} = {_fmt_list(alpha)} in (0, 1) and as {eq} gives from "
            f"alpha_n = {alpha[-1]:.4g} (deviation {dev:.2g})",
            meas,
            ALPHA_TOL - dev,
        )
    return CheckItem(
        "alpha",
        FAIL,
        f"{key} = {_fmt_list(alpha)}: {eq} from alpha_n = {alpha[-1]:.4g} gives "
        f"{_fmt_list(want)} (deviation {dev:.3g})",
        meas,
        ALPHA_TOL - dev,
        f"{key} = {_fmt_list(want)}",
    )


# ----------------------------------------------------------------------------- measured bounds
def fd_derivative(t: np.ndarray, x: np.ndarray, order: int, jumps=()) -> np.ndarray:
    """``order``-th derivative by forward differences ``Delta^k x / h^k`` on the uniform grid ``t``.

    Each value is that of the stencil ``t_i .. t_{i+k}`` (the derivative near its middle,
    first-order accurate).  Stencils that straddle a time in ``jumps`` (a disturbance
    switch-on: the signal jumps there) are dropped, so a switch-on is not read as a huge
    derivative.  Returns the kept values (possibly empty).
    """
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if order < 1 or t.size <= order:
        return np.empty(0)
    h = (t[-1] - t[0]) / (t.size - 1)
    d = np.diff(x, n=order) / h**order
    keep = np.ones(d.size, bool)
    t0, t1 = t[:-order], t[order:]
    for tj in jumps:
        keep &= ~((t0 < tj) & (t1 >= tj))  # the signal is on from the first sample t >= t_on
    return d[keep]


def _sup(v):
    return float(np.max(np.abs(v))) if np.size(v) else float("nan")


def measured_bounds(result, scenario) -> dict:
    """``{label: {"phi": sup|d|, "rho": sup|d'|}}`` over the run (Assumption 1, eq. 2)."""
    jumps = [float(t) for t in scenario.switch_on if t > 0]
    out = {}
    for lab in scenario.plant.disturbance_labels():
        x = result[lab]
        out[lab] = {"phi": _sup(x), "rho": _sup(fd_derivative(result.t, x, 1, jumps))}
    if "r" in result.names:  # tracking: the part of r^(n) the law's held u_eq leaves in the matched channel
        out[REF_HELD] = reference_bounds(result, scenario)
    return out


REF_HELD = "r_held"  # the bounds entry of a reference's held r^(n)


def expression_on_grid(text: str, t: np.ndarray) -> np.ndarray:
    """A reference (or one of its derivatives) at every ``t`` at once (:func:`dobtsmc.expr.on_grid`)."""
    return on_grid(text, t)


def prefilter_derivative(steps: list, w: float, n: int, dt: float, t: np.ndarray, k: int) -> np.ndarray:
    """``r^(k)`` (``1 <= k <= n + 1``) of a steps reference through the prefilter ``w^N / (s + w)^N``,
    ``N = n + 1`` (docs/tracking.md), in closed form: the unit step response's ``k``-th derivative is
    ``w^k (k-1)!/n! x^(N-k) e^(-x) L_(k-1)^(N-k)(x)``, ``x = w tau`` (Rodrigues' formula of the generalised
    Laguerre polynomials; ``k = N``: ``w^N e^(-x) L_n(x)``, ``w^N`` right after the step), summed over the
    steps, each acting from the first sample at or after its time (as the kernel's prefilter does)."""
    from scipy.special import eval_genlaguerre

    N = n + 1
    t = np.asarray(t, dtype=np.float64)
    out, prev = np.zeros_like(t), 0.0
    for t0, v in steps:
        on = math.ceil(t0 / dt - 1e-9) * dt  # the first sample at or after t0
        x = w * np.maximum(t - on, 0.0)
        shape = w**k * math.factorial(k - 1) / math.factorial(n) * x ** (N - k) * np.exp(-x)
        out += np.where(t >= on - 1e-12 * dt, (v - prev) * shape * eval_genlaguerre(k - 1, N - k, x), 0.0)
        prev = v
    return out


def reference_derivative(result, scenario, k: int) -> np.ndarray:
    """``r^(k)`` of the scenario's reference at the recorded times, exactly (not by finite differences,
    whose rounding grows as ``h^-k``): an expression's symbolic derivative, or the prefilter's closed form."""
    from ..expr import derivatives

    ref = scenario.data.get("reference") or {}
    if ref.get("steps"):
        return prefilter_derivative(ref["steps"], float(ref["bandwidth"]), scenario.plant.n, scenario.dt, result.t, k)
    return expression_on_grid(derivatives("reference.r", ref["r"], k)[k], result.t)


def reference_bounds(result, scenario) -> dict:
    """Tracking (not in the paper): ``u_eq`` carries ``r^(n)`` at the sample, held over it, so the matched
    channel also sees ``r^(n)(t) - r^(n)(t_k)``: at most ``phi = Ts sup|r^(n+1)|`` with derivative
    ``rho = sup|r^(n+1)|``.  Bounded ``|r^(n+1)|`` (and ``|r^(n)|``, what ``u_eq`` carries: ``r_n``) is
    part of the gain condition (eq. 7 / 23).  Exact values (:func:`reference_derivative`) over the run."""
    n = scenario.plant.n
    rn1 = _sup(reference_derivative(result, scenario, n + 1))
    return {"phi": scenario.dt * rn1, "rho": rn1, "r_n": _sup(reference_derivative(result, scenario, n))}


def model_item(sc) -> CheckItem:
    """The nominal model (``plant.nominal``: what the controller, its observers and these checks use)
    against the simulated plant (``plant.params`` and ``plant.variation``), parameter by parameter."""
    params = sc.plant.params
    if not params:
        return CheckItem("model", INFO, "the plant declares no parameters: the controller's model is the plant")
    diff = {
        q.name: {"nominal": float(sc.pn[i]), "plant": float(sc.p[i])}
        for i, q in enumerate(params)
        if float(sc.p[i]) != float(sc.pn[i])
    }
    if not diff:
        return CheckItem("model", INFO, "the simulated plant's parameters equal the nominal model (plant.nominal)")
    parts = []
    for name, v in diff.items():
        rel = f" ({(v['plant'] / v['nominal'] - 1) * 100:+.3g} %)" if v["nominal"] else ""
        parts.append(f"{name} = {v['plant']:.6g} vs {v['nominal']:.6g}{rel}")
    return CheckItem(
        "model",
        INFO,
        f"the simulated plant differs from the nominal model the controller uses in {len(diff)} of "
        f"{len(params)} parameters: {', '.join(parts)}; the mismatch is part of the measured lumped "
        "disturbances below",
        {"differ": diff},
    )


def estimator_item(sc, spec) -> CheckItem:
    """INFO with a sensor set's Kalman estimator (docs/sensing.md): what it measures, which disturbances are its
    states and which it leaves out.  A left-out one ends up in the estimate of the chain state it enters (the
    EHA in position only: x3's estimate is x3 + d, the output's x1''), so a channel DOB fed the estimates sees
    almost none of it and TSMC runs on the output's derivatives: say so, it changes what a comparison means."""
    labels = sc.plant.disturbance_labels()
    states = [f"x{i + 1}" for i in spec.kf_meas]
    kept = [labels[i] for i in spec.kf_chan]
    left = [labels[i] for i in sorted({*spec.channels, spec.n - 1} - set(spec.kf_chan))]
    txt = (
        f"sensors.measured = {list(spec.measured)}: the Kalman estimator measures {', '.join(states)} of the chain "
        f"and models {', '.join(kept) or 'no disturbance'} as {'disturbance states' if len(kept) > 1 else 'a disturbance state'}"
    )
    if left:
        txt += (
            f"; {', '.join(left)} {'is' if len(left) == 1 else 'are'} not, so its effect is in the estimate of the "
            "chain state it "
            "enters: a channel DOB fed the estimates sees almost none of it, and TSMC acts on the output's "
            "derivatives (docs/sensing.md, 'What the estimator's states are in position only')"
        )
    return CheckItem("estimator", INFO, txt, {"measured": states, "disturbance_states": kept, "left_out": left})


def assumption1_item(bounds: dict) -> CheckItem:
    """Assumption 1 (eq. 2): the measured phi_i, rho_i of every channel (information)."""
    parts = [f"{k}: phi = {v['phi']:.4g}, rho = {v['rho']:.4g}" for k, v in bounds.items()]
    return CheckItem(
        "assumption1",
        INFO,
        "measured sup|d_i| = phi_i, sup|d_i'| = rho_i (eq. 2): " + "; ".join(parts),
        {"bounds": bounds},
    )


def assumption2_item(result, scenario, spec) -> CheckItem:
    """Assumption 2: ``|d_i^(N-1)| <= L`` (N = n + 1 observer states, eq. 34) for each observed channel."""
    N = scenario.plant.n + 1
    labels = scenario.plant.disturbance_labels()
    jumps = [float(t) for t in scenario.switch_on if t > 0]
    meas, worst, parts = {"L": spec.dob_L, "order": N - 1}, math.inf, []
    for i in spec.channels:
        lab = labels[i]
        sup = _sup(fd_derivative(result.t, result[lab], N - 1, jumps))
        coarse = _sup(fd_derivative(result.t[::COARSE], result[lab][::COARSE], N - 1, jumps))
        meas[lab], meas[f"{lab}_at_{COARSE}h"] = sup, coarse
        m = spec.dob_L / sup - 1.0 if sup > 0 else math.inf
        worst = min(worst, m)
        parts.append(f"sup|{lab}^({N - 1})| = {sup:.4g}")
        if sup > 2.0 * coarse:  # a smooth signal gives about the same sup at h and 10 h
            parts[-1] += (
                f" (at {COARSE}x the spacing {coarse:.3g}: the value depends on the spacing, the "
                f"sampled {lab} is not {N - 1} times differentiable here, e.g. steps of the held u)"
            )
    txt = f"observer.dob.L = {spec.dob_L:.4g} against {', '.join(parts)} (margin L/measured - 1 = {worst:.3g})"
    if worst >= 0:
        return CheckItem("assumption2", PASS, txt, meas, worst)
    need = max(meas[labels[i]] for i in spec.channels)
    return CheckItem(
        "assumption2",
        FAIL,
        txt + ": L does not bound the derivative",
        meas,
        worst,
        f"observer.dob.L = {_round_up(SUGGEST_MARGIN * need)}  ({SUGGEST_MARGIN} x the measured bound; "
        "a larger L amplifies noise, see docs/design.md)",
    )


def gain_item(bounds: dict, scenario, spec) -> CheckItem:
    """Eq. (7) / (23): ``gain = rho_n + k_T + eta`` with ``k_T >= T phi_n``, ``eta > 0``."""
    lab = scenario.plant.disturbance_labels()[-1]  # the matched disturbance d_n
    held = bounds.get(REF_HELD, {"phi": 0.0, "rho": 0.0})  # a reference's held r^(n) (reference_bounds)
    phi, rho = bounds[lab]["phi"] + held["phi"], bounds[lab]["rho"] + held["rho"]
    n = scenario.plant.n
    if REF_HELD in bounds:  # u_eq carries r^(n) (sup |r^(n)| = r_n); held over a sample it leaves the rest
        lab += f" + the held r^({n}) of the reference (|r^({n})| <= {held['r_n']:.4g} in u_eq)"
    need = rho + spec.T * phi
    margin = spec.gain / need - 1.0 if need > 0 else math.inf
    meas = {"gain": spec.gain, "T": spec.T, "phi": phi, "rho": rho, "required": need, "matched": lab}
    if REF_HELD in bounds:
        meas["reference"] = dict(held)
    txt = (
        f"controller gain = {spec.gain:.4g} against rho + T phi = {rho:.4g} + {spec.T:.4g} x {phi:.4g} = "
        f"{need:.4g} of {lab} (eq. 7 / 23; margin gain/required - 1 = {margin:.3g})"
    )
    if margin > 0:
        return CheckItem("switching_gain", PASS, txt, meas, margin)
    paper = bounds[scenario.plant.disturbance_labels()[-1]]  # d_n alone: the paper's condition
    if REF_HELD in bounds and spec.gain > paper["rho"] + spec.T * paper["phi"]:  # (a choice: warn, not fail)
        return CheckItem(
            "switching_gain",
            WARN,
            txt
            + f": only the reference's held r^({n}) breaks it (d_n alone needs {paper['rho'] + spec.T * paper['phi']:.4g},"
            f" which the gain meets); that residual is at most Ts sup|r^({n + 1})| = {held['phi']:.3g}, reset to 0"
            " at every sample",
            meas,
            margin,
            f"controller.gain = {_round_up(SUGGEST_MARGIN * need)}, or a smoother reference (a lower "
            "reference.bandwidth: sup|r^(n+1)| of a step is |step| x bandwidth^(n+1))",
        )
    return CheckItem(
        "switching_gain",
        FAIL,
        txt + ": eta = gain - rho - k_T would not be > 0",
        meas,
        margin,
        f"controller.gain = {_round_up(SUGGEST_MARGIN * need)}  (eta = {SUGGEST_MARGIN - 1:.2f} x required)",
    )


def sampling_item(scenario, spec, c: list) -> CheckItem:
    """Ts against the fastest rates: the surface's (|roots| of c) and the observer's (a choice)."""
    Ts = scenario.dt
    rates = {"surface |root|max": float(np.abs(np.roots([1.0] + list(reversed(c)))).max())}
    if spec.kind == "dobtsmc":
        N = scenario.plant.n + 1
        rates["observer lambda_1 L^(1/N)"] = float(spec.dob_lambda[0] * spec.dob_L ** (1.0 / N))  # eq. (35), j = 1
        rates["observer max mu_j"] = float(max(spec.dob_mu))
    elif spec.kind == "esosmc":
        rates["ESO sqrt(a2 b)"] = float(math.sqrt(spec.eso_a2 * spec.eso_b))
    name, rate = max(rates.items(), key=lambda kv: kv[1])
    prod = Ts * rate
    meas = {"Ts": Ts, "rates": rates, "fastest": name, "Ts_x_rate": prod}
    txt = (
        f"sim.dt = Ts = {Ts:.4g} s; fastest rate {rate:.4g} 1/s ({name}): Ts x rate = {prod:.3g} "
        f"(pass <= {SAMPLING_PASS}, fail > {SAMPLING_FAIL})"
    )
    margin = SAMPLING_PASS / prod - 1.0 if prod > 0 else math.inf
    sug = f"sim.dt = {SAMPLING_PASS / rate:.3g}  (Ts x rate = {SAMPLING_PASS})"
    if prod <= SAMPLING_PASS:
        return CheckItem("sampling", PASS, txt, meas, margin)
    return CheckItem("sampling", WARN if prod <= SAMPLING_FAIL else FAIL, txt, meas, margin, sug)


def _settle_too_short(entry, until, band, dwell, src, meas, sig="x1") -> CheckItem:
    meas.update(entry=entry, dwell=dwell)
    why = (
        f"NaN: |{sig}| <= {band:g} (metrics.settle_band) for good only from t = {entry:.4g} s, "
        f"{until - entry:.3g} s before the check ends at t = {until:.4g} s ({src}): less than "
        f"metrics.settle_dwell = {dwell:g} s, so it has not settled"
    )
    sug = "a longer check (metrics.settle_until, sim.t_end), a wider band, or a design that settles"
    return CheckItem("settle", WARN, why, meas, None, sug)


def settle_item(result, scenario, metrics: dict) -> CheckItem:
    """The settle time, and why it is NaN when it is (which band, which window, which switch-on, too
    short a time in the band).  Regulation judges ``x1`` (``metrics["settle_time_s"]``); with a reference
    (not in the paper) the tracking error ``e1 = x1 - r`` (``metrics["e1_settle_time_s"]``, the same rule
    :func:`~.metrics.settle_time`: reach, stay, at least ``metrics.settle_dwell``): ``x1`` follows ``r``."""
    from .metrics import settle_dwell, settle_entry, settle_until

    data = scenario.data
    band = float(data["metrics"]["settle_band"])
    until = settle_until(data, float(result.t[-1]))
    sig = "e1" if "e1" in result.names else "x1"  # tracking: the error, not x1
    x = result[sig]
    ts = metrics["settle_time_s" if sig == "x1" else "e1_settle_time_s"]
    meas = {"signal": sig, "settle_time_s": ts, "band": band, "until": until}
    if metrics.get("steps"):  # a steps reference: each step's e1 settle time (metrics.step_metrics)
        meas["steps_settle_time_s"] = [st["settle_time_s"] for st in metrics["steps"]]
    src = (
        "metrics.settle_until"
        if data["metrics"]["settle_until"] != []
        else "the first disturbance switch-on after t = 0"
        if until < float(result.t[-1])
        else "t_end"
    )
    if not math.isnan(ts):
        return CheckItem(
            "settle",
            PASS,
            f"|{sig}| <= {band:g} (metrics.settle_band) from t = {ts:.4g} s on, checked up to t = {until:.4g} s "
            f"({src})" + (" (e1 = x1 - r: the reference's tracking error)" if sig == "e1" else ""),
            meas,
        )
    entry = settle_entry(result.t, x, band, until)
    if entry == entry:  # in the band at the end of the check, but for less than metrics.settle_dwell
        return _settle_too_short(entry, until, band, settle_dwell(data), src, meas, sig)
    m = result.t <= until
    ax = np.abs(x[m])
    inside = ax <= band
    last_in = float(result.t[m][inside][-1]) if inside.any() else None
    meas.update({f"{sig}_at_until": float(ax[-1]), f"min_abs_{sig}": float(ax.min()), "last_inside": last_in})
    why = (
        f"NaN: |{sig}| = {ax[-1]:.3g} > band {band:g} (metrics.settle_band) at t = {until:.4g} s, the end of "
        f"the settle window [0, {until:.4g}] s ({src}); min |{sig}| there {ax.min():.3g}"
        + (f", last inside the band at t = {last_in:.4g} s" if last_in is not None else ", never inside")
    )
    sug = (
        "move the switch-on later, widen metrics.settle_band or set metrics.settle_until; "
        "or make the surface faster (larger c)"
    )
    return CheckItem("settle", WARN, why, meas, None, sug)


# ----------------------------------------------------------------------------- the whole check
def check_design(source, sets=(), controller: str = "dobtsmc") -> CheckReport:
    """Check a scenario's design against the paper's conditions (see the module docstring).

    Parameters
    ----------
    source : str, path or dict
        As for :func:`~dobtsmc.load_scenario`.
    sets : iterable
        ``"KEY=VALUE"`` overrides.
    controller : {"tsmc", "esosmc", "dobtsmc"}

    Returns
    -------
    CheckReport
        ``ok`` is False if any check failed.  A non-Hurwitz ``c`` or alpha out of (0, 1)
        is reported (the simulator refuses it), and the checks that need a run are skipped.

    Raises
    ------
    ConfigError
        For input that is not a design question (unknown keys, wrong lengths, ...).
    """
    data = resolve(source, sets)
    n = registry.plant_model(data["plant"]).n
    keys = controller_keys(data, controller)
    c = _numbers(keys["c"][0], keys["c"][1], n)
    alpha = _numbers(keys["alpha"][0], keys["alpha"][1], n)
    items = [hurwitz_item(keys["c"][0], c)]
    items.append(
        alpha_item(keys["alpha"][0], alpha)
        if controller != "esosmc"
        else CheckItem("alpha", SKIP, "ESOSMC uses a linear surface (alpha = 1, eq. 40)")
    )
    name = data.get("name", "scenario")
    if items[0].status == FAIL or any(not 0 < a < 1 for a in alpha):  # what ControllerSpec refuses
        why = "the simulator refuses this c / alpha, so the run-based checks are skipped"
        items += [
            CheckItem(k, SKIP, why) for k in ("assumption1", "assumption2", "switching_gain", "sampling", "settle")
        ]
        return CheckReport(name, controller, items)
    sc = load_scenario(data)
    items += _run_checks(sc, controller, c)
    return CheckReport(name, controller, items)


def _run_checks(sc, controller: str, c: list) -> list:
    from ..sim.engine import simulate
    from .metrics import compute_metrics

    spec = sc.spec(controller)
    try:
        res = simulate(sc, controller)
    except SimulationDiverged as exc:
        return [model_item(sc), CheckItem("run", FAIL, f"the run diverged: {exc}"), sampling_item(sc, spec, c)]
    bounds = measured_bounds(res, sc)
    items = [model_item(sc)] + ([estimator_item(sc, spec)] if spec.kalman else []) + [assumption1_item(bounds)]
    if controller == "dobtsmc":
        items.append(assumption2_item(res, sc, spec))
    else:
        items.append(CheckItem("assumption2", SKIP, f"{controller} has no finite-time DOB (Assumption 2 is the DOB's)"))
    items.append(gain_item(bounds, sc, spec))
    items.append(sampling_item(sc, spec, c))
    items.append(settle_item(res, sc, compute_metrics(res)))
    return items


# ----------------------------------------------------------------------------- text
def _fmt_root(r):
    r = complex(r)
    if abs(r.imag) < 1e-6 * max(1.0, abs(r)):  # a repeated root splits by ~sqrt(eps)
        return f"{r.real:.4g}"
    return f"{r.real:.4g}{'+' if r.imag >= 0 else '-'}{abs(r.imag):.4g}j"


def _fmt_list(v):
    return "[" + ", ".join(f"{float(x):.6g}" for x in v) + "]"


def _round_up(x):
    """``x`` rounded up to 2 significant digits."""
    if not x > 0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(x)) - 1
    return float(math.ceil(x / 10**e) * 10**e) if e < 0 else int(math.ceil(x / 10**e) * 10**e)


def format_table(report: CheckReport) -> str:
    """A readable table of the report (what ``dobtsmc check`` prints)."""
    lines = [f"design check: {report.scenario}, controller {report.controller}", ""]
    w = max(len(i.name) for i in report.items)
    for i in report.items:
        lines.append(f"  {i.status.upper():8s} {i.name:{w}s}  {i.summary}")
        if i.suggestion and i.status in (FAIL, WARN):
            lines.append(f"  {'':8s} {'':{w}s}  suggest: {i.suggestion}")
    n_fail = sum(i.status == FAIL for i in report.items)
    lines += [
        "",
        f"result: {'all checks pass' if report.ok else f'{n_fail} check(s) fail'} "
        "(warnings do not fail; exit code 0 pass, 1 fail, 2 bad input)",
        "note: " + report.note,
    ]
    return "\n".join(lines) + "\n"
