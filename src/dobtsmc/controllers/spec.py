"""Validated, frozen controller parameters and the eq. (8) / (37) exponent rules."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction  # noqa: F401 (the doctests of alpha_eq37 use it)

import numpy as np

from .. import validate as v
from ..errors import ConfigError
from ..observers.dob import dob_coefficients
from .layout import (
    MODE_DOB,
    MODE_ESO,
    MODE_NONE,
    N_OBS2,
    SIGN_EXACT,
    SIGN_OBSERVER,
    SIGN_REMARK3,
    Layout,
    build_params,
)

CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")
MODES = {"tsmc": MODE_NONE, "esosmc": MODE_ESO, "dobtsmc": MODE_DOB}
SIGN_MODES = {"exact": SIGN_EXACT, "remark3": SIGN_REMARK3, "observer": SIGN_OBSERVER}
FEEDBACKS = ("state", "output")  # structure: output feedback builds the kernel with the output-chain observer
# Levant's recursive differentiator gains lambda_k..lambda_0 (Levant 2003, Int. J. Control 76, sec. 4:
# 1.1, 1.5, 2, 3, 5, 8, ...), the default of the output-chain observer with n + 2 states
_LEVANT = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 18.0, 27.0, 40.0)


def output_observer_defaults(n: int) -> tuple:
    """Default ``lambda`` of the output-chain observer with ``n + 2`` states: Levant's gains, highest first."""
    m = n + 2
    if m > len(_LEVANT):
        raise ConfigError("observer.output.lambda", [], f"has no default for n = {n}: give {m} values")
    return tuple(reversed(_LEVANT[:m]))


def alpha_eq37(alpha, n) -> list:
    """Exponents ``alpha_1..alpha_n`` of eq. (37) (eq. (8) for ``n = 2``).

    ``alpha_{n+1} = 1``, ``alpha_n = alpha``,
    ``alpha_{k-1} = alpha_k alpha_{k+1} / (2 alpha_{k+1} - alpha_k)``.
    Accepts floats or :class:`fractions.Fraction` (then exact).

    >>> [str(a) for a in alpha_eq37(Fraction(3, 5), 2)]
    ['3/7', '3/5']
    >>> [str(a) for a in alpha_eq37(Fraction(1, 3), 3)]
    ['1/7', '1/5', '1/3']
    """
    if not (0 < alpha < 1):
        raise ConfigError("controller.alpha_design", alpha, "must lie in (0, 1)")
    a = [None] * (n + 2)
    a[n + 1] = alpha * 0 + 1  # same numeric type as alpha
    a[n] = alpha
    for k in range(n, 1, -1):
        a[k - 1] = a[k] * a[k + 1] / (2 * a[k + 1] - a[k])  # eq. (37)
    return a[1 : n + 1]


def hurwitz_ok(c) -> bool:
    """True if ``p^n + c_n p^{n-1} + ... + c_2 p + c_1`` has all roots in Re < 0."""
    coeffs = [1.0] + [float(x) for x in reversed(c)]
    roots = np.roots(coeffs)
    return bool(np.all(roots.real < 0))


# The configuration key each field is reported under (a scenario's per-controller override
# ``controller.<kind>.<name>`` is passed in ``ControllerSpec.keys``).
DEFAULT_KEYS = {
    "c": "controller.c",
    "alpha": "controller.alpha",
    "T": "controller.T",
    "gain": "controller.gain",
    "Ts": "sim.dt",
    "sign": "controller.sign",
    "channels": "plant.mismatched_channels",
    "dob_L": "observer.dob.L",
    "dob_lambda": "observer.dob.lambda",
    "dob_mu": "observer.dob.mu",
    "eso_a1": "observer.eso.a1",
    "eso_a2": "observer.eso.a2",
    "eso_b": "observer.eso.b",
    "obs_substeps": "observer.substeps",
    "sign_lag": "controller.sign_lag",
    "compensate": "controller.compensate_matched",
    "u_limit": "plant.u_limit",
    "dob2_L": "observer.dob2.L",
    "dob2_lambda": "observer.dob2.lambda",
    "dob2_mu": "observer.dob2.mu",
    "feedback": "controller.feedback",
    "out_lambda": "observer.output.lambda",
    "out_mu": "observer.output.mu",
    "out_L": "observer.output.L",
}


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


def _check_count(key, x, what):
    x = v.number(key, x, positive=True, integer=True)
    if x > 10_000:
        raise ConfigError(key, x, f"must be an integer in [1, 10000]{what}")
    return x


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


