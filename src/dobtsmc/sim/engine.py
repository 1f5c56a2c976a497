"""The sampled-data engine: one entry point, :func:`simulate`.

Discretisation (see docs/engine.md):

* the controller is sampled every ``Ts = sim.dt``; its output is held (zero-order hold);
* the plant is integrated by classical RK4 with ``sim.substeps`` steps per sample;
* ``sim.observer = "continuous"`` (default) integrates the observer and the
  Remark-3 integral together with the plant in the same RK4 stages (as a continuous
  Simulink block under ODE4), fed by the held noisy measurement; ``"discrete"``
  updates them at the samples by forward Euler, exactly as
  :func:`dobtsmc.controllers.core.step` (the embedded form, the step API and the C export) does;
* the switching filter ``u_n' + T u_n = v`` is discretised exactly for a held ``v``;
* measurement noise is Gaussian, drawn up front from ``numpy.random.default_rng(noise.seed)``
  and held over each sample, so a seed gives the same numbers everywhere.
"""

from __future__ import annotations

import numpy as np

from ..controllers.signals import record_signals
from ..errors import ConfigError, SimulationDiverged, SimulationSingular
from ..status import of_error, tracking_bound, tracking_status
from ..expr import value_at
from ..plants.user import explain_compile_error, explain_runtime_error
from .codegen import load_engine
from .divergence import Watch, disturbance_cause, state_bounds
from .plan import RunPlan, run_plan, step_commands
from .result import SimulationResult

__all__ = [
    "signal_names",
    "record_arrays",
    "sensor_arrays",
    "measurements",
    "make_noise",
    "simulate",
    "run",
    "run_reduced",
    "simulate_reduced",
    "Pieces",
    "nonfinite",
    "CHUNK_SUBSTEPS",
    "run_in_chunks",
    "plant_failure",
    "locate_failure",
    "initial_state",
    "checked_noise",
    "commands",
    "switch_on_times",
    "reference_at",
    "fill_post_columns",
]


def signal_names(scenario, spec) -> list:
    """Names of the recorded signals (after ``t``), in column order (:func:`~dobtsmc.controllers.signals.record_signals`)."""
    return [sig.name for sig in record_signals(scenario.plant, spec)[1:]]


def record_arrays(scenario, spec, rows: int, every: int) -> tuple:
    """The loop's ``record = (rec, every, slots, hats, bounds)``: an empty record of ``rows`` rows, one column per
    :func:`~dobtsmc.controllers.signals.record_signals` row, the slots of ``s`` and ``w`` it reads and the
    divergence bound of each plant state (:func:`dobtsmc.sim.divergence.state_bounds`)."""
    columns = record_signals(scenario.plant, spec)
    slots, hats = (np.array([sig.slot for sig in columns if sig.array == a], dtype=np.int64) for a in ("s", "w"))
    return np.empty((rows, len(columns))), every, slots, hats, state_bounds(scenario)


def sensor_arrays(scenario, noise: np.ndarray | None = None) -> tuple:
    """The loop's ``sensor = (noise, quant)``: the noise per sample (default :func:`make_noise`; one row of
    zeros for none) and the resolution of each measured signal (``noise.quantum``).  ``scenario``: a
    :class:`~dobtsmc.scenario.Scenario` or a :class:`~dobtsmc.sim.plan.RunPlan`."""
    noise = make_noise(scenario) if noise is None else noise
    return np.ascontiguousarray(noise, dtype=np.float64), np.ascontiguousarray(scenario.quantum, dtype=np.float64)


def measurements(eng, sensor: tuple, xs: np.ndarray) -> np.ndarray:
    """What the sensors report at samples ``0..len(xs) - 1`` of true physical states ``xs``: the loop's own
    measurement (:func:`dobtsmc.sim.loop.measure`: noise of the sample, then the resolution)."""
    xs = np.ascontiguousarray(xs, dtype=np.float64)
    ys = np.empty_like(xs)
    noisy = sensor[0].shape[0] > 1
    for k in range(xs.shape[0]):  # the compiled function the loop inlines, called per sample
        eng.measure(xs[k], sensor, k if noisy else 0, ys[k])
    return ys


