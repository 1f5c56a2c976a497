"""The controller and the true plant as discrete python-control systems (``dobtsmc[control]``).

* :func:`controller_iosys`: the deployed controller as a discrete
  :class:`control.NonlinearIOSystem` at ``dt = Ts``.  Its inputs are the measured
  physical signals by the plant's names, made identifiers (:mod:`dobtsmc.export.names`:
  ``x1, x2`` for a canonical plant unless ``plant.state_names`` labels them, ``x, xdot, P1, P2``
  for the EHA; plus ``accel`` with ``sign = "exact"``; with ``reference.source = "input"`` an input
  per reference signal, ``r, r_d1, ..., r_d<n>``), its output the control (``plant.input_name``,
  default ``u``), its state the kernel's state vector ``s``.  Its update and output
  functions call the compiled kernel (:mod:`dobtsmc.controllers.core`): the control law
  is not written again here.
* :func:`plant_iosys`: the true plant with the scenario's disturbances, RK4 over one
  sample in ``sim.substeps`` substeps (:func:`dobtsmc.sim.loop.plant_sample`), discrete
  at ``Ts`` too (python-control refuses to interconnect continuous and discrete parts).
  Its outputs are its measured states (no feedthrough).  :func:`accel_iosys` gives the
  measured ``x_n'`` a controller with ``sign = "exact"`` takes.
* :func:`closed_loop`: the two interconnected by signal name.

Convention (python-control, discrete time): ``outfcn(t, x, u)`` gives ``y[k]`` from
``x[k]`` and ``u[k]``, ``updfcn`` gives ``x[k+1]``; ``t_k = k Ts``.  The controller's
``u_k`` depends on the measurement ``y_k`` (direct feedthrough), which is the
sampled-data loop of :func:`dobtsmc.simulate` with ``sim.observer = "discrete"``: run
on ``T = k Ts`` by :func:`control.input_output_response`, the loop reproduces it.

The measurement is the loop's own (:func:`dobtsmc.sim.loop.measure`): the plant's outputs
are what its sensors report (noise of the sample, ``noise.quantum``), and ``sim.delay``
delays the plant's input as in the simulator, so :func:`closed_loop` reproduces a noisy,
quantised or delayed run too.  The controller's initial state is taken at the scenario's
first measurement.  With ``sign = "exact"`` the measured ``accel`` is evaluated at the
plant's outputs: a noisy scenario with the exact sign is refused (the simulator evaluates it
at the true state, which no sensor gives).
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers.kernel import load_kernel
from ..errors import ConfigError, SimulationDiverged
from ..sim.codegen import load_engine
from ..sim.divergence import check_state, state_bounds
from ..sim.engine import initial_state, make_noise, measurements, reference_at, sensor_arrays, switch_on_times
from ..export.names import plant_signals, signals

__all__ = ["ACCEL", "kernel_state_names", "controller_iosys", "plant_iosys", "accel_iosys", "closed_loop"]

ACCEL = "accel"


def _control():
    try:
        import control
    except ImportError as exc:  # pragma: no cover - the extra is part of [test]
        raise ImportError("dobtsmc.interop.control needs python-control: pip install 'dobtsmc[control]'") from exc
    return control


def kernel_state_names(spec) -> list:
    """A name for every entry of the kernel's state ``s`` (:meth:`ControllerSpec.all_state_names`)."""
    return spec.all_state_names()


def controller_iosys(scenario, controller: str = "dobtsmc", *, y0=None, name: str | None = None) -> tuple:
    """The controller as a discrete python-control system and its initial state.

    Parameters
    ----------
    scenario : Scenario
        Gives the controller parameters, ``Ts = sim.dt`` and the plant's nominal model.
    controller : {"tsmc", "esosmc", "dobtsmc"}
    y0 : array_like, optional
        First measurement (the signals the controller reads, or every physical signal); default ``x0 + noise[0]`` as in
        :func:`dobtsmc.simulate`.
    name : str, optional
        System name (default: the controller's name).

    Returns
    -------
    (control.NonlinearIOSystem, ndarray)
        The system (``dt = Ts``; its inputs and output by the plant's names, as the module's docstring lists
        them) and its state at ``y0`` (the kernel's ``init``, Remark 4).

    Raises
    ------
    SimulationDiverged
        From the update function, if ``u`` or a controller state becomes non-finite.
    """
    spec = scenario.spec(controller)
    layout = spec.layout
    kern = load_kernel(layout, scenario.plant)
    p, pn = spec.params(), np.ascontiguousarray(scenario.pn, dtype=np.float64)
    ny, exact = layout.ny, spec.sign == "exact"
    names = scenario.plant.state_names
    read = list(spec.read_signals(names))  # the inputs: the measured signals alone
    nr, measured = len(read), _measured_input(read, ny)
    xm, w, ds = np.zeros(layout.n), np.zeros(layout.constants()["W_SIZE"]), np.zeros(layout.constants()["S_NC"])
    reference = _reference_input(scenario, spec, w, nr + exact)
    sig = signals(scenario, controller)

    def updfcn(t, x, u, params):
        s = np.array(x, dtype=np.float64)
        y = measured(u)
        accel = float(u[nr]) if exact else math.nan
        reference(t, u)
        uk = kern.step(p, pn, s, float(t), y, accel, xm, w, ds)
        if not (math.isfinite(uk) and np.all(np.isfinite(s))):
            raise SimulationDiverged(controller, float(t), "u or a controller state (python-control loop)")
        return s

    def outfcn(t, x, u, params):
        s = np.array(x, dtype=np.float64)  # a copy: the output never touches the state
        y = measured(u)
        reference(t, u)
        return np.array([kern.output(p, pn, s, float(t), y, xm, w)])

    inputs = [x.name for x in (*sig.y, *sig.ref)]  # the measured signals, then accel, r (a command), r..r^(n)
    inputs[len(sig.y) : len(sig.y)] = ([ACCEL] if exact else []) + (["r"] if spec.prefilter else [])
    sys = _control().nlsys(updfcn, outfcn, inputs=inputs, outputs=[sig.u.name], states=kernel_state_names(spec),
                           dt=scenario.dt, name=name or controller)  # fmt: skip
    r0 = w[_ref_slots(layout)].copy() if spec.tracking and not spec.prefilter else None
    return sys, initial_state(kern, p, pn, layout, _first_measurement(scenario, controller, y0, ny, read), r0)


