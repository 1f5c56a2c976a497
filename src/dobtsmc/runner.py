"""Run scenarios to result folders (what ``dobtsmc simulate`` does)."""

from __future__ import annotations

import json
import os
import threading
from concurrent.futures import ThreadPoolExecutor

from .analysis.metrics import compute_metrics, event_metrics, explain_metrics
from .controllers.spec import CONTROLLERS
from .errors import ConfigError, SimulationDiverged
from .expr import value_at
from .outdir import OutputFolder
from .scenario import check_memory, load_scenario, portable_data, suggest
from .scenario import overrides  # noqa: F401 (the written scenario's differences: importable here too)
from .sim.engine import simulate
from .sim.result import SimulationResult  # noqa: F401 (the annotation of run_or_partial)

__all__ = [
    "FORMATS",
    "SUFFIX",
    "COMPILE_NOTE_AFTER_S",
    "engine_is_cached",
    "HUGE",
    "infinite_disturbance",
    "run_controllers",
    "write_results",
    "run_metrics",
    "simulate_to_folder",
]

FORMATS = ("parquet", "csv", "netcdf", "none")
SUFFIX = {"parquet": "parquet", "csv": "csv", "netcdf": "nc"}
COMPILE_NOTE_AFTER_S = 1.5  # say "compiling" if the first run takes longer than this


def engine_is_cached(scenario, controller: str | None = None) -> "bool | None":
    """``True`` if the compiled engine of this scenario's controller (default: its first) is in numba's cache,
    ``False`` if the first run compiles it, ``None`` if that cannot be told (then the CLI says so only if the
    run takes long)."""
    try:
        from .sim.codegen import load_engine

        spec = scenario.spec(controller or scenario.controllers[0])
        eng, _ = load_engine(scenario, spec.layout)
        if eng.run.signatures:
            return True
        return os.path.exists(eng.run._cache._cache_file._index_path)  # numba internals: only for the message
    except Exception:
        return None


def run_or_partial(scenario, name, cancel=None) -> "SimulationResult":
    """One controller's run as a result whatever its status (:mod:`dobtsmc.status`): a run that diverged (or
    became singular) is its partial record, ``result.status`` says which; every other error propagates."""
    try:
        return _simulate(scenario, name, cancel)
    except SimulationDiverged as exc:
        if getattr(exc, "result", None) is None:  # (a divergence outside the engine's loop: nothing recorded)
            raise
        return exc.result


def _first_run(scenario, name, log):
    """The first simulation of a scenario's controller structure (it may compile the engine): announced."""
    timer = None
    if log is not None:
        what = scenario.plant.file or scenario.plant.model_id
        note = (
            f"compiling the engine for {what} (first run of this plant and controller structure, or the first "
            "with disturbance expressions of another structure than the built-in ones: about 20 s; cached "
            "afterwards)"
        )
        cached = engine_is_cached(scenario, name)
        if cached is False:
            log(note)
        elif cached is None:
            timer = threading.Timer(COMPILE_NOTE_AFTER_S, log, args=(note.replace("compiling", "probably compiling"),))
            timer.daemon = True
            timer.start()
    try:
        return run_or_partial(scenario, name)  # a compile error is one ConfigError (sim.engine.simulate)
    finally:
        if timer is not None:
            timer.cancel()


def _simulate(scenario, name, cancel=None):
    """``simulate`` with a division by zero inside the compiled run (numba raises it) in one line, and a
    divergence caused by a disturbance that is itself infinite named as such."""
    try:
        return simulate(scenario, name, cancel=cancel)
    except SimulationDiverged as exc:
        cause = None if "caused by" in exc.signal else infinite_disturbance(scenario, exc.t)
        if cause is None:  # the engine names a disturbance that made a NaN itself
            raise
        named = SimulationDiverged(
            exc.controller, exc.t, f"{exc.signal}, caused by {cause}", value=exc.value, bound=exc.bound
        )
        partial = getattr(exc, "result", None)
        if partial is not None:  # the record up to where it stopped, its reason the named one
            partial.meta["status_reason"] = named.reason
            named.result = partial
        raise named from None
    except ZeroDivisionError:
        where = {f"disturbance.{k}": v for k, v in scenario.expressions.items() if "/" in v or "%" in v or "**" in v}
        if scenario.plant.file:
            where["plant.file"] = scenario.plant.file
        key, value = next(iter(where.items())) if len(where) == 1 else ("disturbance", where or scenario.expressions)
        raise ConfigError(
            key,
            value,
            f"{name}: divided by zero during the run (a denominator reached 0); "
            "guard it, e.g. 1/(t - 1) -> 1/max(abs(t - 1), 1e-9)",
        ) from None


HUGE = 1e100  # a disturbance this large makes any state overflow within a step


