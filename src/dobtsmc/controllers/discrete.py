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

from ..errors import ConfigError
from ..expr import value_at
from .kernel import load_kernel
from .prefilter import command_at

NONFINITE = ("raise", "hold")


class DiscreteController:
    """Stateful wrapper: ``reset(y0)`` then ``u = step(t, y)`` every ``Ts``.

    Parameters
    ----------
    scenario : Scenario
        Gives the controller parameters, ``Ts = sim.dt`` and the plant's nominal model.
    controller : {"tsmc", "esosmc", "dobtsmc"}
    on_nonfinite : {"raise", "hold"}
        What :meth:`step` does with a measurement that is NaN or infinite: raise a
        ``ValueError``, or return the last good ``u`` and leave the state as it was
        (for a loop that must not stop).

    Notes
    -----
    ``y`` is the measured *physical* state (for the EHA ``[x, xdot, P1, P2]``); the
    canonical state is computed from it with the nominal parameters.  The switching
    sign comes from Remark 3 unless the scenario asks for ``sign = "exact"``, in which
    case pass the measured ``x_n'`` as ``accel``.  With ``controller.feedback = "output"``
    only ``x_1`` is read: pass ``[x1]`` alone (or the full vector; the other entries are
    ignored).  The full state (observer, integral,
    filter memory) is :attr:`state`; :meth:`set_state` restores it.
    """

    def __init__(self, scenario, controller: str = "dobtsmc", *, on_nonfinite: str = "raise"):
        if on_nonfinite not in NONFINITE:
            raise ConfigError("on_nonfinite", on_nonfinite, f"must be one of {', '.join(NONFINITE)}")
        self.spec = scenario.spec(controller)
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
        self._u_last = 0.0
        self._reference = scenario.reference  # r..r^(n) texts of an expression reference
        self._steps = scenario.data["reference"]["steps"] if self.spec.prefilter else None
        self._ref = slice(c["W_REF"], c["W_REF"] + self.layout.n + 1)
        self._cmd = c["W_CMD"]

    def _measurement(self, y, name: str) -> np.ndarray:
        arr = np.ascontiguousarray(y, dtype=np.float64)
        if self.spec.output_feedback and arr.shape in ((1,), (self.layout.ny,)):
            full = np.zeros(self.layout.ny)  # output feedback reads x1 alone; the rest is never used
            full[0] = arr[0]
            return full
        if arr.shape != (self.layout.ny,):
            raise ValueError(
                f"{name}: a measurement of shape {arr.shape}; this controller takes "
                f"{self.layout.ny} signals ({', '.join(self._names)})"
            )
        return arr

    def reset(self, y0, t0: float = 0.0) -> None:
        """Initialise from the first measurement, taken at ``t0`` (Remark 4 observer initialisation;
        an expression reference at ``t0``, a steps reference's prefilter at rest at 0)."""
        y0 = self._measurement(y0, "y0")
        if not np.all(np.isfinite(y0)):
            raise ValueError(f"y0 = {y0.tolist()}: the first measurement must be finite")
        self._s = np.zeros(self.layout.constants()["S_SIZE"])
        self._w[:] = 0.0
        if self._reference:
            self._set_reference(float(t0))
        self._k.init(self._p, self._pn, self._s, y0, self._xm, self._w)
        self._u_last = 0.0

    def _set_reference(self, t: float) -> None:
        """The expression reference ``r..r^(n)`` at ``t`` into the kernel's ``w[W_REF:]``."""
        self._w[self._ref] = [value_at(text, t) for text in self._reference]

    def _set_command(self, t: float, r) -> None:
        """The kernel's reference input at ``t``: an expression's ``r..r^(n)`` (computed here), or a steps
        reference's command ``r`` (``None``: the scenario's steps at ``t``) for the prefilter."""
        if r is not None and self._steps is None:
            raise ValueError(
                f"r = {r!r}: this controller takes a command only with a steps reference (reference.steps); "
                + ("its expression reference is computed from t" if self._reference else "it has no reference")
            )
        if self._reference:
            self._set_reference(t)
        elif self._steps is not None:
            c = command_at(self._steps, t) if r is None else float(r)
            if not math.isfinite(c):
                raise ValueError(f"r = {r!r}: the command must be finite")
            self._w[self._cmd] = c

    def step(self, t: float, y, accel: float = math.nan, r: float | None = None) -> float:
        """Control for the measurement ``y`` taken at time ``t``; advances the state by ``Ts``.

        ``r``: the command of a steps reference (``None``: the scenario's ``reference.steps`` at ``t``),
        run through the controller's prefilter; an expression reference is computed from ``t`` here.
        """
        y = self._measurement(y, "y")
        if not np.all(np.isfinite(y)):
            if self.on_nonfinite == "hold" and self._s is not None:
                return self._u_last
            raise ValueError(f"y = {y.tolist()}: a non-finite measurement (on_nonfinite = 'hold' keeps the last u)")
        if self._s is None:
            self.reset(y, t)
        self._set_command(float(t), r)
        u = float(self._k.step(self._p, self._pn, self._s, float(t), y, float(accel), self._xm, self._w, self._ds))
        self._u_last = u
        return u

    @property
    def state(self) -> np.ndarray:
        """The kernel's state vector ``s`` (a copy; layout in :mod:`dobtsmc.controllers.layout`)."""
        return self._s.copy()

    def set_state(self, state) -> None:
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (self.layout.constants()["S_SIZE"],):
            raise ValueError(f"state of shape {state.shape}: must be ({self.layout.constants()['S_SIZE']},)")
        self._s = state.copy()
