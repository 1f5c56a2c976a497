"""The run loop: check the folder, split the runs still to do into chunks, hand them to an
executor, write each finished chunk as it arrives, then the table, summary and plots."""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
import time
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ...outdir import abandon_store, open_store, record_outputs, store_lock, written_by
from . import executors
from .loading import load_study
from .model import MAX_CHUNK, Study
from .storage import combine, has_parts, prepare_folder, table_schema, write_parquet
from .summary import summarize, write_summary
from .worker import write_series

__all__ = ["SweepProgress", "TqdmProgress", "as_progress", "SweepResult", "auto_chunk", "run_study", "FLUSH_S"]

if TYPE_CHECKING:
    import pandas


class SweepProgress:
    """What a sweep reports while it runs; this base reports nothing but warnings
    (through :func:`warnings.warn`).  Pass a subclass to :func:`run_study` to show progress."""

    def start(self, total: int, initial: int, desc: str) -> None:
        """The sweep has ``total`` runs, ``initial`` of them finished already."""

    def advance(self, n: int, n_failed: int) -> None:
        """``n`` more runs finished; ``n_failed`` rows failed so far in this call."""

    def close(self) -> None:
        """The sweep ended (or was interrupted); may be called more than once."""

    def warn(self, message: str) -> None:
        """Something the user should know (e.g. duplicate rows dropped)."""
        warnings.warn(f"dobtsmc: {message}", stacklevel=2)