# field -> check(key, value, n) -> the value as stored; in the order they are checked
_CHECKS = {
    "c": _check_c,
    "alpha": _check_alpha,
    "T": _positive,
    "gain": _positive,
    "Ts": _positive,
    "sign": lambda key, x, n: v.choice(key, x, tuple(SIGN_MODES)),
    "channels": lambda key, x, n: v.channels(key, x, n, base=0),
    "dob_L": _positive,
    "dob_lambda": _positive_list(lambda n: n + 1),
    "dob_mu": _positive_list(lambda n: n + 1),
    "eso_a1": _positive,
    "eso_a2": _positive,
    "eso_b": _positive,
    "obs_substeps": lambda key, x, n: _check_count(key, x, ""),
    "sign_lag": lambda key, x, n: _check_count(key, x, " (samples)"),
    "compensate": lambda key, x, n: v.boolean(key, x),
    "u_limit": lambda key, x, n: v.number(key, x, nonneg=True),
    "dob2_L": _positive,
    "dob2_lambda": _positive_list(lambda n: N_OBS2),
    "dob2_mu": _positive_list(lambda n: N_OBS2),
    "feedback": lambda key, x, n: v.choice(key, x, FEEDBACKS),
    "out_lambda": _output_gains(output_observer_defaults),
    "out_mu": _output_gains(lambda n: (1.0,) * (n + 2)),
    "out_L": _positive,
}


