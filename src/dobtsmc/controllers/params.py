"""The controller's parameters: one row each, the only definition of what a controller takes.

:data:`PARAMS` holds one :class:`Param` per value a controller is configured with: its
field of :class:`~dobtsmc.controllers.spec.ControllerSpec`, its configuration key, its
default (defined here once), its check, whether a controller's own table
(``controller.<kind>.<name>``) may override it, and, when the kernel reads it as it
stands, its slot in the kernel's parameter vector ``p``.  :data:`DERIVED` holds the
slots computed from other values (the filter's exact discretisation from ``T`` and
``Ts``, the DOB gains of eq. (35) from ``L`` and ``lambda``, ...).  Everything else
loops over these rows:

* the spec's fields, its checks (in row order) and the keys its errors name;
* the scenario's defaults, the override tables and the per-controller lookup
  (:func:`lookup`, used by the scenario and by ``dobtsmc check``);
* the kernel's ``P_*`` offsets (:data:`SLOTS`, in the order of :data:`KERNEL_ORDER`), the
  vector ``p`` (:func:`build_params`), its C comments, and (as rows of the scenario's schema,
  :mod:`dobtsmc.scenario.rows`) the key tables of docs/scenarios.md.

A new controller parameter is one row here, and its use in
:mod:`dobtsmc.controllers.core` (``pc[P_NAME]``); a built-in TOML may set it to its
default to carry a comment (tests/controllers/test_schema.py checks such values against the row).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .. import validate as v
from ..errors import ConfigError
from .tuning import filter_gain, filter_pole

__all__ = [
    "MODE_NONE",
    "MODE_DOB",
    "MODE_ESO",
    "MODE_PID",
    "SIGN_EXACT",
    "SIGN_REMARK3",
    "SIGN_OBSERVER",
    "N_OBS2",
    "REFERENCES",
    "SIGN_SOURCES",
    "ESTIMATORS",
    "KEEPS",
    "FEEDBACKS",
    "REQUIRED",
    "Param",
    "Slot",
    "output_observer_defaults",
    "hurwitz_ok",
    "PARAMS",
    "kalman_q",
    "DERIVED",
    "KERNEL_ORDER",
    "SLOTS",
    "OVERRIDES",
    "build_params",
    "own_key",
    "lookup",
    "toml_value",
    "fill_defaults",
    "check_u_limit",
    "input_range",
]

MODE_NONE, MODE_DOB, MODE_ESO, MODE_PID = 0, 1, 2, 3  # the controller kind as the kernel reads it (P_MODE)
SIGN_EXACT, SIGN_REMARK3, SIGN_OBSERVER = 0, 1, 2  # where sgn(sigma) comes from (P_SIGN)
N_OBS2 = 3  # states of eq. (32)'s observer on the matched channel (z4, z5, z6)
REFERENCES = ("none", "expression", "steps", "table")  # where r comes from (steps: the prefilter's state)
SIGN_SOURCES = {"exact": SIGN_EXACT, "remark3": SIGN_REMARK3, "observer": SIGN_OBSERVER}
ESTIMATORS = ("auto", "kalman", "levant")  # what gives the states sensors.measured leaves out
KEEPS = ("auto", "mismatched", "matched")  # observer.kalman.keep (dobtsmc.sensors)
FEEDBACKS = ("state", "output")  # structure: output feedback builds the kernel with the output-chain observer
# Levant's recursive differentiator gains lambda_k..lambda_0 (Levant 2003, Int. J. Control 76, sec. 4:
# 1.1, 1.5, 2, 3, 5, 8, ...), the default of the output-chain observer with n + 2 states
_LEVANT = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 18.0, 27.0, 40.0)


class _Required:
    """The default of a parameter every scenario must give (no value fits every plant)."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()


def _one(layout) -> int:
    return 1


def _n(layout) -> int:
    return layout.n


@dataclass(frozen=True)
class Param:
    """One configured value of a controller.

    ``check(key, value, n)`` returns the value as stored (or raises ``ConfigError`` naming
    ``key``).  ``slot``: the kernel reads the value at ``pc[P_<slot>]`` (``size(layout)``
    entries, ``kernel(spec)`` the value written there; default the field itself).
    ``scenario``: the scenario reads ``key`` itself (``False``: it passes a converted value,
    e.g. the 0-based channels of ``plant.mismatched_channels``).
    """

    field: str
    key: str
    check: Callable[[str, Any, int], Any]
    default: Any = REQUIRED
    override: bool = False
    doc: str = ""
    annotation: str = "float"
    slot: str | None = None
    size: Callable = _one
    kernel: Callable | None = None
    scenario: bool = True

    @property
    def name(self) -> str:
        """The key's last part: the name under a controller's own table (``controller.<kind>.<name>``)."""
        return self.key.rsplit(".", 1)[1]


