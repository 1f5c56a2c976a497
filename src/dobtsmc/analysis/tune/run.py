"""Robust tuning of a design over a robustness set (``dobtsmc tune RECIPE --out DIR``).

Each trial is one design (Optuna proposes the parameters of the recipe's ``[[space]]``);
it is scored over the recipe's robustness set, a study run through
:func:`dobtsmc.analysis.study.run_study` -- the same runs, draws and executors as
``dobtsmc sweep`` -- and the objective is a weighted sum of statistics of the per-run
metrics, with constraints.  Choices (documented in docs/design.md):

* trials run one after another; the runs *inside* a trial go to the executor (1 worker
  in-process, a local process pool kept for the whole tuning, or Dask);
* the sampler is re-seeded per trial from ``(seed, number of complete trials)``, so a
  resumed tuning proposes what an uninterrupted one would;
* storage is SQLite in ``DIR/tune.db`` (study name :data:`STUDY_NAME`); a trial left
  RUNNING by a kill is marked FAIL and its parameters are re-enqueued, and only COMPLETE
  trials count towards ``--trials``: none is lost, none counted twice;
* a failed or diverged run, or a NaN metric (e.g. a settle time never reached), counts
  as the worst value (+inf for terms and ``le`` bounds, -inf for ``ge`` bounds);
  quantiles are empirical (``numpy.quantile(method="inverted_cdf")``);
* an infeasible trial (a violated constraint or an infinite term) gets
  ``penalty * (1 + sum of relative violations, each capped at 1e3)``.

The library never prints: pass ``progress=callable`` to get one line per trial.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
import tomllib
from collections.abc import Iterator
from typing import TYPE_CHECKING
from dataclasses import dataclass

import numpy as np

from .._io import atomic_write_text
from ..errors import ConfigError
from ..outdir import abandon_store, open_store, record_outputs, store_lock, written_by
from ..scenario import load_scenario
from .tune_recipe import Recipe, budget_warning, load_recipe

if TYPE_CHECKING:  # imported lazily at run time (optuna is slow to import)
    import optuna

from .tune_score import VIOLATION_CAP, run_values, score, selected, statistic  # noqa: F401  (re-exported)

STUDY_NAME = "dobtsmc-tune"


# ----------------------------------------------------------------------------- executors
def _pool_init():
    """Pool workers: leave Ctrl-C to the parent; exit when the tuning process dies (SIGKILL)."""
    import multiprocessing as mp
    import signal
    import threading
    from multiprocessing.connection import wait

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = mp.parent_process()
    if parent is not None and parent.sentinel is not None:
        threading.Thread(target=lambda: (wait([parent.sentinel]), os._exit(1)), daemon=True).start()


def check_workers(workers) -> None:
    """``workers`` is ``None`` (every core) or an integer >= 1, else one line naming ``--workers``."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ConfigError("--workers", workers, "must be an integer >= 1")


