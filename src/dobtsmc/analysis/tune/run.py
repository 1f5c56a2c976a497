"""The tuning loop (``dobtsmc tune RECIPE --out DIR``): the folder, the base design, one trial
after another until ``--trials`` are complete, the validation and the outputs.  Every trial's
robustness set is one sweep (:func:`dobtsmc.analysis.study.run_study`) on one executor opened for
the whole tuning (:func:`dobtsmc.analysis.study.open_executor`): one worker pool, its compiled
engines kept warm across trials, and the sweep's Ctrl-C path."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
import tomllib
from dataclasses import dataclass

from ... import validate as v
from ..._io import atomic_write_text
from ...errors import ConfigError
from ...outdir import abandon_store, open_store, record_outputs, store_lock, written_by
from ..study.executors import open_executor
from .recipe import Recipe, budget_warning, load_recipe
from .score import VIOLATION_CAP, run_values, score
from .trials import check_database, distributions, make_sampler, n_complete, opened_study, optuna_module, recover

__all__ = ["TuneResult", "evaluate", "interrupt_message", "run_tune"]


# ----------------------------------------------------------------------------- one design over the set
def evaluate(recipe: Recipe, sets: list, out: str, runner, study=None) -> object:
    """Run the robustness set for the design ``recipe.scenario + sets`` into ``out``.

    Returns the :class:`~dobtsmc.analysis.study.SweepResult`.  Raises ConfigError if the
    design is not a valid scenario.
    """
    from ..study import run_study

    base = study or recipe.study  # its scenario is the recipe's: the design applied over it, resolved once
    st = base.with_design(sets)
    return run_study(st, out, workers=runner, resume=True, progress=False, report=False, design=(base, sets))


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


def _checked(recipe, trials, workers, seed, validate) -> tuple:
    """``(recipe, trials wanted)`` from :func:`run_tune`'s arguments, each checked (nothing written yet)."""
    recipe = (
        recipe
        if isinstance(recipe, Recipe) and seed is None
        else load_recipe(recipe.to_dict() if isinstance(recipe, Recipe) else recipe, seed=seed)
    )
    n_req = int(trials) if trials is not None else recipe.trials
    if n_req < 1:
        raise ConfigError("--trials", trials, "must be an integer >= 1")
    if validate is not None:
        recipe = _with_validation(recipe, validate)
    if workers is not None:
        v.integer("--workers", workers, minimum=1, strict=True)
    return recipe, n_req


RUN_LENGTH = ("trials", "validate")  # how long a tuning runs, not what it tunes: a resume may change them


def _with_validation(recipe, samples) -> Recipe:
    """``recipe`` with ``samples`` per grid value in its validation (0: none; ``--validate``)."""
    n = v.integer("--validate", samples, minimum=0, strict=True)
    if n == 0:
        return dataclasses.replace(recipe, validate={})
    if not recipe.validate:
        raise ConfigError("--validate", samples, "applies to a recipe with a [validate] table (this one has none)")
    return dataclasses.replace(recipe, validate={**recipe.validate, "samples": n})