@dataclass(frozen=True)
class Slot:
    """One block of the kernel's parameter vector ``p``: ``P_<name>``, ``size(layout)`` entries.

    ``value(spec)`` is written there (``None``: left 0).
    """

    name: str
    size: Callable
    value: Callable
    doc: str


def output_observer_defaults(n: int) -> tuple:
    """Default ``lambda`` of the output-chain observer with ``n + 2`` states: Levant's gains, highest first."""
    m = n + 2
    if m > len(_LEVANT):
        raise ConfigError("observer.output.lambda", [], f"has no default for n = {n}: give {m} values")
    return tuple(reversed(_LEVANT[:m]))


def hurwitz_ok(c) -> bool:
    """True if ``p^n + c_n p^{n-1} + ... + c_2 p + c_1`` has all roots in Re < 0."""
    coeffs = [1.0] + [float(x) for x in reversed(c)]
    roots = np.roots(coeffs)
    return bool(np.all(roots.real < 0))


def _check_c(key, c, n):
    c = v.number_list(key, c, n)
    if not all(x > 0 for x in c):
        raise ConfigError(key, c, f"must be {n} positive numbers with p^{n} + c_{n} p^{n - 1} + ... + c_1 Hurwitz")
    if not hurwitz_ok(c):
        raise ConfigError(key, c, f"p^{n} + c_{n} p^{n - 1} + ... + c_1 must be Hurwitz (all roots in Re < 0)")
    return tuple(c)


def _check_alpha(key, alpha, n):
    alpha = v.number_list(key, alpha, n)
    if not all(0 < a < 1 for a in alpha):
        raise ConfigError(key, alpha, "each alpha_k must lie in (0, 1)")
    return tuple(alpha)


def _count(what):
    def check(key, x, n):
        x = v.number(key, x, positive=True, integer=True)
        if x > 10_000:
            raise ConfigError(key, x, f"must be an integer in [1, 10000]{what}")
        return x

    return check


def _output_gains(default):
    """The output-chain observer's n + 2 lambdas or mus (an empty list: ``default(n)``)."""

    def check(key, x, n):
        m = n + 2
        gains = tuple(v.number_list(key, x, None, positive=True)) or default(n)
        if len(gains) != m:
            raise ConfigError(key, gains, f"must be a list of {m} positive numbers")
        return gains

    return check


def _positive(key, x, n):
    return v.number(key, x, positive=True)


def _positive_list(length):
    return lambda key, x, n: tuple(v.number_list(key, x, length(n), positive=True))


def _observer(prefix: str, key: str, L: float, lam: tuple, mu: tuple, what: str, length) -> tuple:
    """The three rows ``L``, ``lambda``, ``mu`` of one observer of the form of eq. (35)."""
    gains = _positive_list(length) if length else None
    return (
        Param(f"{prefix}_L", f"{key}.L", _positive, L, doc=f"{what}: Lipschitz constant L, > 0"),
        Param(
            f"{prefix}_lambda",
            f"{key}.lambda",
            gains or _output_gains(output_observer_defaults),
            lam,
            doc=f"{what}: gains lambda_j" + ("" if gains else " ([] = Levant's, highest first)"),
            annotation="tuple",
        ),
        Param(
            f"{prefix}_mu",
            f"{key}.mu",
            gains or _output_gains(lambda n: (1.0,) * (n + 2)),
            mu,
            doc=f"{what}: gains mu_j" + ("" if gains else " ([] = 1 each)"),
            annotation="tuple",
        ),
    )