@contextlib.contextmanager
def executor(workers: int | None = None, dask: str | None = None) -> Iterator:
    """What :func:`run_study`'s ``workers`` gets, kept for the whole tuning.

    ``1`` (in-process), a map over a persistent local process pool (forkserver), or a
    map over a Dask client (``"local"``: a LocalCluster on 127.0.0.1, else an address).
    """
    if dask is not None:
        with _dask_mapper(dask, workers) as m:
            yield m
        return
    check_workers(workers)
    n = workers if workers is not None else _cores()
    if n == 1:
        yield 1
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    ctx = mp.get_context("forkserver") if "forkserver" in mp.get_all_start_methods() else mp.get_context("spawn")
    if ctx.get_start_method() == "forkserver":
        ctx.set_forkserver_preload(["dobtsmc.analysis.study"])
    ex = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_pool_init)
    try:
        yield lambda func, chunks: ex.map(func, list(chunks))
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _dask_mapper(address, workers):
    try:
        import distributed
    except ImportError:
        raise ConfigError("--dask", address, "needs dask.distributed: pip install 'dobtsmc[dask]'") from None
    import logging

    cluster = None
    if address == "local":
        cluster = distributed.LocalCluster(
            n_workers=workers or _cores(),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.WARNING,
        )
    elif workers is not None:
        raise ConfigError("--workers", workers, "applies to the local pool and --dask local only")
    try:
        try:
            client = distributed.Client(cluster or address, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError("--dask", address, f"cannot connect to the scheduler ({exc})") from None

        def mapper(func, chunks):
            futs = client.map(func, list(chunks), pure=False)
            return (f.result() for f in futs)

        try:
            yield mapper
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


# ----------------------------------------------------------------------------- one design over the set
def evaluate(recipe: Recipe, sets: list, out: str, runner, study=None) -> object:
    """Run the robustness set for the design ``recipe.scenario + sets`` into ``out``.

    Returns the :class:`~dobtsmc.analysis.study.SweepResult`.  Raises ConfigError if the
    design is not a valid scenario.
    """
    from .study import run_study

    sc = load_scenario(recipe.scenario, sets)
    st = dataclasses.replace(study or recipe.study, scenario=sc.data)
    return run_study(st, out, workers=runner, resume=True, progress=False, report=False)


def _optuna():
    try:
        import optuna
    except ImportError:
        raise ConfigError("tune", "optuna", "is not installed: pip install 'dobtsmc[tune]'") from None
    return optuna


def distributions(recipe: Recipe) -> dict:
    """Optuna distributions of the recipe's space, by :attr:`SpaceEntry.label`."""
    optuna = _optuna()
    out = {}
    for e in recipe.space:
        if e.integer:
            out[e.label] = optuna.distributions.IntDistribution(int(e.low), int(e.high), log=e.log)
        else:
            out[e.label] = optuna.distributions.FloatDistribution(e.low, e.high, log=e.log)
    return out


def make_sampler(recipe: Recipe, k: int) -> "optuna.samplers.BaseSampler":
    """The sampler for the trial after ``k`` complete ones, seeded from ``(seed, k)``."""
    optuna = _optuna()
    s = int(np.random.SeedSequence([recipe.seed, k]).generate_state(1)[0])
    if recipe.sampler == "cmaes":
        try:
            import cmaes  # noqa: F401
        except ImportError:
            raise ConfigError("sampler", "cmaes", "needs the cmaes package: pip install 'dobtsmc[tune]'") from None
        return optuna.samplers.CmaEsSampler(
            seed=s, n_startup_trials=recipe.startup_trials, warn_independent_sampling=False
        )
    return optuna.samplers.TPESampler(seed=s, n_startup_trials=recipe.startup_trials)


def _sqlite_pragmas(dbapi_conn, _record):
    # WAL with synchronous=NORMAL: a commit survives a killed process (SIGKILL), only an OS crash
    # or power loss can lose the last commits; about 5x cheaper commits than the default (measured)
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.close()


@contextlib.contextmanager
def opened_study(out: str) -> "Iterator[optuna.Study]":
    """The Optuna study in ``out/tune.db`` (SQLite, WAL journal; created if missing), closed on exit.

    Closing the last connection is what makes SQLite checkpoint ``tune.db-wal`` into ``tune.db`` and
    delete it and ``tune.db-shm``: a finished (or interrupted) tuning leaves one file, not three, and
    nothing of the folder changes later when the garbage collector happens to close the connection.
    """
    optuna = _optuna()
    from sqlalchemy import event

    url = "sqlite:///" + os.path.join(os.path.abspath(out), "tune.db")
    storage = optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 60}})
    event.listen(storage.engine, "connect", _sqlite_pragmas)
    storage.engine.dispose()  # connections made while creating the tables get the pragmas too
    try:
        yield optuna.create_study(study_name=STUDY_NAME, storage=storage, direction="minimize", load_if_exists=True)
    finally:
        storage.remove_session()
        storage.engine.dispose()


def stored_trials(out: str) -> list:
    """Every trial kept in ``out/tune.db`` (Optuna ``FrozenTrial``), read and closed again."""
    with opened_study(out) as study:
        return study.get_trials(deepcopy=False)


def recover(study) -> int:
    """Mark trials left RUNNING (a killed tuning) FAIL and re-enqueue their parameters.

    Returns how many were recovered.  Their parameters run again as new trials; the FAIL
    trials are kept in the storage and never counted.
    """
    optuna = _optuna()
    n = 0
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        # public API: Study.tell accepts a trial number, also of a trial another (killed) process asked
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)
        if t.params:
            study.enqueue_trial(t.params, user_attrs={"recovered_from": t.number}, skip_if_exists=False)
        n += 1
    return n


def n_complete(study) -> int:
    """Number of COMPLETE trials (what ``--trials`` counts)."""
    optuna = _optuna()
    return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))