def infinite_disturbance(scenario, t: float) -> "str | None":
    """``"disturbance.d2 = '...', which is inf at t = ..."`` for a switched-on disturbance of ``t`` alone
    that is not finite (or beyond :data:`HUGE`) at ``t`` or one sample before, else ``None``."""
    import math

    for (name, text), on in zip(scenario.expressions.items(), scenario.switch_on):
        for tt in (t, t - scenario.dt):
            if tt < on:
                continue
            v = value_at(text, tt)
            if v is not None and not (math.isfinite(v) and abs(v) < HUGE):
                return f"disturbance.{name} = {text!r}, which is {v:.3g} at t = {tt:.6g} s"
    return None


def run_controllers(scenario, controllers=None, *, threads: int = 3, log=None) -> dict:
    """Simulate several controllers of one scenario (threads: the compiled loop releases the GIL).

    Returns a dict ``{controller: SimulationResult}`` in the requested order, whatever each run's status
    (``result.status``, :mod:`dobtsmc.status`): a controller that diverged is its partial record and the others
    run on.  ``log`` (e.g. ``print``) is told when the first run compiles.
    """
    names = list(controllers or scenario.controllers)
    for c in names:
        if c not in CONTROLLERS:
            raise ConfigError("--controller", c, f"must be one of {', '.join(CONTROLLERS)}{suggest(c, CONTROLLERS)}")
    check_memory(scenario, runs=len(names))  # every result is held until written
    # each controller structure (a per-controller feedback override gives a run two: controller.feedback =
    # "output" with [controller.esosmc] on "state") compiles in the main thread, where Ctrl-C stops it at
    # once, before fanning out; cached, every run goes to the threads (numba loads the code once, under its
    # compiler lock) and the loading overlaps the other runs
    kernels = {}
    for c in names:
        kernels.setdefault(scenario.spec(c).layout.python_constants(), c)
    cached = threads > 1 and all(engine_is_cached(scenario, c) is True for c in kernels.values())
    done = {} if cached else {c: _first_run(scenario, c, log) for c in kernels.values()}
    rest = [c for c in names if c not in done]
    if len(rest) > 1 and threads > 1:
        cancel = threading.Event()  # Ctrl-C reaches the main thread only: it stops the others
        with ThreadPoolExecutor(min(threads, len(rest))) as ex:
            try:
                results = list(ex.map(lambda c: run_or_partial(scenario, c, cancel), rest))
            except BaseException:
                cancel.set()
                raise
    else:
        results = [run_or_partial(scenario, c) for c in rest]
    done.update(zip(rest, results))
    return {c: done[c] for c in names}


# ----------------------------------------------------------------------------- writing
def write_results(
    results: dict, scenario, folder: OutputFolder, *, fmt: str = "parquet", plots: bool = True, plotter=None
) -> dict:
    """Time series, ``metrics.json``, ``scenario.toml`` and plots into ``folder`` (an OutputFolder).

    ``fmt``: ``"parquet"`` (default), ``"csv"``, ``"netcdf"`` or ``"none"`` (no time series).
    ``metrics.json`` holds, per controller, the metrics and ``notes`` (why a metric is NaN).
    ``plotter``: a :class:`~dobtsmc.plotting.PlotProcess` to draw in (else drawn here).
    """
    if fmt not in FORMATS:
        raise ConfigError("--format", fmt, f"must be one of {', '.join(FORMATS)}")

    def write_series(item):
        name, res = item
        path = folder.path(f"{name}.{SUFFIX[fmt]}")
        {"parquet": res.to_parquet, "csv": res.to_csv, "netcdf": res.to_netcdf}[fmt](path)

    import tomli_w

    wait_plot = None
    if plots and plotter is not None:  # the helper process draws while we write
        wait_plot = plotter.draw(results, folder.tmp)
    with ThreadPoolExecutor(2) as ex:  # pyarrow writes without the GIL while we compute the metrics and plot
        futs = [ex.submit(write_series, item) for item in results.items()] if fmt != "none" else []
        metrics = {name: run_metrics(res) for name, res in results.items()}
        with open(folder.path("metrics.json"), "w") as fh:
            json.dump(metrics, fh, indent=2)
        with open(folder.path("scenario.toml"), "w") as fh:
            fh.write(tomli_w.dumps(portable_data(scenario.data, folder.out)))
        if plots and plotter is None:
            from .plotting import comparison_plots

            comparison_plots(results, folder.tmp)
        for f in futs:
            f.result()
    if wait_plot is not None:
        wait_plot()
    if plots:  # with a reference: x1 and r together, |e1| zoomed (docs/tracking.md)
        from .plotting.tracking import tracking_plot

        tracking_plot(results, folder.tmp)
    return metrics


