"""The controller and the true plant as discrete python-control systems (``dobtsmc[control]``).

* :func:`controller_iosys`: the deployed controller as a discrete
  :class:`control.NonlinearIOSystem` at ``dt = Ts``.  Its inputs are the measured
  physical signals by name (``scenario.plant.state_names``: ``x1, x2`` for a canonical
  plant, ``x, xdot, P1, P2`` for the EHA; plus ``accel`` with ``sign = "exact"``), its
  output is ``u``, its state the kernel's state vector ``s``.  Its update and output
  functions call the compiled kernel (:mod:`dobtsmc.controllers.core`): the control law
  is not written again here.
* :func:`plant_iosys`: the true plant with the scenario's disturbances, RK4 over one
  sample in ``sim.substeps`` substeps (:func:`dobtsmc.sim.loop.plant_sample`), discrete
  at ``Ts`` too (python-control refuses to interconnect continuous and discrete parts).
  Its outputs are its states (no feedthrough).  :func:`accel_iosys` gives the
  measured ``x_n'`` a controller with ``sign = "exact"`` takes.
* :func:`closed_loop`: the two interconnected by signal name.

Convention (python-control, discrete time): ``outfcn(t, x, u)`` gives ``y[k]`` from
``x[k]`` and ``u[k]``, ``updfcn`` gives ``x[k+1]``; ``t_k = k Ts``.  The controller's
``u_k`` depends on the measurement ``y_k`` (direct feedthrough), which is the
sampled-data loop of :func:`dobtsmc.simulate` with ``sim.observer = "discrete"``: run
on ``T = k Ts`` by :func:`control.input_output_response`, the loop reproduces it.

Measurement noise is not part of these systems: the controller's initial state is
taken at the scenario's first measurement (``x0 + noise[0]``), and a noisy loop needs
the noise added to the plant's outputs by the user.
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers.kernel import load_kernel
from ..errors import SimulationDiverged
from ..sim.codegen import load_engine
from ..sim.divergence import check_state, state_bounds
from ..sim.engine import initial_state, make_noise

ACCEL = "accel"


def _control():
    try:
        import control
    except ImportError as exc:  # pragma: no cover - the extra is part of [test]
        raise ImportError("dobtsmc.interop.control needs python-control: pip install 'dobtsmc[control]'") from exc
    return control


def kernel_state_names(layout, mode: int, obs2: bool = False) -> list:
    """A name for every entry of the kernel's state ``s`` (:meth:`Layout.all_state_names`)."""
    return layout.all_state_names(mode, obs2)


def controller_iosys(scenario, controller: str = "dobtsmc", *, y0=None, name: str | None = None) -> tuple:
    """The controller as a discrete python-control system and its initial state.

    Parameters
    ----------
    scenario : Scenario
        Gives the controller parameters, ``Ts = sim.dt`` and the plant's nominal model.
    controller : {"tsmc", "esosmc", "dobtsmc"}
    y0 : array_like, optional
        First measurement (physical signals); default ``x0 + noise[0]`` as in
        :func:`dobtsmc.simulate`.
    name : str, optional
        System name (default: the controller's name).

    Returns
    -------
    (control.NonlinearIOSystem, ndarray)
        The system (``dt = Ts``; inputs the measured signals by name, plus ``accel``
        (the measured canonical ``x_n'``) when the controller's sign is ``"exact"``;
        output ``u``) and its state at ``y0`` (the kernel's ``init``, Remark 4).

    Raises
    ------
    SimulationDiverged
        From the update function, if ``u`` or a controller state becomes non-finite.
    """
    spec = scenario.spec(controller)
    layout = spec.layout
    kern = load_kernel(layout, scenario.plant)
    p = spec.params()
    pn = np.ascontiguousarray(scenario.pn, dtype=np.float64)
    xm, w = np.zeros(layout.n), np.zeros(layout.constants()["W_SIZE"])
    ds = np.zeros(layout.constants()["S_NC"])
    ny, exact = layout.ny, spec.sign == "exact"

    def updfcn(t, x, u, params):
        s = np.array(x, dtype=np.float64)
        y = np.ascontiguousarray(u[:ny], dtype=np.float64)
        accel = float(u[ny]) if exact else math.nan
        uk = kern.step(p, pn, s, float(t), y, accel, xm, w, ds)
        if not (math.isfinite(uk) and np.all(np.isfinite(s))):
            raise SimulationDiverged(controller, float(t), "u or a controller state (python-control loop)")
        return s

    def outfcn(t, x, u, params):
        s = np.array(x, dtype=np.float64)  # a copy: the output never touches the state
        y = np.ascontiguousarray(u[:ny], dtype=np.float64)
        return np.array([kern.output(p, pn, s, float(t), y, xm, w)])

    inputs = list(scenario.plant.state_names) + ([ACCEL] if exact else [])
    sys = _control().nlsys(
        updfcn,
        outfcn,
        inputs=inputs,
        outputs=["u"],
        states=kernel_state_names(layout, spec.mode),
        dt=scenario.dt,
        name=name or controller,
    )
    return sys, initial_state(kern, p, pn, layout, _first_measurement(scenario, y0, ny))


