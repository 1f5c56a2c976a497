"""Validated, frozen controller parameters and the eq. (8) / (37) exponent rules."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction  # noqa: F401 (the doctests of alpha_eq37 use it)

import numpy as np

from ..errors import ConfigError
from ..observers.dob import dob_coefficients
from . import registry
from .layout import Layout
from .signals import all_state_signals, state_signals
from .params import (  # noqa: F401 (output_observer_defaults, hurwitz_ok, FEEDBACKS: part of this module's API)
    FEEDBACKS,
    MODE_DOB,
    MODE_ESO,
    PARAMS,
    REQUIRED,
    build_params,
    hurwitz_ok,
    input_range,
    output_observer_defaults,
)

__all__ = ["CONTROLLERS", "alpha_eq37", "DEFAULT_KEYS", "ControllerSpec"]

CONTROLLERS = registry.NAMES  # the controllers that exist (controllers/registry.py: one row each)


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


# The configuration key each field is reported under (a scenario's per-controller override
# ``controller.<kind>.<name>`` is passed in ``ControllerSpec.keys``).
DEFAULT_KEYS = {p.field: p.key for p in PARAMS}


def _with_params(cls):
    """``cls`` as a frozen dataclass with one field per row of :data:`~dobtsmc.controllers.params.PARAMS`
    (after ``kind`` and ``n``; keyword-only), its default the row's, and the rows in its docstring."""
    own = dict(cls.__annotations__)
    head = {k: own.pop(k) for k in ("kind", "n")}
    cls.__annotations__ = {**head, **{p.field: p.annotation for p in PARAMS}, **own}
    for p in PARAMS:
        if p.default is not REQUIRED:
            setattr(cls, p.field, p.default)
    rows = "".join(f"    {p.field} : {p.annotation}\n        ``{p.key}``: {p.doc}.\n" for p in PARAMS)
    cls.__doc__ = cls.__doc__.replace("    <params>\n", rows)
    return dataclass(frozen=True, kw_only=True)(cls)