# the configured values, in the order they are checked
# fmt: off
PARAMS = (
    Param("c", "controller.c", _check_c, override=True, annotation="tuple", slot="C", size=_n,
          doc="c_1..c_n of the surface (eqs. 3, 19, 36); p^n + c_n p^(n-1) + ... + c_1 Hurwitz"),
    Param("alpha", "controller.alpha", _check_alpha, override=True, annotation="tuple", slot="ALPHA", size=_n,
          kernel=lambda s: np.ones(s.n) if s.mode == MODE_ESO else np.array(s.alpha),
          doc="alpha_1..alpha_n in (0, 1) (eqs. 8, 37); ESOSMC uses 1 (a linear surface, eq. 40)"),
    Param("T", "controller.T", _positive, override=True, slot="T", doc="switching-filter constant T, > 0 (eqs. 6, 22)"),
    Param("gain", "controller.gain", _positive, override=True, slot="GAIN",
          doc="switching gain rho2 + kT + eta, > 0 (eqs. 7, 23)"),
    Param("Ts", "sim.dt", _positive, slot="TS", scenario=False, doc="sampling period Ts (s)"),
    Param("sign", "controller.sign", lambda key, x, n: v.choice(key, x, tuple(SIGN_SOURCES)), "remark3",
          override=True, annotation="str", slot="SIGN", kernel=lambda s: SIGN_SOURCES["exact" if s.mode == MODE_PID else s.sign],
          doc="sgn(sigma): 'exact', 'remark3' (eqs. 30-31) or 'observer' (eq. 32)"),
    Param("channels", "plant.mismatched_channels", lambda key, x, n: v.channels(key, x, n, base=0), (0,),
          annotation="tuple", scenario=False,
          doc="observed mismatched channels i of x_i' = x_(i+1) + d_i (1-based in the scenario)"),
    *_observer("dob", "observer.dob", 3.0, (6.0, 11.0, 6.0), (18.0, 6.0, 2.0), "channel DOB (eqs. 15, 34-35)",
               lambda n: n + 1),
    Param("eso_a1", "observer.eso.a1", _positive, 20.0, slot="ESO_A1", doc="a1 of the ESO (eq. 39)"),
    Param("eso_a2", "observer.eso.a2", _positive, 14.0, slot="ESO_A2", doc="a2 of the ESO (eq. 39)"),
    Param("eso_b", "observer.eso.b", _positive, 21.0, slot="ESO_B", doc="b of the ESO (eq. 39)"),
    Param("obs_substeps", "observer.substeps", _count(""), 1, annotation="int", slot="OBS_SUB",
          doc="forward-Euler substeps of the discrete observer update per sample"),
    Param("sign_lag", "controller.sign_lag", _count(" (samples)"), 1, override=True, annotation="int", slot="LAG",
          kernel=lambda s: s.layout.lag, doc="Remark 3's tau in samples: sgn(h(t_k) - h(t_k - LAG Ts))"),
    Param("compensate", "controller.compensate_matched", lambda key, x, n: v.boolean(key, x), False, override=True,
          annotation="bool", slot="COMP", kernel=lambda s: float(s.compensate and s.mode != MODE_PID),
          doc="subtract eq. (32)'s estimate of d_n in u_eq"),
    Param("u_limit", "plant.u_limit", lambda key, x, n: check_u_limit(key, x), 0.0, slot="ULIM", size=lambda L: 3,
          kernel=lambda s: np.array(input_range(s.u_limit)), annotation="float | tuple",
          doc="actuator range: a number u_limit (abs(u) <= u_limit; 0: none) or [u_min, u_max]; the kernel clamps "
          "there once, and the law's filter (the PID's integral) does not wind up"),
    Param("u_rate_limit", "plant.u_rate_limit", lambda key, x, n: v.number(key, x, nonneg=True), 0.0, slot="USTEP",
          kernel=lambda s: s.u_rate_limit * s.Ts,
          doc="actuator slew limit abs(u_k - u_(k-1)) <= u_rate_limit Ts (input units per second; 0: none)"),
    *_observer("dob2", "observer.dob2", 5.0, (6.0, 11.0, 6.0), (18.0, 6.0, 2.0), "eq. (32)'s matched observer",
               lambda n: N_OBS2),
    Param("feedback", "controller.feedback", lambda key, x, n: v.choice(key, x, FEEDBACKS), "state", override=True,
          annotation="str", doc="'state', or 'output': only x1 measured, the output-chain observer gives the rest"),
    *_observer("out", "observer.output", 30.0, (), (), "output-chain observer (n + 2 states)", None),
    Param("measured", "sensors.measured", lambda key, x, n: tuple(v.str_list(key, list(x) if isinstance(x, tuple) else x)), (), annotation="tuple",
          doc="the measured signals by name (a physical plant's state names, x1..xn for a canonical plant); "
          "[] = every state"),
    Param("estimator", "observer.estimator", lambda key, x, n: v.choice(key, x, ESTIMATORS), "auto",
          annotation="str", doc="what estimates the states sensors.measured leaves out: 'kalman' (observers/kalman.py)"
          ", 'levant' (the output-chain observer; x1 only) or 'auto' (kalman when a state is left out)"),
    Param("kalman_q", "observer.kalman.q", lambda key, x, n: kalman_q(key, x, n), (), annotation="tuple",
          doc="process noise q_i >= 0 of each channel's disturbance d_1..d_n (its d_i'' is white of density q_i; "
          "[] = from observer.kalman.bandwidth): low lags the disturbance, high passes noise"),
    Param("kalman_bw", "observer.kalman.bandwidth", lambda key, x, n: v.number(key, x, nonneg=True), 0.0,
          doc="the Kalman design's disturbance bandwidth w (rad/s) that sets the default observer.kalman.q; 0 = "
          "auto: 20 rad/s with a noisy sensor, pi / (10 Ts) with noise-free ones"),
    Param("kalman_keep", "observer.kalman.keep", lambda key, x, n: v.choice(key, x, KEEPS), "auto", annotation="str",
          doc="the disturbance the estimator keeps as a state when the sensors cannot tell a mismatched d_i from "
          "d_n: 'mismatched', 'matched' or 'auto' (mismatched with noisy or quantised sensors, matched with "
          "noise-free ones)"),
    Param("kalman_dob", "observer.kalman.replace_dob", lambda key, x, n: v.boolean(key, x), False, annotation="bool",
          slot="KF_DOB", size=lambda L: 1 if L.kalman else 0, kernel=lambda s: float(s.kalman_dob),
          doc="DOBTSMC takes the estimator's d_i, d_i' of a modelled mismatched channel in place of its DOB's "
          "(an option to measure; default: its own DOB, fed the estimates)"),
    # the PID baseline (controllers/pid.py): its gains ("auto": the design rule), filter, rule and feedforward
    Param("kp", "controller.kp", lambda key, x, n: _pid_gain(key, x, n), "auto", annotation="float | str",
          doc="the PID's proportional gain K_p (input units per x1 unit); 'auto': the design rule (docs/pid.md)"),
    Param("ki", "controller.ki", lambda key, x, n: _pid_gain(key, x, n), "auto", annotation="float | str",
          doc="the PID's integral gain K_i (per second); 'auto': the design rule"),
    Param("kd", "controller.kd", lambda key, x, n: _pid_gain(key, x, n), "auto", annotation="float | str",
          doc="the PID's derivative gain K_d (seconds); 'auto': the design rule"),
    Param("pid_filter", "controller.pid_filter", _positive, 10.0,
          doc="the derivative filter N of gains given by hand: T_f = K_d / (N K_p) (the rule sets T_f = Ts / pi)"),
    Param("pid_crossover", "controller.pid_crossover", lambda key, x, n: v.number(key, x, nonneg=True), 0.0,
          doc="the design rule's crossover (rad/s); 0: a tenth of the sampling rate, 2 pi / (10 sim.dt)"),
    Param("pid_margin", "controller.pid_margin", lambda key, x, n: _margin(key, x), 60.0,
          doc="the design rule's phase margin (degrees, in (0, 90))"),
    Param("feedforward", "controller.feedforward", lambda key, x, n: v.boolean(key, x), False, annotation="bool",
          slot="PID_FF", kernel=lambda s: float(s.feedforward),
          doc="the PID adds (r^(n) - f(r..)) / g(r..) of the nominal model (the reference's feedforward)"),
    Param("pid_gains", "controller.pid_gains", lambda key, x, n: tuple(float(g) for g in x), (0.0, 0.0, 0.0, 0.0),
          annotation="tuple", scenario=False, slot="PID", size=lambda L: 4, kernel=lambda s: _pid_slots(s),
          doc="the PID's (K_p, K_i, K_d, T_f) as used (the rule's for 'auto'; the scenario's specs fill it in)"),
    Param("reference", "reference", lambda key, x, n: v.choice(key, x, REFERENCES), "none", annotation="str",
          scenario=False, doc="the reference r for x1 (the scenario's [reference]; e_i = x_i - r^(i-1)): 'none' "
          "(r = 0), 'expression' (reference.r), 'steps' (reference.steps through the prefilter) or 'table' "
          "(reference.table)"),
    Param("ref_bandwidth", "reference.bandwidth", lambda key, x, n: v.number(key, x, nonneg=True), 0.0,
          scenario=False, doc="the command prefilter's bandwidth w (rad/s): w^(n+1) / (s + w)^(n+1)"),
)
# fmt: on