def make_noise(scenario, nsteps=None) -> np.ndarray:
    """The measurement-noise array ``(nsteps + 1, nphys)`` for a scenario's (or a run plan's) seed."""
    nsteps = scenario.nsteps if nsteps is None else nsteps
    std = scenario.noise_std
    if not np.any(std > 0):
        return np.zeros((1, std.size))  # no noise: one row of zeros stands for every sample
    rng = np.random.default_rng(scenario.sections.noise.seed)
    return rng.standard_normal((nsteps + 1, std.size)) * std


def simulate(
    scenario, controller: str = "dobtsmc", *, observer: str | None = None, noise: np.ndarray | None = None, cancel=None
) -> SimulationResult:
    """Simulate one controller on a scenario.

    Parameters
    ----------
    scenario : Scenario
        From :func:`dobtsmc.load_scenario`.
    controller : {"tsmc", "esosmc", "dobtsmc"}
    observer : {"continuous", "discrete"}, optional
        Overrides ``sim.observer``.
    noise : ndarray, optional
        Measurement noise ``(nsteps + 1, nphys)``; default from ``noise.*``.
    cancel : threading.Event, optional
        Checked between pieces of the run (:data:`CHUNK_SUBSTEPS`): once set, the run stops
        and raises :class:`KeyboardInterrupt` (what a sweep's or the CLI's other threads use).

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationDiverged
        If a state, the control or an observer state becomes NaN or infinite, or a plant
        state leaves its bound (:mod:`dobtsmc.sim.divergence`).
    ConfigError
        For a bad option, or a user plant that numba cannot compile (naming the file, the
        line and what numba could not type).
    KeyboardInterrupt
        On Ctrl-C (within a fraction of a second: the compiled loop runs in pieces and
        Python sees the signal between them) or when ``cancel`` is set.
    """
    if not hasattr(scenario, "spec"):  # a name or a dict: one line, not an AttributeError from inside
        raise ConfigError("scenario", scenario, "must be a Scenario: simulate(load_scenario(...), ...)")
    return _explained(scenario, lambda: run(run_plan(scenario, controller, observer), noise, cancel))


def simulate_reduced(scenario, controller: str, reduction) -> "np.ndarray | None":
    """:func:`simulate` keeping no series: ``reduction(plan)`` gives the run's ``(ops, opf, prm, acc)``
    (:func:`run_reduced`; ``None``: the run is not one to reduce, and ``None`` is returned), else ``acc``
    after the run."""
    plan = run_plan(scenario, controller)  # everything the run reads, resolved once
    red = reduction(plan)
    return None if red is None else _explained(scenario, lambda: run_reduced(plan, red))


def _explained(scenario, call):
    try:
        return call()
    except Exception as exc:  # numba failing to compile a user's plant: one line naming its file and line
        err = explain_compile_error(exc, scenario.plant)
        if err is None:
            raise
        raise err from None


def run(plan: RunPlan, noise: np.ndarray | None = None, cancel=None) -> SimulationResult:
    """One run of a :class:`~dobtsmc.sim.plan.RunPlan` (what :func:`simulate` does after planning)."""
    return finished(plan, _loop(plan, noise, cancel, plan.rows, None))