# ----------------------------------------------------------------------------- the tuning
@dataclass
class TuneResult:
    """What :func:`run_tune` returns."""

    out: str
    recipe: Recipe
    n_complete: int
    best: dict
    base: dict
    timing: dict
    validation: dict


def _prepare_out(recipe, out):
    """Check the opened tuning folder ``out`` against ``recipe``; write its ``recipe.toml``."""
    rpath = os.path.join(out, "recipe.toml")
    import tomli_w

    mine = recipe.to_dict()
    mine.pop("trials")
    db = os.path.join(out, "tune.db")
    if os.path.isfile(db):
        check_database(db)
    if os.path.isfile(rpath):
        saved = _saved_recipe(rpath)
        saved.pop("trials", None)
        if saved != tomllib.loads(tomli_w.dumps(mine)):
            diff = [k for k in mine if saved.get(k) != tomllib.loads(tomli_w.dumps(mine)).get(k)]
            raise ConfigError("--resume", out, f"holds a tuning of another recipe (differs in: {', '.join(diff)})")
    os.makedirs(os.path.join(out, "trials"), exist_ok=True)
    atomic_write_text(rpath, tomli_w.dumps(recipe.to_dict()))
    return out


SQLITE_HEADER = b"SQLite format 3\x00"


def check_database(db: str) -> None:
    """Refuse a ``tune.db`` that is not an intact SQLite file (truncated, overwritten, not SQLite)."""
    import sqlite3
    import urllib.parse

    def refuse(why):
        raise ConfigError(
            "--resume",
            db,
            f"{why}: this tuning cannot be continued; move the folder away (or restore tune.db) "
            "and start again in a new --out",
        )

    try:
        with open(db, "rb") as fh:
            head = fh.read(len(SQLITE_HEADER))
    except OSError as exc:
        refuse(f"cannot be read ({exc.strerror})")
    if head != SQLITE_HEADER:
        refuse("is not an SQLite database (its header is not 'SQLite format 3')")
    try:
        # read-only: a read-write connection checkpoints the WAL (tune.db-wal) into the damaged file and
        # deletes it on close, so a refused resume would have changed what the user is told to restore
        # and with no journal beside it, immutable: a read-only connection to a WAL database otherwise
        # creates tune.db-wal and tune.db-shm, files a refused resume would leave in the user's folder
        mode = "mode=ro" if os.path.exists(db + "-wal") else "mode=ro&immutable=1"
        con = sqlite3.connect(f"file:{urllib.parse.quote(os.path.abspath(db))}?{mode}", uri=True, timeout=60)
        try:
            verdict = con.execute("PRAGMA quick_check").fetchone()[0]
            con.execute("SELECT count(*) FROM trials").fetchone()
        finally:
            con.close()
    except sqlite3.Error as exc:
        refuse(f"is damaged ({exc})")
    if verdict != "ok":
        refuse(f"is damaged (SQLite quick_check: {str(verdict)[:80]})")


def _saved_recipe(rpath):
    """The recipe a tuning folder holds (``recipe.toml``), or a one-line error."""
    try:
        with open(rpath, "rb") as fh:
            return tomllib.loads(fh.read().decode("utf-8"))
    except (OSError, ValueError, RecursionError) as exc:  # unreadable, not UTF-8, not TOML, 5000 digits, deep
        raise ConfigError(
            "--resume",
            rpath,
            f"is not a readable recipe ({type(exc).__name__}: {str(exc)[:120]}); choose another --out",
        ) from None