def _pid_gain(key, x, n):
    from .pid import check_gain

    return check_gain(key, x, n)


def _margin(key, x):
    m = v.number(key, x, positive=True)
    if not m < 90:
        raise ConfigError(key, x, "must be a phase margin in (0, 90) degrees")
    return m


def _pid_slots(s) -> np.ndarray:
    """``P_PID``: ``K_p``, ``K_i Ts`` (the integral's step per unit error), and the derivative filter's
    backward-difference coefficients (:func:`dobtsmc.controllers.pid.filter_coefficients`)."""
    from .pid import filter_coefficients

    kp, ki, kd, tf = s.pid_gains
    fa, fb = filter_coefficients(kd, tf, s.Ts)
    return np.array([kp, ki * s.Ts, fa, fb])


def check_u_limit(key: str, x: object) -> "float | tuple":
    """``plant.u_limit``: a number >= 0 (symmetric, 0: none) or a pair ``[u_min, u_max]`` with ``u_min < u_max``."""
    if isinstance(x, (list, tuple)):
        pair = v.number_list(key, list(x), 2)
        if not pair[0] < pair[1]:
            raise ConfigError(
                key, list(x), "must be a number >= 0 (|u| <= it; 0: none) or [u_min, u_max], u_min < u_max"
            )
        return (float(pair[0]), float(pair[1]))
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
        raise ConfigError(key, x, "must be a number >= 0 (|u| <= it; 0: none) or [u_min, u_max], u_min < u_max")
    return float(x)