def _measured_input(read: list, ny: int):
    """``measured(u)``: the kernel's full measurement (``ny`` signals) from the system's input ``u``, whose first
    ``len(read)`` entries are the measured signals ``read``; the unmeasured entries stay 0 and are never read."""
    full = np.zeros(ny)

    def measured(u) -> np.ndarray:
        if len(read) == ny:
            return np.ascontiguousarray(u[:ny], dtype=np.float64)
        full[read] = u[: len(read)]
        return full

    return measured


def _ref_slots(layout) -> slice:
    k = layout.constants()
    return slice(k["W_REF"], k["W_REF"] + layout.n + 1)


def _reference_input(scenario, spec, w: np.ndarray, col: int):
    """``set(t, u)``: the kernel's reference at ``t`` into ``w``: with ``reference.source = "input"`` the
    inputs ``r..r^(n)`` (columns ``col`` on), else an expression's or a table's ``r..r^(n)`` computed here (as
    :class:`~dobtsmc.controllers.discrete.DiscreteController` does), or a steps reference's command from the
    input ``r`` (column ``col``) for the kernel's prefilter; nothing without a reference.  The state's ``x0``
    takes the scenario's reference at ``t0 = 0``."""
    sec = scenario.sections.reference
    ref, cmd, n1 = _ref_slots(spec.layout), spec.layout.constants()["W_CMD"], spec.n + 1
    own = spec.tracking and not spec.prefilter  # r..r^(n) from the scenario (an expression or a table)

    def set_reference(t, u) -> None:
        if sec.external:
            w[ref] = np.asarray(u[col : col + n1], dtype=np.float64)
        elif own:
            w[ref] = reference_at(scenario, float(t))
        elif spec.prefilter:
            w[cmd] = float(u[col])

    if own or sec.external:
        w[ref] = reference_at(scenario, 0.0)  # the scenario's reference at t0 for the initial state
    return set_reference


def _first_measurement(scenario, controller: str, y0, ny: int, read: list) -> np.ndarray:
    """The kernel's full first measurement (``ny`` numbers) from ``y0`` (the measured signals ``read``, or all
    ``ny``), checked, or as :func:`dobtsmc.simulate` takes it (the loop's :func:`~dobtsmc.sim.loop.measure` of
    ``x0``: noise of sample 0, ``noise.quantum``)."""
    if y0 is None:
        eng = _plant_engine(scenario, controller)[0]
        y0 = measurements(eng, sensor_arrays(scenario, make_noise(scenario, 0)), scenario.x0[None, :])[0]
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    if y0.shape not in ((len(read),), (ny,)) or not np.all(np.isfinite(y0)):
        raise ValueError(f"y0 = {y0.tolist()}: the first measurement must be {len(read)} finite numbers")
    full = np.zeros(ny)  # the measured entries; the rest is never read
    full[read] = y0 if y0.shape == (len(read),) else y0[read]
    return full


def _plant_engine(scenario, controller: str):
    """The compiled engine pieces of a scenario's true plant: ``(engine, p, pn, don, dc)``.

    The engine of ``controller``'s structure: any would do (the plant's functions use no kernel
    state), and this one is compiled already when that controller has been simulated.
    """
    layout = scenario.spec(controller).layout
    eng, dc = load_engine(scenario, layout)
    arr = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    return eng, arr(scenario.p), arr(scenario.pn), arr(switch_on_times(scenario)), dc