@_with_params
class ControllerSpec:
    """Parameters of one controller for an nth-order plant (frozen, validated).

    Parameters
    ----------
    kind : str
        A controller of :data:`~dobtsmc.controllers.registry.KINDS` (``"tsmc"``, ``"esosmc"``, ``"dobtsmc"``,
        ``"pid"``).
    n : int
        Plant order (>= 2).
    <params>
    dob_z0, eso_z0 : tuple or None
        Observer initial state per channel; ``None`` = Remark 4 (``z_1 = x_i(0)``, rest 0).
    ny : int
        Number of measured physical signals (0: ``n``, a canonical plant).
    kf_meas, kf_chan, kf_gain : tuple
        The Kalman estimator (:mod:`dobtsmc.observers.kalman`, designed by the scenario from the plant, its
        sensors and their noise): the measured canonical states, the modelled disturbance channels and
        the gain ``M`` (row-major); empty: no estimator.
    keys : tuple of (field, key) pairs
        Configuration keys that errors name instead of :data:`DEFAULT_KEYS` (e.g. a
        scenario's ``controller.esosmc.gain`` override).
    """

    kind: str
    n: int
    dob_z0: tuple | None = None
    eso_z0: tuple | None = None
    ny: int = 0
    kf_meas: tuple = ()
    kf_chan: tuple = ()
    kf_gain: tuple | None = None
    keys: tuple = field(default=(), repr=False, compare=False)
    _params: np.ndarray = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        """Check every field once (under its key in :attr:`keys`, else :data:`DEFAULT_KEYS`)."""
        registry.kind(self.kind)  # one line naming "controller" if there is no such controller
        for p in PARAMS:
            object.__setattr__(self, p.field, p.check(self._key(p.field), getattr(self, p.field), self.n))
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
        """The kernel's mode: which law :mod:`dobtsmc.controllers.core` runs (the kind's row)."""
        return registry.kind(self.kind).mode

    @property
    def layout(self) -> Layout:
        """The kernel's array layout (the structure: n, measured signals, observed channels, feedback)."""
        return Layout(
            self.n,
            self.ny or self.n,
            tuple(self.channels),
            self.sign_lag,
            self.output_feedback,
            self.prefilter,
            tuple(self.kf_meas),
            tuple(self.kf_chan),
            self.limits,
        )

    @property
    def limits(self) -> bool:
        """The actuator has a limit: ``plant.u_limit`` (a range) or ``plant.u_rate_limit`` (a slew) is set."""
        return input_range(self.u_limit)[0] == 1.0 or self.u_rate_limit > 0.0

    @property
    def kalman(self) -> bool:
        """The Kalman estimator gives the law the states (a sensor set that leaves states out)."""
        return bool(self.kf_meas)

    @property
    def tracking(self) -> bool:
        """A reference is followed (``[reference]``): the laws act on ``e_i = x_i - r^(i-1)``."""
        return self.reference != "none"

    @property
    def prefilter(self) -> bool:
        """A steps reference: the command prefilter runs in the kernel."""
        return self.reference == "steps"

    def observer_gains(self, prefix: str) -> tuple:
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

    def observer_initial_state(self) -> "np.ndarray | None":
        """The observers' initial states ``(nch, N)`` from ``observer.dob.z0`` / ``observer.eso.z0``, or ``None``
        (Remark 4: the kernel starts them from the first measurement)."""
        nch, N = len(self.channels), self.n + 1
        if self.mode == MODE_DOB and self.dob_z0 is not None:
            return np.array([_z0(self.dob_z0, ch, N, "observer.dob.z0") for ch in range(nch)])
        if self.mode == MODE_ESO and self.eso_z0 is not None:
            z0 = np.zeros((nch, N))
            for ch in range(nch):
                z0[ch, :2] = _z0(self.eso_z0, ch, 2, "observer.eso.z0")
            return z0
        return None

    def _build(self) -> np.ndarray:
        k = self.layout.constants()
        return build_params(self, k, k["P_SIZE"], self.layout)

    @property
    def uses_matched_observer(self) -> bool:
        """Eq. (32)'s observer runs (sign from it, or matched compensation; never in a law without them: the PID)."""
        if "sign" not in registry.reads(self.kind):
            return False
        return (self.sign == "observer" and not self.output_feedback) or self.compensate

    def params(self) -> np.ndarray:
        """The kernel's parameter vector ``p`` (a copy; layout in :mod:`dobtsmc.controllers.layout`)."""
        return self._params.copy()

    def read_signals(self, names: tuple) -> tuple:
        """The indices into ``names`` (the plant's physical signals, in order) of the signals this controller
        reads: ``x1`` with output feedback, a sensor set's measured signals, otherwise every signal.  The
        measurement ``y`` every deployed form takes (step API, C export, FMU, python-control) is these
        signals alone, in this order; the kernel is given them in a zero-filled full vector (the rest is
        never read)."""
        if self.output_feedback:
            return (0,)
        if self.kalman:
            return tuple(sorted(names.index(nm) for nm in self.measured))
        return tuple(range(len(names)))

    @property
    def output_feedback(self) -> bool:
        """Only ``x_1`` is measured (``controller.feedback = "output"``)."""
        return self.feedback == "output"

    @property
    def has_channel_estimates(self) -> bool:
        """Estimates of the mismatched channels' ``d_i`` exist (DOB or ESO; not with output feedback's DOBTSMC)."""
        observer = registry.kind(self.kind).observer
        return observer == "eso" or (observer == "dob" and not self.output_feedback)

    def state_signals(self) -> list:
        """The recorded controller states in use (:func:`dobtsmc.controllers.signals.state_signals`)."""
        return state_signals(self.layout, self.mode, self.uses_matched_observer)

    def state_names(self) -> list:
        """Names of the recorded controller states (observer states in use, Remark-3 integral)."""
        return [sig.name for sig in self.state_signals()]

    def all_state_names(self) -> list:
        """A name for every entry of the kernel's state ``s`` (an observer slot not in use: ``s<j>_unused``)."""
        return [sig.name for sig in all_state_signals(self.layout, self.mode, self.uses_matched_observer)]


def _z0(value, ch, N, key):
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.shape[-1] != N or arr.shape[0] <= ch:
        raise ConfigError(key, list(np.ravel(value)), f"must be a list of {N} numbers (one list per observed channel)")
    return arr[ch]
