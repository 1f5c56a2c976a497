"""C in the loop: the exported ``P.c`` as a shared library driving the simulator's true plant.

:func:`run_c_in_loop` compiles ``DIR/P.c`` (``gcc -std=c99 -O2 -fPIC -shared``), loads it
with :mod:`ctypes` and runs the sampled-data loop of :func:`dobtsmc.simulate` with
``sim.observer = "discrete"``, the exported step in place of the Python kernel:

* at ``t_k = k Ts``: ``y_k`` = the loop's own measurement (:func:`dobtsmc.sim.loop.measure`:
  the true physical state + the scenario's noise of sample ``k``, at the resolution
  ``noise.quantum``), converted to ``P_real_t`` (``double`` or ``float``, read from ``P.h``)
  as a C caller would;
* ``u_k = P_step(y_k)`` (after ``P_init(y_0)``), widened to double; with a steps reference
  ``P_set_command(c_k)`` first, ``c_k`` the simulator's command of the sample
  (:func:`dobtsmc.sim.engine.commands`); with the reference as an input ``P_step(y_k, ref_k)``, ``ref_k`` the
  reference the simulator uses at ``t_k`` (:func:`dobtsmc.sim.engine.reference_at`); an expression reference
  the C otherwise computes itself;
* the true plant over ``[t_k, t_k + Ts)`` under the held ``u_{k - delay}`` (``sim.delay``, the
  loop's :func:`dobtsmc.sim.loop.actuator`): the engine's own
  :func:`dobtsmc.sim.loop.plant_sample` (RK4 in ``sim.substeps`` substeps, then the limits).

With a double export this is the simulator's discrete-observer run (tests/export/test_export_loop.py
checks ``x1`` and ``u`` to 1e-12); with a single export it measures what float32 costs the
closed loop.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import tempfile

import numpy as np

from ..errors import ConfigError, SimulationDiverged
from ..sim.codegen import load_engine
from ..sim.divergence import check_state, state_bounds
from ..sim.engine import commands, reference_at, sensor_arrays, switch_on_times
from .compiler import compile_shared, find_compiler

__all__ = ["REAL_TYPES", "read_header", "load_library", "run_c_in_loop"]

REAL_TYPES = {"double": ctypes.c_double, "float": ctypes.c_float}


def read_header(export_dir: str, prefix: str = "dobtsmc") -> dict:
    """``{"real": "double"|"float", "s_size": int, "ny": int, "ts": float, "command": bool, "nref": int,
    "p_size": int}`` from ``DIR/P.h`` (``command``: a steps reference's command input, ``P_set_command``; ``nref``:
    ``P_NREF``, the reference as an input, 0 without; ``p_size``: the state's parameter vector, 0 without one)."""
    path = os.path.join(export_dir, f"{prefix}.h")
    try:
        with open(path) as fh:
            text = fh.read()
    except OSError as exc:
        raise ConfigError("export_dir", path, f"cannot be read ({exc.strerror}): run dobtsmc export first") from None
    P = re.escape(prefix)
    found = {
        "real": re.search(rf"typedef\s+(double|float)\s+{P}_real_t\s*;", text),
        "s_size": re.search(rf"{P}_real_t\s+s\[(\d+)\]\s*;", text),
        "ny": re.search(rf"#define\s+{P}_NY\s+(\d+)", text),
        "ts": re.search(rf"#define\s+{P}_TS\s+([0-9.eE+-]+)f?", text),
    }
    missing = [k for k, m in found.items() if m is None]
    if missing:
        raise ConfigError(
            "export_dir", path, f"is not a dobtsmc export header with prefix {prefix!r} (no {', '.join(missing)})"
        )
    return {
        "real": found["real"].group(1),
        "s_size": int(found["s_size"].group(1)),
        "ny": int(found["ny"].group(1)),
        "ts": float(found["ts"].group(1)),
        "command": re.search(rf"#define\s+{P}_HAS_COMMAND\s+1\b", text) is not None,
        "nref": int(m.group(1)) if (m := re.search(rf"#define\s+{P}_NREF\s+(\d+)", text)) else 0,
        "p_size": int(m.group(1)) if (m := re.search(rf"{P}_real_t\s+p\[(\d+)\]\s*;", text)) else 0,
    }


def load_library(export_dir: str, prefix: str, work: str, cc: str = "gcc") -> ctypes.CDLL:
    """``DIR/P.c`` compiled into ``work`` as a shared library (:func:`~dobtsmc.export.compiler.compile_shared`)
    and loaded."""
    if find_compiler(cc) is None:
        raise ConfigError("cc", cc, "a C compiler is needed to run the exported C in the loop")
    src = os.path.join(export_dir, f"{prefix}.c")
    lib = compile_shared(cc, [src], os.path.join(work, f"lib{prefix}.so"), export_dir, f"compiling {prefix}.c")
    return ctypes.CDLL(lib)


def _bind(lib: ctypes.CDLL, prefix: str, real, hd: dict) -> tuple:
    """``(state struct class, P_init, P_step, P_set_command or None)`` with their ctypes signatures (``hd``:
    :func:`read_header`'s; with the reference as an input ``P_init`` and ``P_step`` take ``ref`` last)."""
    command = hd["command"]
    fields = [("s", real * hd["s_size"]), ("k", ctypes.c_int64)] + ([("cmd", real)] if command else [])
    fields += [("p", real * hd["p_size"])] if hd["p_size"] else []

    class State(ctypes.Structure):
        _fields_ = fields

    init, step = getattr(lib, f"{prefix}_init"), getattr(lib, f"{prefix}_step")
    ref = [ctypes.POINTER(real)] if hd["nref"] else []
    init.argtypes = [ctypes.POINTER(State), ctypes.POINTER(real), *ref]
    init.restype = None
    step.argtypes = [ctypes.POINTER(State), ctypes.POINTER(real), *ref]
    step.restype = real
    set_command = None
    if command:
        set_command = getattr(lib, f"{prefix}_set_command")
        set_command.argtypes = [ctypes.POINTER(State), real]
        set_command.restype = None
    return State, init, step, set_command


def run_c_in_loop(scenario, controller: str, export_dir: str, prefix: str = "dobtsmc") -> dict:
    """Closed loop of the exported C controller (``DIR/P.c``) and the scenario's true plant.

    Parameters
    ----------
    scenario : Scenario
        The true plant, disturbances, noise, ``sim.t_end``, ``sim.dt`` (must equal the export's ``P_TS``), ``sim.substeps``.
    controller, export_dir, prefix
        The controller the export holds (names the run and its errors), the export folder and its prefix.

    Returns
    -------
    dict
        ``t`` (nsteps + 1), ``x`` (the true physical states, nsteps + 1 by nphys), ``x1``
        (the true canonical x1), ``u`` (as returned by ``P_step``, widened to double),
        ``real`` (``"double"`` or ``"float"``), ``state`` (the C state ``s[]`` after the
        last step, widened to double; layout of :mod:`dobtsmc.controllers.layout`).

    Raises
    ------
    ConfigError
        If the export does not fit the scenario (``P_NY``, ``P_TS``) or cannot be built.
    SimulationDiverged
        At the first non-finite ``u`` or plant state.
    """
    hd = read_header(export_dir, prefix)
    plant = scenario.plant
    read = scenario.spec(controller).read_signals(plant.state_names)
    if hd["ny"] != len(read):
        raise ConfigError(
            "export_dir", export_dir, f"{prefix}_NY = {hd['ny']}, the scenario's {controller} reads {len(read)} signals"
        )
    if abs(hd["ts"] - scenario.dt) > 1e-6 * scenario.dt:
        raise ConfigError("sim.dt", scenario.dt, f"must equal the export's {prefix}_TS = {hd['ts']!r}")
    steps = scenario.spec(controller).prefilter
    if hd["command"] != steps:
        raise ConfigError(
            "export_dir",
            export_dir,
            f"{prefix}.h {'has' if hd['command'] else 'has no'} step-command input ({prefix}_set_command), "
            f"the scenario {'has' if steps else 'has no'} reference.steps: export this scenario",
        )
    external = scenario.sections.reference.external
    if bool(hd["nref"]) != external:
        raise ConfigError(
            "export_dir",
            export_dir,
            f"{prefix}.h {'takes' if hd['nref'] else 'does not take'} the reference as an input ({prefix}_NREF), "
            f"the scenario's reference.source is {scenario.sections.reference.source!r}: export this scenario",
        )
    real = REAL_TYPES[hd["real"]]
    work = tempfile.mkdtemp(prefix="dobtsmc-cloop-")
    try:
        lib = load_library(export_dir, prefix, work)
        State, c_init, c_step, c_cmd = _bind(lib, prefix, real, hd)
        out = _loop(scenario, controller, State, c_init, (c_step, c_cmd), real)
    finally:
        shutil.rmtree(work, ignore_errors=True)  # the loaded library stays mapped
    out["real"] = hd["real"]
    return out


def _loop(scenario, controller: str, State, c_init, c_steps, real) -> dict:
    """The sample loop of :func:`run_c_in_loop` (the engine's order: measure, control, delay, hold);
    ``c_steps = (P_step, P_set_command or None)``: with a steps reference the command of each sample
    (:func:`dobtsmc.sim.engine.commands`, as the simulator's) is set before the step."""
    c_step, c_cmd = c_steps
    cmds = commands(scenario, scenario.spec(controller))
    external = scenario.sections.reference.external
    nref = scenario.plant.n + 1
    ref = (real * nref)() if external else None
    plant = scenario.plant
    eng, dc = load_engine(scenario, scenario.spec(controller).layout)
    arr = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    p, pn, don = arr(scenario.p), arr(scenario.pn), arr(switch_on_times(scenario))
    Ts, nsub, n = float(scenario.dt), scenario.sections.sim.substeps, scenario.nsteps
    delay = scenario.sections.sim.delay
    sensor = sensor_arrays(scenario)
    noisy = sensor[0].shape[0] > 1
    nx = plant.nphys
    xs, x1, u = np.empty((n + 1, nx)), np.empty(n + 1), np.empty(n + 1)
    xc, ym, ubuf = np.zeros(plant.n), np.zeros(nx), np.zeros(delay + 1)
    xp = arr(scenario.x0).copy()
    bounds = state_bounds(scenario)  # a finite blow-up is divergence too (docs/engine.md)
    read = scenario.spec(controller).read_signals(plant.state_names)  # what P_step takes: the measured signals
    y = (real * len(read))()
    state = State()
    for k in range(n + 1):
        t = k * Ts
        xs[k] = xp
        eng.plant_canonical(xp, pn, xc)
        x1[k] = xc[0]
        eng.measure(xp, sensor, k if noisy else 0, ym)  # the loop's own sensor model (noise, resolution)
        for j, i in enumerate(read):
            y[j] = ym[i]
        args = (y,)
        if external:  # the reference the simulator uses at t_k, passed in (reference_at)
            ref[:nref] = [float(v) for v in reference_at(scenario, t)]
            args = (y, ref)
        if k == 0:
            c_init(ctypes.byref(state), *args)
        if c_cmd is not None:
            c_cmd(ctypes.byref(state), float(cmds[k]))
        u[k] = uk = float(c_step(ctypes.byref(state), *args))
        if not np.isfinite(uk):
            raise SimulationDiverged(controller, t, "u (exported C in the loop)")
        if k == n:
            break
        eng.plant_sample(t, xp, eng.actuator(ubuf, k, delay, uk), p, pn, don, dc, Ts, nsub)  # sim.delay
        if not np.all(np.isfinite(xp)):
            raise SimulationDiverged(controller, t + Ts, "plant state (exported C in the loop)")
        check_state(controller, t + Ts, xp, bounds, plant.state_names, " (exported C in the loop)")
    return {"t": np.arange(n + 1) * Ts, "x": xs, "x1": x1, "u": u, "state": np.array(state.s[:], dtype=np.float64)}