def plant_iosys(scenario, *, name: str = "plant", controller: str = "dobtsmc") -> tuple:
    """The true plant and its sensors as a discrete python-control system at ``Ts``, and its initial state.

    One update is the plant's part of a sample of :func:`dobtsmc.simulate`: the computation
    delay (``sim.delay``: the plant gets ``u_{k - delay}``, 0 before; the loop's
    :func:`~dobtsmc.sim.loop.actuator`), then classical RK4 over ``[t_k, t_k + Ts)`` in
    ``sim.substeps`` substeps with the scenario's disturbances, then the plant's physical limits.
    Its outputs are what the sensors report at ``t_k``: the loop's own measurement
    (:func:`~dobtsmc.sim.loop.measure`: the physical state plus the noise of sample ``k``, at
    the resolution ``noise.quantum``; without noise the state itself).

    ``controller`` names whose compiled engine hosts the plant (the results do not depend
    on it; :func:`closed_loop` passes its own, so one engine serves the loop).

    Returns
    -------
    (control.NonlinearIOSystem, ndarray)
        Input ``u``; outputs the measured physical signals by name (no feedthrough); the
        state the physical state (then, with a delay, the ``delay + 1`` controls in flight),
        initially ``plant.x0`` (and zeros).

    Raises
    ------
    SimulationDiverged
        From the update function, if a plant state becomes non-finite.
    """
    ct = _control()
    plant = scenario.plant
    eng, p, pn, don, dc = _plant_engine(scenario, controller)
    Ts, nsub, nx = float(scenario.dt), scenario.sections.sim.substeps, plant.nphys
    delay = scenario.sections.sim.delay
    sensor = sensor_arrays(scenario)
    noisy = sensor[0].shape[0] > 1
    bounds = state_bounds(scenario)

    def updfcn(t, x, u, params):
        x = np.array(x, dtype=np.float64)
        xp, ubuf = x[:nx], x[nx:]
        ua = eng.actuator(ubuf, _sample(t, Ts), delay, float(u[0])) if delay else float(u[0])
        eng.plant_sample(float(t), xp, ua, p, pn, don, dc, Ts, nsub)
        bad = np.flatnonzero(~np.isfinite(xp))
        if bad.size:
            raise SimulationDiverged("plant", float(t) + Ts, f"plant state {plant.state_names[bad[0]]}")
        check_state("plant", float(t) + Ts, xp, bounds, plant.state_names)  # a finite blow-up too
        return x

    def outfcn(t, x, u, params):
        y = np.empty(nx)
        k = _sample(t, Ts)
        eng.measure(np.ascontiguousarray(x[:nx], dtype=np.float64), sensor, k if noisy else 0, y)
        return y

    ys, u = plant_signals(plant)  # the plant's names, made identifiers (dobtsmc.export.names)
    names = [x.name for x in ys]
    states = names + ([f"u_delayed{j}" for j in range(delay + 1)] if delay else [])
    sys = ct.nlsys(updfcn, outfcn, inputs=[u.name], outputs=names, states=states, dt=Ts, name=name)
    return sys, np.concatenate([scenario.x0, np.zeros(delay + 1 if delay else 0)])


def _sample(t: float, Ts: float) -> int:
    """The sample index ``k`` of ``t = k Ts`` (python-control passes ``t``)."""
    return int(round(float(t) / Ts))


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

    ys, u = plant_signals(scenario.plant)
    return ct.nlsys(None, outfcn, inputs=[x.name for x in ys] + [u.name], outputs=[ACCEL], dt=scenario.dt, name=name)


def closed_loop(scenario, controller: str = "dobtsmc", *, y0=None) -> tuple:
    """Plant and controller interconnected by signal name, and the joint initial state.

    With ``sign = "exact"`` the loop also holds :func:`accel_iosys` (stateless).
    Outputs: the plant's measured physical states, then the control (by the plant's names); no external input
    but, with a steps reference, the command ``r`` (pass the command per sample as ``U``), and with
    ``reference.source = "input"`` the reference ``r, r_d1, ..., r_d<n>`` (one row of ``U`` each; an expression or
    table reference is otherwise computed from ``t``).  The state
    is the plant's (with ``sim.delay``, then the controls in flight), then the controller's.  Run it with
    ``control.input_output_response(sys, np.arange(scenario.nsteps + 1) * scenario.dt, 0, x0)``.
    """
    ct = _control()
    exact = scenario.spec(controller).sign == "exact"
    if exact and (np.any(scenario.noise_std > 0) or np.any(np.asarray(scenario.quantum) > 0)):
        raise ConfigError(
            "controller.sign",
            "exact",
            "with noise.level or noise.quantum set has no python-control loop (accel would be taken at the "
            "measured state; the simulator takes the true one): use 'remark3' or 'observer'",
        )
    csys, cx0 = controller_iosys(scenario, controller, y0=y0)
    psys, px0 = plant_iosys(scenario, controller=controller)
    parts = [psys, csys] + ([accel_iosys(scenario, controller=controller)] if exact else [])
    ys, u = plant_signals(scenario.plant)
    outputs = [x.name for x in ys] + [u.name]
    inputs = ["r"] if scenario.spec(controller).prefilter else []  # a steps reference: the command comes in
    inputs += [x.name for x in signals(scenario, controller).ref]  # the reference as an input: r..r^(n)
    sys = ct.interconnect(parts, inputs=inputs, outputs=outputs, name=f"{controller}_loop")
    return sys, np.concatenate([px0, cx0])
