"""The Optuna side of a tuning: its SQLite storage ``tune.db``, the sampler seeded per trial, the
search space as Optuna distributions, and the recovery of trials a kill left running."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np

from ...errors import ConfigError
from .recipe import Recipe

if TYPE_CHECKING:  # imported lazily at run time (optuna is slow to import)
    import optuna

__all__ = [
    "SQLITE_HEADER",
    "STUDY_NAME",
    "check_database",
    "distributions",
    "make_sampler",
    "n_complete",
    "opened_study",
    "optuna_module",
    "recover",
    "stored_trials",
]

STUDY_NAME = "dobtsmc-tune"


def optuna_module() -> object:
    """The ``optuna`` module (one line naming the ``tune`` extra if it is not installed)."""
    try:
        import optuna
    except ImportError:
        raise ConfigError("tune", "optuna", "is not installed: pip install 'dobtsmc[tune]'") from None
    return optuna


def distributions(recipe: Recipe) -> dict:
    """Optuna distributions of the recipe's space, by :attr:`SpaceEntry.label`."""
    optuna = optuna_module()
    out = {}
    for e in recipe.space:
        if e.integer:
            out[e.label] = optuna.distributions.IntDistribution(int(e.low), int(e.high), log=e.log)
        else:
            out[e.label] = optuna.distributions.FloatDistribution(e.low, e.high, log=e.log)
    return out


def make_sampler(recipe: Recipe, k: int) -> "optuna.samplers.BaseSampler":
    """The sampler for the trial after ``k`` complete ones, seeded from ``(seed, k)``."""
    optuna = optuna_module()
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
    optuna = optuna_module()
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
    optuna = optuna_module()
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
    optuna = optuna_module()
    return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))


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
