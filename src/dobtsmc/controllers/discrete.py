"""The controller as a discrete block, one sample at a time (for deployment and co-simulation).

It runs the very functions the engine runs with ``sim.observer = "discrete"``
(:func:`dobtsmc.controllers.core.controller_step`), compiled with the plant's
nominal model, so a hardware loop and the simulator compute the same numbers.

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

from ..sim.codegen import load_engine


class DiscreteController:
    """Stateful wrapper: ``reset(y0)`` then ``u = step(t, y)`` every ``Ts``.

    Parameters
    ----------
    scenario : Scenario
        Gives the controller parameters, ``Ts = sim.dt`` and the plant's nominal model.
    controller : {"tsmc", "esosmc", "dobtsmc"}

    Notes
    -----
    ``y`` is the measured *physical* state (for the EHA ``[x, xdot, P1, P2]``); the
    canonical state is computed from it with the nominal parameters.  The switching
    sign comes from Remark 3 unless the scenario asks for ``sign = "exact"``, in which
    case pass the measured ``x_n'`` as ``accel``.  The full state (observer, integral,
    filter memory) is :attr:`state`; :meth:`set_state` restores it.
    """

    def __init__(self, scenario, controller="dobtsmc"):
        self.spec = scenario.spec(controller)
        self.Ts = scenario.dt
        self._eng = load_engine(scenario.plant, scenario.expressions)
        self._ci, self._cp, self._chan = self.spec.arrays()
        self._pn = np.ascontiguousarray(scenario.pn, dtype=np.float64)
        n = scenario.plant.n
        self._xm = np.zeros(n)
        self._est = np.zeros((max(len(self._chan), 1), n))
        self._dcs = np.zeros(self.spec.nstates)
        self._cs = None
        self._mem = None

    def reset(self, y0):
        """Initialise from the first measurement (Remark 4 observer initialisation)."""
        y0 = np.ascontiguousarray(y0, dtype=np.float64)
        self._eng.plant_canonical(y0, self._pn, self._xm)
        self._cs, self._mem = self.spec.initial_state(self._xm.copy())

    def step(self, t, y, accel=math.nan):
        """Control for the measurement ``y`` taken at time ``t``; advances the state by ``Ts``."""
        if self._cs is None:
            self.reset(y)
        y = np.ascontiguousarray(y, dtype=np.float64)
        return float(self._eng.controller_sample(float(t), y, self._pn, self._ci, self._cp, self._chan,
                                                 self._cs, self._mem, float(accel), self._xm, self._est,
                                                 self._dcs))

    @property
    def state(self):
        """Concatenated ``[observer/integral states, u_n, h_prev, v, sgn]`` (a copy)."""
        return np.concatenate([self._cs, self._mem])

    def set_state(self, state):
        nc = self.spec.nstates
        state = np.asarray(state, dtype=np.float64)
        self._cs = state[:nc].copy()
        self._mem = state[nc:].copy()
