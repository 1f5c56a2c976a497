"""The controller as a discrete block, one sample at a time (for deployment and co-simulation).

It runs the kernel's :func:`~dobtsmc.controllers.core.step` (the very function the
engine runs with ``sim.observer = "discrete"``), compiled for the controller's structure
and the plant's *nominal* model only: the disturbance expressions and the true plant
are not part of it, so changing them never rebuilds the deployed controller.

Examples
--------
>>> import numpy as np
>>> from dobtsmc import load_scenario
>>> from dobtsmc.controllers.discrete import DiscreteController
>>> ctl = DiscreteController(load_scenario("numerical"), "dobtsmc")
>>> ctl.reset(np.array([1.0, -1.0]))
>>> u = ctl.step(0.0, np.array([1.0, -1.0]))   # measured [x1, x2] at t = 0
>>> round(u, 6)
-1.718282
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, shown
from ..expr import value_at
from .kernel import load_kernel
from .prefilter import commands_at

__all__ = ["NONFINITE", "check_deployable", "DiscreteController"]

NONFINITE = ("raise", "hold")
_REAL = "fiu"  # numpy kinds of a real number (float, signed, unsigned)


def check_deployable(spec) -> None:
    """Refuse ``controller.sign = "exact"``: it needs the true ``x_n'``, which no sensor gives
    (the C export, the FMU and :class:`DiscreteController` all refuse it)."""
    if spec.sign == "exact":
        raise ConfigError(
            "controller.sign",
            "exact",
            "needs the true acceleration x_n', which no sensor gives: "
            "it cannot be deployed (use --set controller.sign=remark3)",
        )


class DiscreteController:
    """Stateful wrapper: ``reset(y0)`` then ``u = step(t, y)`` every ``Ts``.

    Parameters
    ----------
    scenario : Scenario
        From :func:`dobtsmc.load_scenario`: the controller parameters, ``Ts = sim.dt`` and
        the plant's nominal model.
    controller : {"tsmc", "esosmc", "dobtsmc"}
    on_nonfinite : {"raise", "hold"}
        What :meth:`step` does with a measurement that is NaN or infinite, or that gives a
        non-finite control or state (a finite ``1e308`` overflows): raise a
        :class:`~dobtsmc.errors.ConfigError` (a ``ValueError``), or return the last good
        ``u``; either way the state is left as it was.

    Notes
    -----
    ``y`` is the measured *physical* state (for the EHA ``[x, xdot, P1, P2]``); the
    canonical state is computed from it with the nominal parameters.  The switching
    sign comes from Remark 3 (or eq. (32)'s observer); ``sign = "exact"`` is refused, as
    the export refuses it.  With ``controller.feedback = "output"`` only ``x_1`` is read, with a
    sensor set (``sensors.measured``) only its measured signals: pass those alone, in the plant's
    order, as the exported C and the FMU take them (or the full vector; the rest is ignored).  The full
    state (observer, integral, filter memory) is :attr:`state`; :meth:`set_state`
    restores it.  Every bad argument is one :class:`~dobtsmc.errors.ConfigError` naming
    it (docs/deploy.md, "The step API's argument policy").
    """

    def __init__(self, scenario, controller: str = "dobtsmc", *, on_nonfinite: str = "raise"):
        if not (hasattr(scenario, "spec") and hasattr(scenario, "dt") and hasattr(scenario, "plant")):
            raise ConfigError(
                "scenario", scenario, "must be a Scenario: DiscreteController(dobtsmc.load_scenario(...), ...)"
            )
        if on_nonfinite not in NONFINITE:
            raise ConfigError("on_nonfinite", on_nonfinite, f"must be one of {', '.join(NONFINITE)}")
        self.spec = scenario.spec(controller)
        check_deployable(self.spec)
        self.Ts = scenario.dt
        self.on_nonfinite = on_nonfinite
        self.layout = self.spec.layout
        self._names = scenario.plant.state_names  # the measured signals, in order
        self._k = load_kernel(self.layout, scenario.plant)
        self._p = self.spec.params()
        self._pn = np.ascontiguousarray(scenario.pn, dtype=np.float64)
        c = self.layout.constants()
        self._xm = np.zeros(self.layout.n)
        self._w = np.zeros(c["W_SIZE"])
        self._ds = np.zeros(c["S_NC"])
        self._s = None
        self._saved = np.zeros(c["S_SIZE"])
        read = self.spec.read_signals(self._names)
        self._meas = None if len(read) == self.layout.ny else read  # the measured signals' indices (None: every signal)
        self._shape = (self.layout.ny,) if self._meas is None else None
        self._u_last = 0.0
        self._reference = scenario.reference  # r..r^(n) texts of an expression reference
        ref = scenario.sections.reference
        self._table = ref.table_data if ref.kind == "table" else None  # a table reference (its rule at t)
        self._external = ref.external  # reference.source = "input": step(t, y, ref=...) takes r..r^(n)
        self._steps = ref if self.spec.prefilter else None  # its command rule (steps, a profile, an expression)
        self._ref = slice(c["W_REF"], c["W_REF"] + self.layout.n + 1)
        self._cmd = c["W_CMD"]

    def _measurement(self, y, name: str) -> np.ndarray:
        if type(y) is np.ndarray and y.dtype == np.float64 and y.shape == self._shape and y.flags.c_contiguous:
            return y  # the common case, checked at once
        arr = _reals(name, y, f"{self.layout.ny} real numbers ({', '.join(self._names)})")
        meas = self._meas
        if meas is not None and arr.shape in ((len(meas),), (self.layout.ny,)):
            full = np.zeros(self.layout.ny)  # a sensor set reads its signals alone; the rest is never used
            full[list(meas)] = arr if arr.shape == (len(meas),) else arr[list(meas)]
            return full
        if arr.shape != (self.layout.ny,):
            raise ConfigError(
                name,
                y,
                f"has shape {arr.shape}; this controller takes {self.layout.ny} signals ({', '.join(self._names)})",
            )
        return arr

    def reset(self, y0, t0: float = 0.0, *, ref=None) -> None:
        """Initialise from the first measurement, taken at ``t0`` (Remark 4 observer initialisation;
        an expression or table reference at ``t0``, a steps reference's prefilter at rest at 0).  ``ref``: with
        ``reference.source = "input"``, ``r, r', ..., r^(n)`` at ``t0`` (``None``: the scenario's reference there)."""
        t0 = _time("t0", t0)
        y0 = self._measurement(y0, "y0")
        if not np.all(np.isfinite(y0)):
            raise ConfigError("y0", y0.tolist(), "the first measurement must be finite")
        s = np.zeros(self.layout.constants()["S_SIZE"])
        self._w[:] = 0.0
        if ref is not None:
            self._w[self._ref] = self._given(ref, "ref")
        elif self._reference or self._table is not None:
            self._set_reference(float(t0))
        self._k.init(self._p, self._pn, s, y0, self._xm, self._w)
        if not np.all(np.isfinite(s)):
            raise ConfigError("y0", y0.tolist(), "gives a non-finite controller state (beyond its numeric range)")
        self._s = s
        self._u_last = 0.0

    def _set_reference(self, t: float) -> None:
        """The scenario's reference ``r..r^(n)`` at ``t`` into the kernel's ``w[W_REF:]``: an expression's values,
        or a table's by its rule (:mod:`dobtsmc.scenario.reftable`)."""
        if self._table is not None:
            self._w[self._ref] = self._table.at(np.array([t]))[0]
        else:
            self._w[self._ref] = [value_at(text, t) for text in self._reference]

    def _set_command(self, t: float, r, ref=None) -> None:
        """The kernel's reference input at ``t``: ``ref`` (``r..r^(n)``, the reference as an input), an
        expression's or a table's ``r..r^(n)`` (computed here), or a steps reference's command ``r`` (``None``:
        the scenario's steps at ``t``) for the prefilter."""
        if r is not None and self._steps is None:
            raise ConfigError(
                "r",
                r,
                "this controller takes a command only with a prefiltered reference (reference.steps, "
                "reference.profile, or reference.r with reference.bandwidth); "
                + ("its reference is computed from t" if self._reference or self._table else "it has no reference"),
            )
        if ref is not None:
            self._w[self._ref] = self._given(ref, "ref")
        elif self._reference or self._table is not None:
            self._set_reference(t)
        elif self._steps is not None:
            c = (
                float(commands_at(self._steps, np.array([t]))[0])
                if r is None
                else _time("r", r, "the command must be a finite real number")
            )
            self._w[self._cmd] = c

    def _given(self, ref, name: str) -> np.ndarray:
        """``ref`` checked: ``n + 1`` finite real numbers ``r, r', ..., r^(n)``, only with ``reference.source = "input"``."""
        n1 = self.layout.n + 1
        if not self._external:
            raise ConfigError(
                name,
                shown(ref),
                "is for reference.source = 'input' (the reference as an input); this controller's reference is "
                + (
                    "computed from t"
                    if self._reference or self._table is not None
                    else "a steps command (r)"
                    if self._steps
                    else "none"
                ),
            )
        arr = _reals(name, ref, f"{n1} finite real numbers r, r', ..., r^({n1 - 1})")
        if arr.shape != (n1,) or not np.all(np.isfinite(arr)):
            raise ConfigError(name, shown(ref), f"must be {n1} finite real numbers r, r', ..., r^({n1 - 1})")
        return arr

    def step(self, t: float, y, r: float | None = None, *, ref=None) -> float:
        """Control for the measurement ``y`` taken at time ``t``; advances the state by ``Ts``.

        Before any :meth:`reset`, the first ``step`` initialises from its ``y`` (and ``ref``).  ``r``: the
        command of a steps reference (``None``: the scenario's ``reference.steps`` at ``t``), run through the
        controller's prefilter; an expression or table reference is computed from ``t`` here.  ``ref``: with
        ``reference.source = "input"``, ``r, r', ..., r^(n)`` at ``t`` (``None``: the scenario's reference at ``t``).
        """
        if type(t) is not float or not math.isfinite(t):
            t = _time("t", t)
        y = self._measurement(y, "y")
        if not math.isfinite(_total(y)) and not np.all(np.isfinite(y)):
            return self._refuse(y, "a non-finite measurement")
        if self._s is None:
            self.reset(y, t, ref=ref)
        self._saved[:] = self._s
        self._set_command(float(t), r, ref)
        u = float(self._k.step(self._p, self._pn, self._s, float(t), y, math.nan, self._xm, self._w, self._ds))
        if not (math.isfinite(u) and math.isfinite(_total(self._s))):  # a sum beyond 1.8e308 is beyond range too
            self._s[:] = self._saved  # a result beyond the numeric range: the state stays as it was
            return self._refuse(y, "gives a non-finite control or state (the measurement is beyond its range)")
        self._u_last = u
        return u

    def _refuse(self, y, why):
        if self.on_nonfinite == "hold" and self._s is not None:
            return self._u_last
        raise ConfigError("y", y.tolist(), f"{why}; on_nonfinite = 'hold' keeps the last u")

    @property
    def state(self) -> np.ndarray:
        """The kernel's state vector ``s`` (a copy; layout in :mod:`dobtsmc.controllers.layout`)."""
        if self._s is None:
            raise ConfigError("state", None, "is not set before reset(y0) or the first step(t, y)")
        return self._s.copy()

    def set_state(self, state) -> None:
        """Restore a state from :attr:`state` (``S_SIZE`` finite real numbers)."""
        size = self.layout.constants()["S_SIZE"]
        arr = _reals("state", state, f"{size} finite real numbers (a copy of .state)")
        if arr.shape != (size,):
            raise ConfigError("state", state, f"is a state of shape {arr.shape}: must be ({size},)")
        if not np.all(np.isfinite(arr)):
            raise ConfigError("state", arr.tolist(), "must be finite (a NaN or inf would poison every later u)")
        k, lag = arr[self.layout.constants()["S_HIDX"]], self.layout.lag
        if not (0 <= k < lag and k == int(k)):  # the kernel indexes its ring buffer with it: never out of range
            raise ConfigError(
                "state", shown(arr.tolist()), f"slot S_HIDX (the ring buffer's position) = {k:g}: must be 0..{lag - 1}"
            )
        self._s = arr.copy()


def _time(name: str, t, what: str = "must be a finite real number (the sample's time in s)") -> float:
    """``t`` as a finite float, or a one-line error naming ``name`` (a string, bool, complex, NaN or inf)."""
    if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) or not math.isfinite(t):
        raise ConfigError(name, t, what)
    return float(t)


_total = np.add.reduce  # NaN or inf in an array makes its sum so (the cheapest check, ~1 us)


def _reals(name: str, value, what: str) -> np.ndarray:
    """``value`` as a 1-d float64 array, or a one-line error naming ``name`` (strings, dicts, complex)."""
    if isinstance(value, (str, bytes, dict)):
        raise ConfigError(name, value, f"must be {what}, not {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged lists
        raise ConfigError(name, shown(value), f"must be {what} ({exc})") from None
    if arr.dtype.kind not in _REAL:
        kind = "complex" if arr.dtype.kind == "c" else f"an array of {arr.dtype}"
        raise ConfigError(name, value, f"must be {what}, not {kind}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    return arr.reshape(1) if arr.ndim == 0 else arr