def _first_measurement(scenario, y0, ny: int) -> np.ndarray:
    """``y0`` checked (``ny`` finite numbers), or ``x0 + noise[0]`` as :func:`dobtsmc.simulate` measures."""
    if y0 is None:
        y0 = scenario.x0 + make_noise(scenario, 0)[0]
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    if y0.shape != (ny,) or not np.all(np.isfinite(y0)):
        raise ValueError(f"y0 = {y0.tolist()}: the first measurement must be {ny} finite numbers")
    return y0


def _plant_engine(scenario, controller: str):
    """The compiled engine pieces of a scenario's true plant: ``(engine, p, pn, don, dc)``.

    The engine of ``controller``'s structure: any would do (the plant's functions use no kernel
    state), and this one is compiled already when that controller has been simulated.
    """
    layout = scenario.spec(controller).layout
    eng, dc = load_engine(scenario.plant, scenario.expressions, layout)
    arr = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    return eng, arr(scenario.p), arr(scenario.pn), arr(scenario.switch_on), dc


def plant_iosys(scenario, *, name: str = "plant", controller: str = "dobtsmc") -> tuple:
    """The true plant as a discrete python-control system at ``Ts`` and its initial state.

    One update is the plant's part of a sample of :func:`dobtsmc.simulate`: classical
    RK4 over ``[t_k, t_k + Ts)`` in ``sim.substeps`` substeps with the scenario's
    disturbances under the held input ``u``, then the plant's physical limits.

    ``controller`` names whose compiled engine hosts the plant (the results do not depend
    on it; :func:`closed_loop` passes its own, so one engine serves the loop).

    Returns
    -------
    (control.NonlinearIOSystem, ndarray)
        Input ``u``; outputs the physical states by name (``y = x``, no feedthrough);
        the initial state ``plant.x0``.

    Raises
    ------
    SimulationDiverged
        From the update function, if a plant state becomes non-finite.
    """
    ct = _control()
    plant = scenario.plant
    eng, p, pn, don, dc = _plant_engine(scenario, controller)
    Ts, nsub = float(scenario.dt), int(scenario.data["sim"]["substeps"])
    bounds = state_bounds(scenario)

    def updfcn(t, x, u, params):
        xp = np.array(x, dtype=np.float64)
        eng.plant_sample(float(t), xp, float(u[0]), p, pn, don, dc, Ts, nsub)
        bad = np.flatnonzero(~np.isfinite(xp))
        if bad.size:
            raise SimulationDiverged("plant", float(t) + Ts, f"plant state {plant.state_names[bad[0]]}")
        check_state("plant", float(t) + Ts, xp, bounds, plant.state_names)  # a finite blow-up too
        return xp

    def outfcn(t, x, u, params):
        return np.array(x, dtype=np.float64)

    names = list(plant.state_names)
    sys = ct.nlsys(updfcn, outfcn, inputs=["u"], outputs=names, states=names, dt=Ts, name=name)
    return sys, scenario.x0.copy()


def accel_iosys(scenario, *, name: str = "accel_sensor", controller: str = "dobtsmc") -> "control.NonlinearIOSystem":
    """Static system giving ``accel``, the true canonical ``x_n'`` at ``(t_k, x_k, u_k)``.

    What a controller with ``sign = "exact"`` measures (the simulator's exact sigma
    uses the same value).  Inputs: the plant's physical states by name and ``u``.  It
    is a separate system because it feeds ``u`` through: in the plant it would make
    the chain plant -> controller -> plant, longer than python-control's
    interconnection solver accepts ("algebraic loop detected").
    """
    ct = _control()
    eng, p, pn, don, dc = _plant_engine(scenario, controller)
    nx = scenario.plant.nphys

    def outfcn(t, x, u, params):
        xp = np.ascontiguousarray(u[:nx], dtype=np.float64)
        return np.array([eng.plant_accel(float(t), xp, float(u[nx]), p, pn, don, dc)])

    return ct.nlsys(
        None, outfcn, inputs=list(scenario.plant.state_names) + ["u"], outputs=[ACCEL], dt=scenario.dt, name=name
    )


def closed_loop(scenario, controller: str = "dobtsmc", *, y0=None) -> tuple:
    """Plant and controller interconnected by signal name, and the joint initial state.

    With ``sign = "exact"`` the loop also holds :func:`accel_iosys` (stateless).
    Outputs: the plant's physical states, then ``u``; no external input.  The state is
    the plant's, then the controller's.  Run it with
    ``control.input_output_response(sys, np.arange(scenario.nsteps + 1) * scenario.dt, 0, x0)``.
    """
    ct = _control()
    csys, cx0 = controller_iosys(scenario, controller, y0=y0)
    psys, px0 = plant_iosys(scenario, controller=controller)
    exact = scenario.spec(controller).sign == "exact"
    parts = [psys, csys] + ([accel_iosys(scenario, controller=controller)] if exact else [])
    outputs = list(scenario.plant.state_names) + ["u"]
    sys = ct.interconnect(parts, inputs=[], outputs=outputs, name=f"{controller}_loop")
    return sys, np.concatenate([px0, cx0])