def input_range(u_limit: "float | tuple") -> tuple:
    """``(on, u_min, u_max)`` of a checked ``plant.u_limit`` as the kernel reads it (``P_ULIM``): ``on`` 1 or 0."""
    if isinstance(u_limit, tuple):
        return (1.0, float(u_limit[0]), float(u_limit[1]))
    lim = float(u_limit)
    return (1.0, -lim, lim) if lim > 0 else (0.0, 0.0, 0.0)


def kalman_q(key: str, x: object, n: int) -> tuple:
    """``observer.kalman.q``: ``[]`` (defaults) or ``n`` numbers ``>= 0``, one per channel ``d_1..d_n``."""
    q = tuple(v.number_list(key, x, None, nonneg=True))
    if q and len(q) != n:
        raise ConfigError(key, list(q), f"must be [] (the defaults) or {n} numbers >= 0, one per d_1..d_{n}")
    return q


def _fa(s) -> float:
    return filter_pole(s.T, s.Ts)


def _z0(s):
    return s.observer_initial_state()


# the slots computed from other values (and MODE, from the controller's kind)
DERIVED = (
    Slot("MODE", _one, lambda s: s.mode, "0 TSMC (no observer), 1 DOBTSMC (DOB), 2 ESOSMC (ESO)"),
    Slot("FA", _one, _fa, "exp(-T Ts): exact hold discretisation of eq. (6)"),
    Slot("FB", _one, lambda s: filter_gain(s.T, s.Ts), "(1 - exp(-T Ts)) / T"),
    Slot("OBS_H", _one, lambda s: s.Ts / s.obs_substeps, "Ts / OBS_SUB"),
    Slot("DOB_K", lambda L: L.N, lambda s: s.observer_gains("dob")[0], "lambda_j L^(1/(N-j+1)) of eq. (35)"),
    Slot("DOB_MU", lambda L: L.N, lambda s: s.observer_gains("dob")[1], "mu_j of eq. (35)"),
    Slot("DOB2_K", lambda L: N_OBS2, lambda s: s.observer_gains("dob2")[0], "lambda_j L2^(1/(4-j)) of eq. (32)"),
    Slot("DOB2_MU", lambda L: N_OBS2, lambda s: s.observer_gains("dob2")[1], "mu_j of eq. (32)"),
    Slot("OUT_K", lambda L: L.n_out, lambda s: s.observer_gains("out")[0], "lambda_j L_o^(1/(n+3-j)), output chain"),
    Slot("OUT_MU", lambda L: L.n_out, lambda s: s.observer_gains("out")[1], "mu_j of the output-chain observer"),
    Slot("Z0_SET", _one, lambda s: None if _z0(s) is None else 1.0, "1: start the observers from Z0, 0: Remark 4"),
    Slot("Z0", lambda L: L.nch * L.N, _z0, "observer initial states (nch x N; Remark 4 without them)"),
    Slot(
        "PRE_AD",
        lambda L: (L.n + 1) ** 2 if L.prefilter else 0,
        lambda s: _prefilter(s, 0),
        "the command prefilter's Ad (row-major): exact ZOH of w^(n+1) / (s + w)^(n+1)",
    ),
    Slot("PRE_BD", lambda L: L.n + 1 if L.prefilter else 0, lambda s: _prefilter(s, 1), "its Bd"),
    Slot(
        "KF_M",
        lambda L: L.n_kf * len(L.kf_meas),
        lambda s: s.kf_gain,
        "the Kalman estimator's measurement-update gain M (N_KF x N_KM, row-major; observers/kalman.py)",
    ),
)