def _prepare_out(recipe, out):
    """Check the opened tuning folder ``out`` against ``recipe``; write its ``recipe.toml``."""
    rpath = os.path.join(out, "recipe.toml")
    import tomli_w

    mine = recipe.to_dict()
    for length in RUN_LENGTH:
        mine.pop(length, None)
    db = os.path.join(out, "tune.db")
    if os.path.isfile(db):
        check_database(db)
    if os.path.isfile(rpath):
        saved = _saved_recipe(rpath)
        for length in RUN_LENGTH:
            saved.pop(length, None)
        if saved != tomllib.loads(tomli_w.dumps(mine)):
            diff = [k for k in mine if saved.get(k) != tomllib.loads(tomli_w.dumps(mine)).get(k)]
            raise ConfigError("--resume", out, f"holds a tuning of another recipe (differs in: {', '.join(diff)})")
    os.makedirs(os.path.join(out, "trials"), exist_ok=True)
    atomic_write_text(rpath, tomli_w.dumps(recipe.to_dict()))
    return out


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
    validate: int | None = None,
) -> TuneResult:
    """Tune ``recipe`` into ``out`` until ``trials`` COMPLETE trials exist.

    Parameters
    ----------
    recipe : Recipe, str, path or dict
        See :mod:`dobtsmc.analysis.tune.recipe`.
    out : path
        New or empty, or with ``resume`` a tuning folder (the rule of :mod:`dobtsmc.outdir`:
        a user's or another command's folder is refused; never overwritten, only resumed).
        It gets ``.dobtsmc.json``, ``tune.db`` (Optuna SQLite), ``recipe.toml``, ``base/`` and ``trials/trial-NNNNN/``
        (each a study folder), ``trials.parquet``, ``best.toml``, ``history.png``,
        ``importance.png``, ``report.md``.
    workers, dask
        The executor of each trial's runs, as :func:`~dobtsmc.analysis.study.run_study` takes them
        (``workers``: an integer >= 1, default every core; ``dask``: ``"local"`` or a scheduler address).
    resume : bool
        Continue a tuning in ``out``.
    progress : callable, optional
        Called with one line of text per trial.
    report : bool
        Write ``report.html`` (:mod:`dobtsmc.plotting.html.tune`; without Bokeh ``progress`` is told).
    validate : int, optional
        Samples per grid value of the recipe's ``[validate]`` set (base and best on a fresh robustness set),
        in place of the recipe's ``validate.samples``; 0 skips the validation.  Like ``trials`` it sets how
        long the tuning runs, not what it tunes: a resume may change it.
    """
    recipe, n_req = _checked(recipe, trials, workers, seed, validate)
    runner = open_executor(workers, dask)  # checked before anything is written; its workers start at the first run
    fresh = written_by(out) is None if os.path.isdir(out) else True  # new or empty (else refused below)
    out, created = open_store(out, "tune", resume=resume)  # the rule of dobtsmc.outdir: a user's folder is refused
    with contextlib.ExitStack() as lock:
        lock.enter_context(store_lock(out, "tune"))  # a second tuning of this folder is refused while one runs
        try:
            _prepare_out(recipe, out)
            return _tune_quietly(recipe, out, n_req, runner, progress or (lambda msg: None), report)
        except BaseException as exc:
            if fresh and not os.path.exists(os.path.join(out, "base")) and not _listing(os.path.join(out, "trials")):
                lock.close()
                _abandon(out, created, exc)
            raise


def _tune_quietly(recipe, out, n_req, runner, say, report):
    """:func:`_tune` with Optuna's logging at WARNING (the library does not print; restored after)."""
    optuna = optuna_module()
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        return _tune(recipe, out, n_req, runner, say, report)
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


def _tune(recipe, out, n_req, runner, say, report=True):
    with opened_study(out) as study:
        return _tune_in(study, recipe, out, n_req, runner, say, report)


def _tune_in(study, recipe, out, n_req, runner, say, report):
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
        with runner:  # the pool (or Dask cluster) of every trial, stopped when the tuning ends
            base_vals, validation = _search(recipe, study, out, runner, n_req, timing, say)
            timing["workers"] = runner.n_workers
    except KeyboardInterrupt:
        raise KeyboardInterrupt(interrupt_message(study, n_req, out)) from None
    from .output import write_outputs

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
    optuna = optuna_module()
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
        "statuses": sc.get("statuses", {}),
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
        f", {sc['n_failed']} runs not ok{_ended(sc)}, {tc - tb:.2f} s"
    )


def _ended(sc: dict) -> str:
    """`` (2 lost tracking, 1 diverged)``: how a trial's runs that are not ok ended (:mod:`dobtsmc.status`)."""
    bad = {k: v for k, v in sc.get("statuses", {}).items() if k != "ok"}
    return f" ({', '.join(f'{v} {k}' for k, v in bad.items())})" if bad else ""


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