def run_tune(
    recipe,
    out,
    *,
    trials: int | None = None,
    workers=None,
    dask: str | None = None,
    resume: bool = False,
    seed: int | None = None,
    progress=None,
    report: bool = True,
) -> TuneResult:
    """Tune ``recipe`` into ``out`` until ``trials`` COMPLETE trials exist.

    Parameters
    ----------
    recipe : Recipe, str, path or dict
        See :mod:`dobtsmc.analysis.tune_recipe`.
    out : path
        New or empty, or with ``resume`` a tuning folder (the rule of :mod:`dobtsmc.outdir`:
        a user's or another command's folder is refused; never overwritten, only resumed).
        It gets ``.dobtsmc.json``, ``tune.db`` (Optuna SQLite), ``recipe.toml``, ``base/`` and ``trials/trial-NNNNN/``
        (each a study folder), ``trials.parquet``, ``best.toml``, ``history.png``,
        ``importance.png``, ``report.md``.
    workers, dask
        The executor of each trial's runs (see :func:`executor`).
    resume : bool
        Continue a tuning in ``out``.
    progress : callable, optional
        Called with one line of text per trial.
    report : bool
        Write ``report.html`` (:mod:`dobtsmc.plotting.html.tune`; without Bokeh ``progress`` is told).
    """
    recipe = (
        recipe
        if isinstance(recipe, Recipe) and seed is None
        else load_recipe(recipe.to_dict() if isinstance(recipe, Recipe) else recipe, seed=seed)
    )
    n_req = int(trials) if trials is not None else recipe.trials
    if n_req < 1:
        raise ConfigError("--trials", trials, "must be an integer >= 1")
    check_workers(workers)  # before anything is written (the pool starts only after the folder is made)
    fresh = written_by(out) is None if os.path.isdir(out) else True  # new or empty (else refused below)
    out, created = open_store(out, "tune", resume=resume)  # the rule of dobtsmc.outdir: a user's folder is refused
    with contextlib.ExitStack() as lock:
        lock.enter_context(store_lock(out, "tune"))  # a second tuning of this folder is refused while one runs
        try:
            _prepare_out(recipe, out)
            return _tune_quietly(recipe, out, n_req, workers, dask, progress or (lambda msg: None), report)
        except BaseException as exc:
            if fresh and not os.path.exists(os.path.join(out, "base")) and not _listing(os.path.join(out, "trials")):
                lock.close()
                _abandon(out, created, exc)
            raise


def _tune_quietly(recipe, out, n_req, workers, dask, say, report):
    """:func:`_tune` with Optuna's logging at WARNING (the library does not print; restored after)."""
    optuna = _optuna()
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        return _tune(recipe, out, n_req, workers, dask, say, report)
    finally:
        optuna.logging.set_verbosity(verbosity)


def _abandon(out: str, created: bool, exc: BaseException) -> None:
    """A new tuning that failed before anything ran (no scheduler, Ctrl-C at once): nothing to resume, so
    the folder goes as it came (only what this run made; a file the user saved there stays)."""
    abandon_store(out, created, ("recipe.toml", "trials", *(f"tune.db{x}" for x in ("", "-wal", "-shm"))))
    if isinstance(exc, KeyboardInterrupt):
        raise KeyboardInterrupt("interrupted before the first run of the tuning; nothing was kept") from None


def _listing(folder: str) -> list:
    try:
        return os.listdir(folder)
    except OSError:
        return []


def _tune(recipe, out, n_req, workers, dask, say, report=True):
    with opened_study(out) as study:
        return _tune_in(study, recipe, out, n_req, workers, dask, say, report)


def _tune_in(study, recipe, out, n_req, workers, dask, say, report):
    if recipe.start and not study.get_trials(deepcopy=False):  # a new tuning: the recipe's start designs first
        for params in recipe.start:
            study.enqueue_trial(params, user_attrs={"start": True})
    rec = recover(study)
    if rec:
        say(f"recovered {rec} trial(s) left running by an interrupted tuning; their parameters run again")
    if budget_warning(recipe, n_req):
        say(f"warning: {budget_warning(recipe, n_req)}")
    timing = {"ask_s": 0.0, "eval_s": 0.0, "tell_s": 0.0, "busy_s": 0.0, "trials": 0}
    try:
        with executor(workers, dask) as runner:
            base_vals, validation = _search(recipe, study, out, runner, n_req, timing, say)
            timing["workers"] = 1 if runner == 1 else (workers or _cores())
    except KeyboardInterrupt:
        raise KeyboardInterrupt(interrupt_message(study, n_req, out)) from None
    from .tune_output import write_outputs

    say("writing trials.parquet, best.toml, history.png, importance.png and report.md")
    best, base = write_outputs(recipe, study, out, base_vals, timing, validation, report=say if report else None)
    outputs = [
        "trials.parquet",
        "best.toml",
        "history.png",
        "importance.png",
        "report.md",
        "timing.json",
        "report.html",
    ]
    record_outputs(out, outputs)  # (report.html only if written)
    return TuneResult(
        out=out, recipe=recipe, n_complete=n_complete(study), best=best, base=base, timing=timing, validation=validation
    )