def run_reduced(plan: RunPlan, reduction: tuple, noise: np.ndarray | None = None, cancel=None) -> np.ndarray:
    """One run of ``plan`` that keeps no series: each piece of the loop's record is reduced as the run goes
    (:func:`dobtsmc.sim.reduce.reduce_rows`; ``reduction = (ops, opf, prm, acc)``) and its rows are reused by
    the next piece, so the record is one piece long, whatever the run's length.  Returns ``acc``.  The same
    samples, checks and failures as :func:`run` (the divergence check reads each piece before it is reduced)."""
    piece = max(1, CHUNK_SUBSTEPS // plan.substeps) // plan.every + 3  # a piece's rows and the one carried over
    _loop(plan, noise, cancel, min(plan.rows, piece), Pieces(*reduction))
    return reduction[3]


class Pieces:
    """Reduces the rows a piece of the loop recorded and starts the next piece at row 1, over the piece's
    last row (kept in row 0: the last recorded state, which a non-finite run's message reads)."""

    def __init__(self, ops, opf, prm, acc) -> None:
        from .reduce import reduce_rows

        self.reduce, self.args, self.start = reduce_rows, (ops, opf, prm, acc), 0

    def __call__(self, rec: np.ndarray, row: int, watch) -> int:
        """After a piece that recorded rows ``self.start .. row - 1``: the row the next piece records first."""
        if row > self.start:
            self.reduce(rec, self.start, row, *self.args)
            rec[0] = rec[row - 1]
            row = self.start = 1
            if watch is not None:
                watch.row = row
        return row


def _loop(plan: RunPlan, noise, cancel, rows: int, pieces) -> np.ndarray:
    """The compiled loop over ``plan`` into a record of ``rows`` rows (``pieces``: a :class:`Pieces` that reduces
    and reuses them); returns the record, or raises the run's failure."""
    layout = plan.spec.layout
    eng, dc = load_engine(plan, layout)
    noise = checked_noise(plan, noise)
    sensor = sensor_arrays(plan, noise)
    y0 = measurements(eng, sensor, plan.x0[None, :])[0]  # the loop's own sensor model
    s0 = initial_state(
        eng, plan.pc, plan.pn, layout, y0, reference_at(plan, 0.0)
    )  # Remark 4 from the first measurement
    record = (np.empty((rows, 1 + len(plan.names))), plan.every, plan.slots, plan.hats, plan.bounds)
    state = eng.new_state(plan.x0, s0, len(plan.on), plan.delay)
    watch = Watch(plan, record[0])  # a finite blow-up: a bound per plant state
    args = (
        (plan.p, plan.pn, plan.on, dc),
        (*sensor, plan.commands),
        plan.pc,
        (plan.dt, plan.nsteps, plan.substeps, plan.delay),
        (plan.discrete, plan.rk4_integral),
        record,
    )
    try:
        status, k, which = run_in_chunks(
            eng,
            state,
            *args,
            chunk=max(1, CHUNK_SUBSTEPS // plan.substeps),
            cancel=cancel,
            watch=watch,
            pieces=pieces,
        )
    except SimulationDiverged as exc:  # a plant state beyond its bound (divergence.Watch)
        stop_if_singular(plan, eng, record[0], watch.row)
        raise with_partial(exc, plan, record[0], watch.row) from None
    except Exception as exc:  # a user plant failing inside the compiled loop: one line naming its file, line and t
        full = (np.empty((plan.rows, record[0].shape[1])), *record[1:])  # the replay records every sample
        plant_failure(exc, eng, plan, s0, (*args[:-1], full))
        raise
    if status != 0:
        stop_if_singular(plan, eng, record[0], watch.row)
        rec = record[0]
        x = rec[watch.row - 1, 1 : 1 + plan.plant.n] if watch.row else plan.x0[: plan.plant.n]
        raise with_partial(nonfinite(plan, plan.spec, plan.controller, k, which, x), plan, rec, watch.row)
    stop_if_singular(plan, eng, record[0], watch.row)  # a physical plant that went through g = 0, came out finite
    return record[0]


def stop_if_singular(plan, eng, rec: np.ndarray, rows: int) -> None:
    """:func:`singular`'s :class:`SimulationSingular` with the partial record (``exc.result``, status singular)."""
    try:
        singular(plan, eng, rec, rows)
    except SimulationSingular as exc:
        raise with_partial(exc, plan, rec, rows) from None


def _result(plan: RunPlan, rec: np.ndarray, status: str, reason: str) -> SimulationResult:
    meta = {"observer": plan.observer, "substeps": plan.substeps, "dt": plan.dt, "status": status}
    if reason:
        meta["status_reason"] = reason
    return SimulationResult(rec, plan.names, plan.controller, plan.data, meta=meta, sections=plan.sections)


def finished(plan: RunPlan, rec: np.ndarray) -> SimulationResult:
    """The result of a run that finished: status ``ok`` or ``lost tracking`` (:func:`dobtsmc.status.tracking_status`
    of ``|e1|``, ``x1`` without a reference, against the plan's tracking bound)."""
    fill_post_columns(rec, plan.names)
    col = {name: j + 1 for j, name in enumerate(plan.names)}
    e1 = rec[:, col["e1" if "e1" in col else "x1"]]
    bound = run_tracking_bound(plan, rec, col)
    state, reason = tracking_status(rec[:, 0], e1, bound)
    return _result(plan, rec, state, reason)


def run_tracking_bound(plan: RunPlan, rec: np.ndarray, col: dict) -> float:
    """The tracking bound of a run (:func:`dobtsmc.status.tracking_bound`): from ``|e1(0)|``, the recorded
    reference's span and ``metrics.settle_band`` (or ``metrics.tracking_bound`` when it is > 0)."""
    e0 = rec[0, col["e1" if "e1" in col else "x1"]] if rec.shape[0] else 0.0
    span = float(np.ptp(rec[:, col["r"]])) if "r" in col and rec.shape[0] else 0.0
    m = plan.sections.metrics
    return tracking_bound(e0, span, m.settle_band, m.tracking_bound)


def with_partial(exc: SimulationDiverged, plan: RunPlan, rec: np.ndarray, rows: int) -> SimulationDiverged:
    """``exc`` with ``exc.result``: the record up to where the run stopped (its ``rows`` rows), status
    ``diverged`` (or ``singular``): what ``dobtsmc simulate`` writes for a run that did not finish."""
    part = rec[:rows].copy()
    fill_post_columns(part, plan.names)
    exc.result = _result(plan, part, of_error(exc), exc.reason)
    return exc


def singular(plan, eng, rec: np.ndarray, rows: int) -> None:
    """Raise :class:`SimulationSingular` for a physical plant file's run that stopped because it reached ``g = 0``
    (:func:`dobtsmc.plants.physical.model.singular_time` on the rows recorded); return otherwise."""
    if not plan.plant.derived:
        return
    from ..plants.physical.model import singular_time

    t = singular_time(plan.plant, eng, rec[: max(rows, 1)], plan.names, plan.pn)
    if t is not None:
        raise SimulationSingular(plan.controller, t) from None


def nonfinite(plan, spec, controller: str, k: int, which: int, x) -> SimulationDiverged:
    """The error for the loop's status 1 at sample ``k`` (``which``: -1 ``u``, else the state's index),
    naming the disturbance that made the NaN if one did (evaluated at the last recorded ``x``)."""
    nx = plan.plant.nphys
    if which == -1:
        sig = "u"
    elif which < nx:
        sig = f"plant state {plan.plant.state_names[which]}"
    else:
        sig = f"controller state {spec.all_state_names()[which - nx]}"
    cause = disturbance_cause(plan, k * plan.dt, x)
    return SimulationDiverged(controller, k * plan.dt, sig + (f", caused by {cause}" if cause else ""))


CHUNK_SUBSTEPS = 1 << 15  # RK4 substeps per call of the compiled loop (~10 ms): Ctrl-C acts between calls


def run_in_chunks(
    eng, state, plant, sensor, pc, timing, modes, record, *, chunk: int, cancel=None, watch=None, pieces=None
) -> tuple:
    """The compiled loop (:func:`dobtsmc.sim.loop.run`) over every sample, ``chunk`` samples per call.

    ``state`` carries the loop from one call to the next, so any ``chunk`` gives the same
    numbers bit for bit.  Between calls Python handles a pending Ctrl-C (the loop itself
    cannot), ``cancel`` is checked and ``watch(row, k, xp, status)`` (a
    :class:`~dobtsmc.sim.divergence.Watch`) sees the piece, then ``pieces(rec, row, watch)`` (a :class:`Pieces`)
    reduces it and says which row the next piece records first.  Returns ``(status, k, which)`` of :func:`run`.
    """
    nsteps = timing[1]
    k = row = 0
    while True:
        status, k, which, row = eng.run(
            state, plant, sensor, pc, timing, modes, record, k, min(k + chunk, nsteps + 1), row
        )
        if watch is not None:
            watch(row, k, state[0], status, which)
        if pieces is not None and status == 0:
            row = pieces(record[0], row, watch)
        if status != 0 or k > nsteps:
            return status, k, which
        if cancel is not None and cancel.is_set():
            raise KeyboardInterrupt("interrupted")


def plant_failure(exc, eng, plan, s0, args) -> None:
    """Raise the one-line :class:`ConfigError` for a user plant's error ``exc`` inside the compiled loop
    (replayed from the start to find the sample); return for anything else (a built-in plant's
    error, numba failing to compile: :func:`simulate` explains that)."""
    if plan.plant.file is None or plan.plant.derived or (type(exc).__module__ or "").startswith("numba"):
        return
    fresh = eng.new_state(plan.x0, s0, len(args[0][2]), int(args[3][3]))
    kf, xp = locate_failure(eng, fresh, args)
    raise explain_runtime_error(exc, plan.plant, kf, xp, plan, int(args[3][2])) from None


def locate_failure(eng, state, args) -> tuple:
    """``(k, xp)``: the sample at which the loop raises, replayed one sample per call from ``state``
    (the start of the run), and the plant state at its start; ``(None, None)`` if it does not."""
    nsteps = args[3][1]
    k = row = 0
    while k <= nsteps:
        xp = state[0].copy()
        try:
            status, k2, _, row = eng.run(state, *args, k, k + 1, row)
        except Exception:
            return k, xp
        if status != 0:
            break
        k = k2
    return None, None


def initial_state(kernel, pc: np.ndarray, pn: np.ndarray, layout, y0: np.ndarray, ref=None) -> np.ndarray:
    """The controller state at the first measurement ``y0`` (the kernel's ``init``, Remark 4);
    ``ref``: ``r, r', ..., r^(n)`` at ``t0`` (``None``: no reference)."""
    k = layout.constants()
    s0 = np.zeros(k["S_SIZE"])
    w = np.zeros(k["W_SIZE"])
    if ref is not None:
        w[k["W_REF"] : k["W_REF"] + layout.n + 1] = ref
    kernel.init(pc, pn, s0, np.ascontiguousarray(y0, dtype=np.float64), np.zeros(layout.n), w)
    return s0


def checked_noise(scenario, noise) -> np.ndarray:
    """The measurement noise of a run (``None``: the scenario's, :func:`make_noise`), its shape checked."""
    nsteps = scenario.nsteps
    if noise is None:
        noise = make_noise(scenario)
    noise = np.ascontiguousarray(noise, dtype=np.float64)
    if noise.shape not in ((nsteps + 1, scenario.plant.nphys), (1, scenario.plant.nphys)):
        raise ConfigError(
            "noise",
            noise.shape,
            f"must have shape {(nsteps + 1, scenario.plant.nphys)} (or {(1, scenario.plant.nphys)} for no noise)",
        )
    if noise.shape[0] == 1 and np.any(noise):
        raise ConfigError("noise", "one non-zero row", "a single row must be zeros (no noise)")
    return noise


def commands(scenario, spec) -> np.ndarray:
    """The prefilter's command at each sample ``t_k = k Ts`` (steps, a profile, a filtered expression; else
    one 0): the input of the controller's prefilter (:func:`dobtsmc.sim.plan.step_commands`)."""
    ref = scenario.sections.reference if spec.prefilter else None
    return step_commands(ref, scenario.nsteps, scenario.dt)


def switch_on_times(scenario) -> np.ndarray:
    """The ``on`` of the loop's expressions: the disturbances' switch-on times, then ``-inf`` for each of
    ``r..r^(n)`` (always on)."""
    return np.concatenate([scenario.switch_on, np.full(len(scenario.reference), -np.inf)])


def reference_at(scenario, t: float) -> "np.ndarray | None":
    """``r, r', ..., r^(n)`` of the scenario's (or a run plan's) reference at ``t`` (``None``: no reference, or a
    steps reference: its prefilter's state); a table's by its rule (:mod:`dobtsmc.scenario.reftable`)."""
    ref = scenario.sections.reference
    if ref.kind == "table":
        return ref.table_data.at(np.array([float(t)]))[0]
    if not scenario.reference:
        return None
    return np.array([value_at(text, t) for text in scenario.reference], dtype=np.float64)


def fill_post_columns(rec: np.ndarray, names: list) -> None:
    """The record's columns computed after the run (:data:`dobtsmc.controllers.signals.POST`): ``e1 = x1 - r``."""
    if "e1" in names:
        col = {name: j + 1 for j, name in enumerate(names)}  # names start after t
        rec[:, col["e1"]] = rec[:, col["x1"]] - rec[:, col["r"]]