class TqdmProgress(SweepProgress):
    """A tqdm progress bar (rate and ETA) on ``stream`` (default: stderr)."""

    def __init__(self, stream=None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.bar = None

    def start(self, total: int, initial: int, desc: str) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(
            total=total, initial=initial, unit="run", desc=desc, file=self.stream, dynamic_ncols=True, smoothing=0.05
        )

    def advance(self, n: int, n_failed: int) -> None:
        self.bar.update(n)
        if n_failed:
            self.bar.set_postfix(failed=n_failed, refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

    def warn(self, message: str) -> None:
        print(f"dobtsmc: warning: {message}", file=self.stream)


def as_progress(progress) -> SweepProgress:
    """``True``: a :class:`TqdmProgress` on stderr; ``False``/``None``: silent; else the object itself."""
    if progress is True:
        return TqdmProgress()
    if not progress:
        return SweepProgress()
    return progress


@dataclass
class SweepResult:
    """What :func:`run_study` returns.

    Attributes
    ----------
    out : str
        The output folder.
    table : pyarrow.Table
        The tidy result table (``results.parquet``), sorted by run and controller.
    summary : list of dict
        ``summary.csv`` rows (group, metric, n_ok, n_failed, n_nan, median, worst).
    n_runs, n_ran, n_failed : int
        Study points in total, points computed by this call, failed rows.
    elapsed_s, busy_s : float
        Wall time of this call and the summed worker time of its chunks.
    """

    out: str
    table: object
    summary: list
    n_runs: int
    n_ran: int
    n_failed: int
    elapsed_s: float
    busy_s: float
    study: Study = None

    def to_pandas(self) -> "pandas.DataFrame":
        """The table as a pandas DataFrame (pandas is not a dependency: ``pip install pandas``); polars,
        a dependency, reads it with ``polars.from_arrow(res.table)``."""
        try:
            import pandas  # noqa: F401
        except ImportError:
            raise ImportError(
                "SweepResult.to_pandas needs pandas (pip install pandas); without it use "
                "polars.from_arrow(res.table) or res.table (pyarrow)"
            ) from None
        return self.table.to_pandas()


def _preload_pyarrow():
    """pyarrow imports pandas (when installed) on its first conversion: ~0.6 s, paid off the critical path."""
    try:
        import pyarrow as pa

        pa.array([0.0])
    except Exception:  # pragma: no cover - the real use reports it
        pass


def auto_chunk(n_todo: int, n_workers: int, per_worker: int = 4) -> int:
    """About ``per_worker`` chunks per worker (4: for balance; a tuning trial's batch: 1), at most
    :data:`MAX_CHUNK` runs each."""
    return max(1, min(MAX_CHUNK, math.ceil(n_todo / (per_worker * max(1, n_workers)))))


def run_study(
    study, out, *, workers=None, dask=None, resume: bool = False, progress=True, report: bool = True, design=None
) -> SweepResult:
    """Run a study into the folder ``out``.

    Parameters
    ----------
    study : Study, dict, str or path
        A :class:`Study` or anything :func:`load_study` takes.
    out : path
        Output folder, new or empty, or with ``resume`` a sweep folder (the rule of
        :mod:`dobtsmc.outdir`: a user's or another command's folder is refused; a sweep
        folder is never overwritten, only resumed).  It gets ``.dobtsmc.json``, ``study.toml`` (written before the first run), ``parts/`` (one
        Parquet file of the chunks finished within a second, written atomically), ``results.parquet`` (all
        rows), ``summary.csv``, ``summary.md``, ``dist_<metric>.png``, ``vs_<param>.png``
        and, with ``save_series = true``, ``series/run<index>-<controller>.csv``.
    workers : int, callable or Executor, optional
        Local processes (default: the usable cores; 1 runs in this process), the number of
        Dask LocalCluster workers with ``dask="local"``, a map-like callable
        ``workers(func, iterable)`` (scipy style, e.g. ``pool.map``) that runs the chunks, or
        an open :class:`~.executors.Executor` (:func:`~.executors.open_executor`: its pool is
        kept for the caller's next sweep; a tuning's trials).
    dask : {None, "local", "tcp://host:port"}
        Run on a Dask LocalCluster on 127.0.0.1, or on a running scheduler.
    resume : bool
        Continue a sweep in ``out`` (one that ``run_study`` started: its ``.dobtsmc.json``
        says so; a new or empty ``out`` starts afresh): runs found in ``out/parts`` are kept, only the
        missing run indices are computed (each exactly once).
    progress : bool or SweepProgress
        ``True``: a tqdm progress bar (rate and ETA) on stderr; ``False``: none; or a
        :class:`SweepProgress` that receives the progress and warnings.
    report : bool
        Write ``report.html`` (:mod:`dobtsmc.plotting.html.study`; without Bokeh a warning says it was skipped).
    design : (Study, list), optional
        ``study`` is ``base.with_design(sets)`` (:meth:`Study.with_design`: a tuning trial): the workers get
        ``base`` (parsed once per worker for every trial) and ``sets``, not a new study each.

    Returns
    -------
    SweepResult
    """
    executors.refuse_in_worker_import()
    t_start = time.perf_counter()
    threading.Thread(target=_preload_pyarrow, daemon=True).start()  # overlaps the probe below
    study = load_study(study).prepared()
    mapper, n_workers = executors.check_executor(workers, dask)
    fresh = written_by(out) is None if os.path.isdir(out) else True  # new or empty (else refused below)
    out, created = open_store(out, "sweep", resume=resume)  # the rule of dobtsmc.outdir; marks a new folder
    with contextlib.ExitStack() as lock:
        lock.enter_context(store_lock(out, "sweep"))  # refused (another sweep runs here): nothing to clean up
        try:
            return _run_in_folder(
                study, out, mapper, dask, n_workers, resume, as_progress(progress), t_start, report, design
            )
        except BaseException:
            if fresh and not has_parts(os.path.join(out, "parts")):  # nothing to resume: as it was
                lock.close()
                abandon_store(out, created, ("study.toml", "parts", "series"))
            raise


def _payload(study: Study, text: str, series_dir, remote: bool, design=None) -> dict:
    """What every chunk's worker receives (plain data: it crosses process and machine boundaries); with a
    ``design`` ``(base, sets)`` the base study's text and the design's values (:func:`run_study`)."""
    return {
        "study": text if design is None else design[0].to_toml(),
        "design": None if design is None else [list(kv) for kv in design[1]],
        "metric_columns": list(study.metric_columns),
        "plant_param_names": list(study.plant_param_names),
        "series_dir": None if remote else series_dir,
        "return_series": remote and study.save_series,
    }


def _run_in_folder(study, out, mapper, dask, n_workers, resume, progress, t_start, report=True, design=None):
    text = study.to_toml()
    schema = table_schema(study)
    parts_dir, tables = prepare_folder(study, out, resume, text)
    done = set()
    for t in tables:
        done.update(t.column("run").to_pylist())
    todo = [i for i in range(study.n_runs) if i not in done]
    series_dir = None
    if study.save_series:
        series_dir = os.path.join(out, "series")
        os.makedirs(series_dir, exist_ok=True)

    with executors.batch_executor(mapper, dask, n_workers) as ex:

        def make_chunks(n):
            size = study.chunk or auto_chunk(len(todo), n, ex.chunks_per_worker)
            return [todo[k : k + size] for k in range(0, len(todo), size)]

        payload = _payload(study, text, series_dir, ex.remote, design)
        it = executors.executor(ex, payload, make_chunks, todo)
        busy = _collect(it, study, schema, tables, parts_dir, series_dir, len(done), progress)
    table = combine(tables, schema, study.controllers, warn=progress.warn)
    write_parquet(table, os.path.join(out, "results.parquet"))
    summary = summarize(table, study)
    write_summary(summary, study, out)
    plots = []
    if study.plots["enabled"]:
        from ...plotting import plot_study

        plots = plot_study(table, study, out)
    if report:  # report.html (without Bokeh: one warning)
        from ...plotting.html.study import study_report

        study_report(table, study, summary, out, warn=progress.warn)
    outputs = ["results.parquet", "summary.csv", "summary.md", *plots, "report.html"]  # (report.html if written)
    record_outputs(out, outputs)  # a --resume rewrites them
    n_failed = int(sum(s != "ok" for s in table.column("status").to_pylist()))
    return SweepResult(
        out=out,
        table=table,
        summary=summary,
        n_runs=study.n_runs,
        n_ran=len(todo),
        n_failed=n_failed,
        elapsed_s=time.perf_counter() - t_start,
        busy_s=busy,
        study=study,
    )


FLUSH_S = 1.0  # after the first, finished chunks are written as one part file at most this often (and at the end)


def _collect(it, study, schema, tables, parts_dir, series_dir, n_done0, progress):
    """Write the finished chunks as part files (and their series): the first as it arrives, then those finished
    within :data:`FLUSH_S` of each other as one part; returns the busy time.

    Ctrl-C raises :class:`KeyboardInterrupt` with the message to print (the CLI prints it once); the chunks
    finished by then are written first.
    """
    progress.start(study.n_runs, n_done0, study.name)
    busy = 0.0
    n_failed_new = 0
    pending, last = [], -math.inf  # the first chunk is written at once, then batches
    try:
        try:
            for res in it:
                for fname, sres in res["series"]:
                    write_series(sres, os.path.join(series_dir, fname), study.series_format)
                pending.append(res)
                if time.monotonic() - last >= FLUSH_S:
                    _write_part(pending, schema, tables, parts_dir)
                    last = time.monotonic()
                busy += res["busy_s"]
                n_failed_new += sum(r["status"] != "ok" for r in res["rows"])
                progress.advance(len(res["indices"]), n_failed_new)
        finally:
            _write_part(pending, schema, tables, parts_dir)  # what finished is kept, whatever stopped the sweep
    except KeyboardInterrupt:
        progress.close()  # (idempotent) so the message starts on its own line
        n_done = sum(t.num_rows for t in tables) // max(1, len(study.controllers))
        if not n_done:
            raise KeyboardInterrupt("interrupted before any run finished") from None
        raise KeyboardInterrupt(
            f"interrupted after {n_done} of {study.n_runs} runs; the finished ones are in "
            f"{parts_dir}; continue with --resume"
        ) from None
    finally:
        progress.close()
        close = getattr(it, "close", None)
        if close is not None:
            close()
    return busy


def _write_part(pending: list, schema, tables: list, parts_dir: str) -> None:
    """The chunk results ``pending`` as one part file (named by their first run), atomically; empties ``pending``."""
    if not pending:
        return
    import pyarrow as pa

    rows = [r for res in pending for r in res["rows"]]
    t = pa.Table.from_pylist(rows, schema=schema)
    write_parquet(t, os.path.join(parts_dir, f"part-{min(min(res['indices']) for res in pending):07d}.parquet"))
    tables.append(t)
    pending.clear()