def interrupt_message(study, n_req: int, out: str) -> str:
    """What the CLI prints after Ctrl-C: the trials complete (kept) and how to continue."""
    k = n_complete(study)
    return (
        f"interrupted with {k} of {n_req} trials complete (kept in {os.path.join(out, 'tune.db')}; the trial "
        f"that was running starts over); continue with the same command and --resume"
    )


def _search(recipe, study, out, runner, n_req, timing, say):
    """The base design, the trials until ``n_req`` are complete, then the validation.

    Returns ``(base_vals, validation)``.
    """
    t0 = time.perf_counter()
    say(f"base design: {recipe.study.n_runs} runs of the robustness set")
    base_res = evaluate(recipe, [], os.path.join(out, "base"), runner)
    base_vals = run_values(base_res.table, recipe.controller)
    say(f"base design: done in {time.perf_counter() - t0:.2f} s")
    t1 = time.perf_counter()
    done = n_complete(study)
    while done < n_req:
        _one_trial(recipe, study, out, runner, base_vals, timing, say, (done, n_req))
        done += 1
    timing["loop_s"] = time.perf_counter() - t1
    timing["wall_s"] = time.perf_counter() - t0
    return base_vals, (_validate(recipe, study, out, runner, say) if recipe.validate else {})


def _one_trial(recipe, study, out, runner, base_vals, timing, say, count):
    optuna = _optuna()
    k, n_req = count
    ta = time.perf_counter()
    study.sampler = make_sampler(recipe, k)
    trial = study.ask(distributions(recipe))
    tb = time.perf_counter()
    try:
        sets = recipe.sets(trial.params)
        try:
            res = evaluate(recipe, sets, os.path.join(out, "trials", f"trial-{trial.number:05d}"), runner)
            sc = score(recipe, run_values(res.table, recipe.controller), base_vals)
            busy = res.busy_s
        except ConfigError as exc:  # a design the scenario refuses (e.g. a gain the spec rejects)
            sc = {
                "value": recipe.penalty * (1 + 2 * VIOLATION_CAP),
                "objective": math.inf,
                "feasible": False,
                "terms": {},
                "constraints": {},
                "n_runs": 0,
                "n_failed": 0,
                "invalid": str(exc),
            }
            busy = 0.0
    except BaseException:
        study.tell(trial, state=optuna.trial.TrialState.FAIL)  # Ctrl-C or a bug: keep nothing half-done
        study.enqueue_trial(trial.params, skip_if_exists=False)
        raise
    tc = time.perf_counter()
    attrs = {
        "terms": _finite(sc["terms"]),
        "constraints": _finite(sc["constraints"]),
        "feasible": sc["feasible"],
        "n_runs": sc["n_runs"],
        "n_failed": sc["n_failed"],
        "eval_s": tc - tb,
        "busy_s": busy,
        "invalid": sc.get("invalid", ""),
    }
    trial.set_user_attr("score", attrs)  # one storage write
    study.tell(trial, sc["value"])
    td = time.perf_counter()
    timing["ask_s"] += tb - ta
    timing["eval_s"] += tc - tb
    timing["tell_s"] += td - tc
    timing["busy_s"] += busy
    timing["trials"] += 1
    say(
        f"trial {trial.number} ({k + 1}/{n_req}): value {sc['value']:.5g}{'' if sc['feasible'] else ' (infeasible)'}"
        f", {sc['n_failed']} failed runs, {tc - tb:.2f} s"
    )


def _finite(d):
    return {k: (v if math.isfinite(v) else None) for k, v in d.items()}


def _validate(recipe, study, out, runner, say):
    """Base and best on a fresh robustness set (``[validate]``: another study seed, more samples)."""
    best = study.best_trial
    st = dataclasses.replace(recipe.study, seed=recipe.validate["seed"], samples=recipe.validate["samples"])
    out_v = {}
    for name, sets, folder in (("base", [], "base"), ("best", recipe.sets(best.params), f"trial-{best.number:05d}")):
        t = time.perf_counter()
        say(f"validation: {name} design ({folder}) on {st.n_runs} fresh runs (study seed {st.seed})")
        res = evaluate(recipe, sets, os.path.join(out, "validate", folder), runner, study=st)
        out_v[name] = {
            "values": run_values(res.table, recipe.controller),
            "wall_s": time.perf_counter() - t,
            "folder": folder,
        }
        say(f"validation: {name} design done in {out_v[name]['wall_s']:.2f} s")
    out_v["seed"], out_v["samples"] = st.seed, st.samples
    return out_v