def _prefilter(s, which: int):
    """``Ad`` or ``Bd`` of the command prefilter of a steps reference (``None``: no prefilter)."""
    if s.reference != "steps":
        return None
    from .prefilter import design

    return design(s.n, s.ref_bandwidth, s.Ts)[which]


def _param_slots() -> dict:
    return {p.slot: Slot(p.slot, p.size, p.kernel or _field(p.field), p.doc) for p in PARAMS if p.slot}


def _field(name: str) -> Callable:
    return lambda s: getattr(s, name)


# The kernel's vector p, in this order (the offsets P_* and the exported C follow it); a new slot is
# appended, or put beside its kin: a new order only renames offsets (no number changes).
# fmt: off
KERNEL_ORDER = ("C", "ALPHA", "MODE", "SIGN", "LAG", "COMP", "ULIM", "USTEP", "T", "GAIN", "TS", "FA", "FB", "OBS_SUB",
                "OBS_H", "ESO_A1", "ESO_A2", "ESO_B", "DOB_K", "DOB_MU", "DOB2_K", "DOB2_MU", "OUT_K", "OUT_MU",
                "Z0_SET", "Z0", "PRE_AD", "PRE_BD", "KF_M", "KF_DOB", "PID", "PID_FF")
# fmt: on


def _slots() -> tuple:
    """Every slot, in :data:`KERNEL_ORDER`, then any slot a row names that the order does not list."""
    every = {**_param_slots(), **{s.name: s for s in DERIVED}}
    if len(every) != len(_param_slots()) + len(DERIVED):
        raise ValueError("two rows name the same kernel slot")
    return tuple(every[name] for name in KERNEL_ORDER if name in every) + tuple(
        s for name, s in every.items() if name not in KERNEL_ORDER
    )


SLOTS = _slots()
OVERRIDES = tuple(p.name for p in PARAMS if p.override)  # the keys of controller.<kind> tables


def build_params(spec, offsets: dict, size: int, layout) -> np.ndarray:
    """The kernel's vector ``p`` of ``spec``: each slot's value at its offset ``offsets["P_<name>"]``."""
    p = np.zeros(size)
    for slot in SLOTS:
        value = slot.value(spec)  # evaluated even where the block is empty (its checks still run)
        k = slot.size(layout)
        if value is not None and k:
            o = offsets[f"P_{slot.name}"]
            p[o : o + k] = np.asarray(value, dtype=np.float64).ravel()
    return p


def _get(data: dict, key: str):
    node = data
    for part in key.split("."):
        node = node[part]
    return node


def own_key(kind: str, param: Param) -> str:
    """The key of controller ``kind``'s own value of an overridable row: ``controller.<kind>.<name>``."""
    return f"{param.key.rsplit('.', 1)[0]}.{kind}.{param.name}"


def lookup(data: dict, kind: str, param: Param) -> tuple:
    """``(key, value)`` of one parameter for controller ``kind`` in resolved scenario data:
    ``controller.<kind>.<name>`` if that table sets it (overridable rows only), else ``param.key``."""
    if param.override:
        key = own_key(kind, param)
        *table, name = key.split(".")
        node = data
        for part in table:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and name in node:
            return key, node[name]
    return param.key, _get(data, param.key)


def toml_value(x) -> object:
    """A default as a TOML value (a tuple as a list)."""
    return list(x) if isinstance(x, tuple) else x


def fill_defaults(data: dict) -> dict:
    """``data`` (a scenario as read) with every parameter it does not set at its default, in place."""
    for p in PARAMS:
        if p.scenario and p.default is not REQUIRED:
            node = data
            *head, last = p.key.split(".")
            for part in head:
                node = node.setdefault(part, {})
            node.setdefault(last, toml_value(p.default))
    return data