def run_metrics(res) -> dict:
    """The metrics of one run as ``metrics.json`` holds them: the metrics, ``events`` (the disturbance
    responses, :func:`~dobtsmc.analysis.metrics.event_metrics`, when a disturbance switches on during the
    run), ``notes``, ``units`` (from the metric table, :mod:`dobtsmc.analysis.metric_table`) and ``signals``."""
    from .analysis.metric_table import context_of, json_units

    head = {"status": res.status} | ({"status_reason": res.status_reason} if res.status_reason else {})
    try:
        m = compute_metrics(res)
        events = event_metrics(res)
    except (ValueError, IndexError, ArithmeticError) as exc:  # a partial record too short for a metric
        if res.status == "ok":
            raise
        return head | {"notes": [f"no metrics: the record stops at t = {_end(res)} s ({type(exc).__name__})"]}
    if events:
        m["events"] = events
    m["notes"] = explain_metrics(res, m)
    if res.status != "ok":  # a partial record: its metrics cover the run up to where it stopped
        m["notes"].insert(0, f"{res.status}: {res.status_reason}")
    units, labels = res.units, res.labels
    m["units"] = json_units(m, context_of(res))
    m["signals"] = {k: {"name": labels[k], "unit": units[k]} for k in res.names if k[:1] == "x" or k == "u"}
    return head | m


def _end(res) -> str:
    return f"{float(res.t[-1]):.6g}" if res.t.size else "0 (nothing recorded)"


def _preload_parquet():
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:  # pragma: no cover - reported where it is used
        pass


def _size(n):
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0


def simulate_to_folder(
    source,
    *,
    controllers=None,
    sets=(),
    out="results",
    fmt: str = "parquet",
    plots: bool = True,
    overwrite: bool = False,
    log=None,
    report: "bool | str" = True,
) -> dict:
    """Load a scenario, simulate, and write everything to ``out``.

    Parameters
    ----------
    source : str or path
        Built-in scenario name or TOML file.
    controllers : list of str, optional
        Default: the scenario's ``controller.run``.
    sets : list of "KEY=VALUE"
    out : path
        Output folder: new or empty; a previous result folder only with ``overwrite``
        (see :mod:`dobtsmc.outdir`).  Checked before anything runs.
    fmt : {"parquet", "csv", "netcdf", "none"}
    plots : bool
    overwrite : bool
    log : callable, optional
        Receives one-line progress and result messages (the CLI passes ``print``).
    report : bool or "full"
        ``report.html`` (:mod:`dobtsmc.plotting.html.run`) within its file budget, or at full rate; ``False``: none.

    Returns
    -------
    dict
        The metrics, ``{controller: {...}}``.
    """
    if fmt not in FORMATS:
        raise ConfigError("--format", fmt, f"must be one of {', '.join(FORMATS)}")
    scenario = load_scenario(source, sets)
    if fmt == "parquet":  # import pyarrow (~0.2 s) while the compiled loops, which release the GIL, run
        threading.Thread(target=_preload_parquet, daemon=True).start()
    plotter = None
    try:
        with OutputFolder(out, "simulate", overwrite=overwrite) as folder:  # checked (and reserved) before simulating
            if plots:  # matplotlib is imported (and the figure drawn) in a helper process, on another core
                from .plotting import PlotProcess

                plotter = PlotProcess()
            results = run_controllers(scenario, controllers, log=log)
            metrics = write_results(results, scenario, folder, fmt=fmt, plots=plots, plotter=plotter)
            if report:  # skipped with a note (log) without Bokeh
                _report(results, metrics, folder.path("report.html"), full_rate=report == "full", log=log)
            files = folder.files()
    finally:
        if plotter is not None:
            plotter.close()
    if log:
        _log_summary(log, metrics, folder.out, files)
    return metrics


def _report(results: dict, metrics: dict, path: str, **kw) -> None:
    from .plotting.html.run import run_report  # imported here: Bokeh only when a report is written

    run_report(results, metrics, path, **kw)


def _unit_text(unit, dimensionless=""):
    return dimensionless if unit in ("1", "s-1") else f" {unit}"


def _log_summary(log, metrics: dict, out: str, files: list) -> None:
    """One line per controller (and its notes), then what was written."""
    for name, m in metrics.items():
        if "u_tv_per_s" not in m:  # a run that stopped before any metric could be computed
            log(f"{name:8s} {m['status'].upper()}: {m.get('status_reason', '')}")
            for note in m["notes"]:
                log(f"  note ({name}): {note}")
            continue
        u = m.get("units", {})
        x1 = m.get("signals", {}).get("x1", {}).get("name", "x1")
        x1 = "x1" if x1 == "x1" else f"x1 ({x1})"
        sig, settle = ("e1", "e1_settle_time_s") if "e1_band" in m else (x1, "settle_time_s")  # a reference: e1
        band = m[f"{sig}_band"] if sig == "e1" else m["x1_band"]
        log(
            f"{name:8s} settle {m[settle]:.4g} s  {sig} in [{band[0]:.3g}, {band[1]:.3g}]"
            f"{_unit_text(u.get('x1_band', '1'))}  u_tv {m['u_tv_per_s']:.3g}{_unit_text(u.get('u_tv_per_s', 's-1'), '/s')}"
            + ("" if m["status"] == "ok" else f"  {m['status'].upper()}")
        )
        for note in m["notes"]:
            log(f"  note ({name}): {note}")
    total = sum(s for _, s in files)
    log(f"wrote {out} ({_size(total)}): " + ", ".join(f"{n} {_size(s)}" for n, s in files))