@dataclass(frozen=True)
class ControllerSpec:
    """Parameters of one controller for an nth-order plant (frozen, validated).

    Parameters
    ----------
    kind : {"tsmc", "esosmc", "dobtsmc"}
    n : int
        Plant order (>= 2).
    c : tuple of float
        ``c_1..c_n``; ``p^n + c_n p^(n-1) + ... + c_1`` must be Hurwitz.
    alpha : tuple of float
        ``alpha_1..alpha_n`` in (0, 1) (TSMC, DOBTSMC; ESOSMC uses 1, eq. 40).
    T : float
        Switching-filter constant (> 0), eqs. (6), (22).
    gain : float
        ``rho2 + kT + eta`` (> 0), eqs. (7), (23).
    Ts : float
        Controller sampling period (s).
    channels : tuple of int
        0-based indices ``i`` of mismatched channels ``x_i' = x_{i+1} + d_i`` that get an observer.
    sign : {"remark3", "exact"}
        How ``sgn(sigma)`` is obtained.
    dob_L, dob_lambda, dob_mu
        DOB parameters (eqs. 15, 34-35); ``n + 1`` lambdas and mus.
    eso_a1, eso_a2, eso_b
        ESO parameters (eq. 39).
    dob_z0, eso_z0 : tuple or None
        Observer initial state per channel; ``None`` = Remark 4 (``z_1 = x_i(0)``, rest 0).
    ny : int
        Number of measured physical signals (0: ``n``, a canonical plant).
    obs_substeps : int
        Forward-Euler substeps of the discrete observer update per sample (``observer.substeps``).
    sign_lag : int
        Remark 3's ``tau`` in samples (``controller.sign_lag``; the paper: 1).
    compensate : bool
        Subtract eq. (32)'s estimate of ``d_n`` in ``u_eq`` (``controller.compensate_matched``).
    u_limit : float
        Actuator limit ``|u| <= u_limit`` (``plant.u_limit``; 0 = none).
    dob2_L, dob2_lambda, dob2_mu
        Eq. (32)'s observer on the matched channel (``observer.dob2.*``; 3 lambdas and mus).
    feedback : {"state", "output"}
        ``"output"``: only ``x_1`` is measured; the output-chain observer (``observer.output.*``,
        ``n + 2`` lambdas and mus; empty lambda = Levant's gains) supplies the rest.  Structure
        (:attr:`layout`): each feedback has its own compiled kernel.
    keys : tuple of (field, key) pairs
        Configuration keys that errors name instead of :data:`DEFAULT_KEYS` (e.g. a
        scenario's ``controller.esosmc.gain`` override).
    """

    kind: str
    n: int
    c: tuple
    alpha: tuple
    T: float
    gain: float
    Ts: float
    channels: tuple = (0,)
    sign: str = "remark3"
    dob_L: float = 3.0
    dob_lambda: tuple = (6.0, 11.0, 6.0)
    dob_mu: tuple = (18.0, 6.0, 2.0)
    eso_a1: float = 20.0
    eso_a2: float = 14.0
    eso_b: float = 21.0
    dob_z0: tuple | None = None
    eso_z0: tuple | None = None
    ny: int = 0
    obs_substeps: int = 1
    sign_lag: int = 1
    compensate: bool = False
    u_limit: float = 0.0
    dob2_L: float = 5.0
    dob2_lambda: tuple = (6.0, 11.0, 6.0)
    dob2_mu: tuple = (18.0, 6.0, 2.0)
    feedback: str = "state"
    out_L: float = 10.0
    out_lambda: tuple = ()
    out_mu: tuple = ()
    keys: tuple = field(default=(), repr=False, compare=False)
    _params: np.ndarray = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        """Check every field once (under its key in :attr:`keys`, else :data:`DEFAULT_KEYS`)."""
        if self.kind not in CONTROLLERS:
            raise ConfigError("controller", self.kind, f"must be one of {', '.join(CONTROLLERS)}")
        for name, check in _CHECKS.items():
            object.__setattr__(self, name, check(self._key(name), getattr(self, name), self.n))
        self._check_feedback()
        object.__setattr__(self, "_params", self._build())

    def _key(self, name: str) -> str:
        """The configuration key a field came from (:attr:`keys`, else :data:`DEFAULT_KEYS`)."""
        return dict(self.keys).get(name, DEFAULT_KEYS[name])

    def _check_feedback(self) -> None:
        """Output feedback: the sign sources and compensation that need no state."""
        if self.feedback != "output":
            return
        if self.sign == "exact":
            raise ConfigError(
                self._key("sign"),
                "exact",
                "needs the true acceleration, which output feedback does "
                "not have: use 'remark3' or 'observer' with controller.feedback = 'output'",
            )
        if self.compensate:
            raise ConfigError(
                self._key("compensate"),
                True,
                "must be false with controller.feedback = "
                "'output' (the output observer's lumped estimate already carries d_n)",
            )

    @property
    def mode(self) -> int:
        return MODES[self.kind]

    @property
    def layout(self) -> Layout:
        """The kernel's array layout (the structure: n, measured signals, observed channels, feedback)."""
        return Layout(self.n, self.ny or self.n, tuple(self.channels), self.sign_lag, self.output_feedback)

    def _gains(self, prefix: str) -> tuple:
        """``k_j = lambda_j L^(1/(N-j+1))`` and ``mu_j`` of eq. (35) for one observer; finite, or an error naming L."""
        L, lam, mu = (getattr(self, f"{prefix}_{f}") for f in ("L", "lambda", "mu"))
        with np.errstate(over="ignore"):
            k, _, m = dob_coefficients(L, lam, mu)
        if not np.all(np.isfinite(k)):
            raise ConfigError(
                self._key(f"{prefix}_L"),
                L,
                "with these lambdas gives an infinite gain lambda_j L^(1/(N-j+1)) (eq. 35): use a smaller L or lambda",
            )
        return k, m

    def _build(self) -> np.ndarray:
        n, mode = self.n, self.mode
        alpha = np.ones(n) if mode == MODE_ESO else np.array(self.alpha)  # eq. (40): linear surface
        k, mu = self._gains("dob")
        nch, N = len(self.channels), n + 1
        z0 = None
        if mode == MODE_DOB and self.dob_z0 is not None:
            z0 = np.array([_z0(self.dob_z0, ch, N, "observer.dob.z0") for ch in range(nch)])
        elif mode == MODE_ESO and self.eso_z0 is not None:
            z0 = np.zeros((nch, N))
            for ch in range(nch):
                z0[ch, :2] = _z0(self.eso_z0, ch, 2, "observer.eso.z0")
        k2, mu2 = self._gains("dob2")  # eq. (32): the form of eq. (35)
        ko, muo = self._gains("out")  # the output chain: the form of eq. (35)
        return build_params(
            self.layout,
            mode=mode,
            sign=SIGN_MODES[self.sign],
            c=self.c,
            alpha=alpha,
            T=self.T,
            gain=self.gain,
            Ts=self.Ts,
            obs_substeps=self.obs_substeps,
            eso=(self.eso_a1, self.eso_a2, self.eso_b),
            dob_k=k,
            dob_mu=mu,
            z0=z0,
            compensate=self.compensate,
            u_limit=float(self.u_limit),
            dob2_k=k2,
            dob2_mu=mu2,
            out_k=ko,
            out_mu=muo,
        )

    @property
    def uses_matched_observer(self) -> bool:
        """Eq. (32)'s observer runs (sign from it, or matched compensation)."""
        return (self.sign == "observer" and not self.output_feedback) or self.compensate

    def params(self) -> np.ndarray:
        """The kernel's parameter vector ``p`` (a copy; layout in :mod:`dobtsmc.controllers.layout`)."""
        return self._params.copy()

    @property
    def output_feedback(self) -> bool:
        """Only ``x_1`` is measured (``controller.feedback = "output"``)."""
        return self.feedback == "output"

    @property
    def has_channel_estimates(self) -> bool:
        """Estimates of the mismatched channels' ``d_i`` exist (DOB or ESO; not with output feedback's DOBTSMC)."""
        return self.kind == "esosmc" or (self.kind == "dobtsmc" and not self.output_feedback)

    def state_names(self) -> list:
        """Names of the recorded controller states (observer states in use, Remark-3 integral)."""
        return self.layout.state_names(self.mode, self.uses_matched_observer)


def _z0(value, ch, N, key):
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.shape[-1] != N or arr.shape[0] <= ch:
        raise ConfigError(key, list(np.ravel(value)), f"must be a list of {N} numbers (one list per observed channel)")
    return arr[ch]
