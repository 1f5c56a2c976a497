"""Executors: where a sweep's chunks run (this process, a local pool, a map callable, Dask).

An :class:`Executor` runs batches: :meth:`Executor.run` ``(payload, make_chunks)`` yields the
chunk results as they finish; ``make_chunks(n_workers)`` splits the runs still to do into
chunks.  A sweep makes one for itself (:func:`batch_executor`); a tuning opens one for all its
trials (:func:`open_executor`): one pool, one Ctrl-C path for both.  A new executor is one more
branch of :meth:`Executor.run` (a generator of chunk results), its argument checked in
:func:`check_executor`.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator
from typing import TYPE_CHECKING
import os
import re
import time

from ... import validate as v
from ...errors import ConfigError
from ...outdir import signals_deferred
from .worker import run_chunk, worker_init

if TYPE_CHECKING:
    import multiprocessing.context

__all__ = [
    "GUARD",
    "POOL_STOP_S",
    "Executor",
    "batch_executor",
    "check_executor",
    "cores",
    "executor",
    "mp_context",
    "open_executor",
    "refuse_in_worker_import",
    "run_map",
    "run_pool",
    "run_serial",
    "start_forkserver",
    "stop_pool",
]

POOL_STOP_S = 5.0  # at most this long to stop the workers of an interrupted sweep


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def mp_context() -> "multiprocessing.context.BaseContext":
    """forkserver (preloading the package, so a worker starts in ~0.1 s) where available, else spawn.

    Plain fork is avoided: the parent may hold threads (numba, matplotlib, tqdm).
    """
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["dobtsmc.analysis.study"])
        return ctx
    return mp.get_context("spawn")


GUARD = (
    'guard the script\'s entry point with `if __name__ == "__main__":` (docs/studies.md, From Python): '
    "each worker process of the pool imports the main script, so unguarded code runs again in every worker"
)


def refuse_in_worker_import() -> None:
    """Raise a clear RuntimeError when a pool worker, importing the user's main script, reaches a sweep.

    multiprocessing (forkserver, spawn) imports the main script in each worker as ``__mp_main__``;
    a script without the ``__main__`` guard would start a sweep there too.
    """
    import sys

    if getattr(sys.modules.get("__mp_main__"), "__name__", None) == "__mp_main__":
        raise RuntimeError(f"a sweep was started inside a worker process of a sweep: {GUARD}")


def check_executor(workers, dask) -> tuple:
    """``(mapper, n_workers)`` from the ``workers`` / ``dask`` arguments (checked); an open
    :class:`Executor` as ``workers`` is the mapper itself."""
    if isinstance(workers, Executor):
        if dask is not None:
            raise ConfigError("dask", dask, "cannot be combined with an open Executor (it has its own workers)")
        return workers, workers.n_workers
    mapper = None
    if callable(workers):
        mapper, workers = workers, None
        if dask is not None:
            raise ConfigError("workers", "<callable>", "cannot be combined with dask")
    elif workers is not None:
        workers = v.integer("--workers", workers, minimum=1)
    if dask is not None:
        if not isinstance(dask, str) or not (
            dask == "local" or re.match(r"^[a-z+]+://\S+$", dask) or re.match(r"^[\w.\-]+:\d+$", dask)
        ):
            raise ConfigError("--dask", dask, "must be 'local' or a scheduler address such as tcp://host:8786")
        if dask != "local" and workers is not None:
            raise ConfigError(
                "--workers",
                workers,
                "applies to the local pool and --dask local; a running scheduler brings its own workers",
            )
    return mapper, workers or cores()


def run_serial(payload: dict, make_chunks) -> Iterator[dict]:
    """Every chunk in this process."""
    for c in make_chunks(1):
        yield run_chunk(payload, c)


def run_pool(payload: dict, make_chunks, n: int) -> Iterator[dict]:
    """A local process pool of ``n`` workers for this one batch; closing the generator stops the workers."""
    ex = Executor(n_workers=n)
    try:
        yield from ex.run(payload, make_chunks)
    finally:
        ex.close()


def start_forkserver(ctx) -> None:
    """Start ``ctx``'s fork server with Ctrl-C ignored: it and every process it forks (the pool's
    workers, Dask's) inherit that, so a Ctrl-C never prints the traceback of a worker that is
    still importing; the parent alone handles it.  Held in the parent for a few milliseconds only (the
    fork server's start does not wait for its imports): a Ctrl-C in that window arrives when it ends."""
    import signal
    import threading

    if ctx.get_start_method() != "forkserver" or threading.current_thread() is not threading.main_thread():
        return
    from multiprocessing import forkserver, resource_tracker

    # Blocked as well as ignored: Linux never discards a blocked signal (an ignored, unblocked one is dropped),
    # so a Ctrl-C in this window stays pending and is delivered to the restored handler on unblocking;
    # ignored alone, it was lost and the sweep ran to its end (exit 0) under the user's Ctrl-C.  The fork
    # server inherits the ignoring (it and its workers never see a Ctrl-C; the pool stops them).  The
    # resource tracker is started first, outside the window: its own start unblocks SIGINT when it ends.
    # A process-directed signal goes to a thread that does not block it: with other threads running (the
    # command line has none here: one OpenBLAS thread, no progress bar yet) the window can still drop one.
    resource_tracker.ensure_running()
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, old)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _result(future) -> dict:
    from concurrent.futures.process import BrokenProcessPool

    try:
        return future.result()
    except BrokenProcessPool:
        raise RuntimeError(
            "a worker process of the sweep's pool died (BrokenProcessPool): it was killed (e.g. out of memory), "
            f"or, run from a script, {GUARD}. The finished runs are kept; resume continues"
        ) from None


def stop_pool(ex) -> None:
    """Cancel what has not started, terminate the workers, join them within :data:`POOL_STOP_S`."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for p in procs:  # before the shutdown: a worker that exits on its sentinel is replaced by a new one,
        try:  # which would start after this process has gone (and print a traceback)
            p.terminate()
        except (OSError, AttributeError):
            pass
    ex.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + POOL_STOP_S
    for p in procs:
        try:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
        except (OSError, AttributeError, AssertionError, ValueError):
            pass


def run_map(payload: dict, make_chunks, mapper) -> Iterator[dict]:
    """A map-like callable ``mapper(func, iterable)`` (e.g. ``pool.map``) runs the chunks."""
    yield from mapper(functools.partial(run_chunk, payload), make_chunks(cores()))


@contextlib.contextmanager
def _dask_forkserver() -> Iterator[None]:
    """A LocalCluster created in the block starts its workers from :func:`start_forkserver`'s server."""
    ctx = mp_context()
    if ctx.get_start_method() != "forkserver":
        yield
        return
    import dask

    start_forkserver(ctx)
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        yield


def _distributed(address):
    try:
        import distributed
    except ImportError:
        raise ConfigError("--dask", address, "needs dask.distributed: pip install 'dobtsmc[dask]'") from None
    return distributed


def _local_cluster(distributed, n: int):
    """A Dask LocalCluster of ``n`` single-threaded worker processes on 127.0.0.1, forked by a fork server
    that ignores Ctrl-C."""
    import logging

    with _dask_forkserver():
        return distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,  # a cancelled task on Ctrl-C is a WARNING: not for the user
        )


def _dask_chunks(distributed, client, payload, make_chunks):
    """The chunks on ``client``'s workers, as they finish; the ones not finished are cancelled on exit."""
    # chunks sized for the workers the scheduler actually has (a running cluster brings its own)
    chunks = make_chunks(sum(client.nthreads().values()) or 1)
    pl = client.scatter(payload, broadcast=True)
    futs = [client.submit(run_chunk, pl, c, pure=False) for c in chunks]
    try:
        for f in distributed.as_completed(futs):
            yield f.result()
    finally:
        client.cancel(futs)


class Executor:
    """Where a sweep's chunks run: this process, a local process pool, a map callable or Dask.

    :meth:`run` yields the chunk results of one batch (a sweep, or one trial of a tuning) as they
    finish.  The pool or Dask cluster is started at the first batch and kept for the next ones until
    :meth:`close` (a tuning runs every trial on one pool, its compiled engines warm); a batch cut
    short (Ctrl-C, an error, the generator closed) stops it at once (:func:`stop_pool`), never
    waiting on busy workers, and a later batch starts a new one.  ``persistent``: the pool is sized
    ``n_workers`` (else the first batch's chunks, at most ``n_workers``: no idle processes).
    """

    def __init__(self, mapper=None, dask: "str | None" = None, n_workers: int = 1, *, persistent: bool = False):
        self.mapper, self.dask, self.n_workers, self.persistent = mapper, dask, n_workers, persistent
        # a sweep: about 4 chunks per worker (balance); a tuning's trial, a batch of equal runs: one per worker
        self.chunks_per_worker = 1 if persistent else 4
        self._pool = None  # ProcessPoolExecutor
        self._cluster = self._client = None  # Dask

    @property
    def remote(self) -> bool:
        """The workers may be on other machines: series travel back with the results instead of being
        written by the workers."""
        return self.mapper is not None or (self.dask is not None and self.dask != "local")

    def run(self, payload: dict, make_chunks) -> Iterator[dict]:
        """The chunk results of one batch (``make_chunks(n)`` splits its runs into chunks for ``n`` workers)."""
        if self.mapper is not None:
            return run_map(payload, make_chunks, self.mapper)
        if self.dask is not None:
            return self._run_dask(payload, make_chunks)
        if self.n_workers == 1:
            return run_serial(payload, make_chunks)
        return self._run_pool(payload, make_chunks)

    def _size(self, n_chunks: int) -> int:
        """How many workers to start: ``n_workers``, or for one batch no more than it has chunks."""
        return self.n_workers if self.persistent else min(self.n_workers, n_chunks)

    def _run_pool(self, payload, make_chunks):
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        chunks = make_chunks(self.n_workers)
        if self._pool is None:
            ctx = mp_context()
            start_forkserver(ctx)
            n = self._size(len(chunks))
            self._pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=worker_init)
        finished = False
        try:
            # Ctrl-C held back while the workers start: one that landed inside a worker's start (forked by the
            # fork server, not yet registered in the pool) left that worker to nobody, and after this process
            # had gone it printed a FileNotFoundError traceback (its semaphores were gone); after the block
            # every worker is the pool's, and stop_pool stops them all
            with signals_deferred():
                pending = {self._pool.submit(run_chunk, payload, c) for c in chunks}
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield _result(f)
            finished = True
        finally:
            if not finished:  # Ctrl-C or an error: never wait on busy workers (a shutdown could hang)
                pool, self._pool = self._pool, None
                stop_pool(pool)

    def _run_dask(self, payload, make_chunks):
        distributed = _distributed(self.dask)
        finished = False
        try:
            if self._client is None:
                if self.dask == "local":
                    self._cluster = _local_cluster(distributed, self._size(len(make_chunks(self.n_workers))))
                try:
                    self._client = distributed.Client(self._cluster or self.dask, timeout="20s")
                except (OSError, TimeoutError) as exc:
                    raise ConfigError("--dask", self.dask, f"cannot connect to the scheduler ({exc})") from None
            yield from _dask_chunks(distributed, self._client, payload, make_chunks)
            finished = True
        finally:
            if not finished:
                self.close()

    def close(self) -> None:
        """Stop what this executor started: the pool's workers once idle, the Dask client and cluster."""
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True)
        client, cluster, self._client, self._cluster = self._client, self._cluster, None, None
        try:
            if client is not None:
                client.close()
        finally:
            if cluster is not None:
                cluster.close()

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False


def open_executor(workers=None, dask: "str | None" = None) -> Executor:
    """An :class:`Executor` for many batches (a tuning's trials), from ``workers`` and ``dask`` as
    :func:`~.run.run_study` takes them (checked: :func:`check_executor`); use it as a context manager
    and pass it to :func:`~.run.run_study` as ``workers``."""
    mapper, n = check_executor(workers, dask)
    return Executor(mapper, dask, n, persistent=True)


@contextlib.contextmanager
def batch_executor(mapper, dask, n_workers: int) -> Iterator[Executor]:
    """The executor of one sweep: ``mapper`` itself if it is an open :class:`Executor` (its owner closes
    it), else one made for this sweep and closed after it."""
    if isinstance(mapper, Executor):
        yield mapper
        return
    with Executor(mapper, dask, n_workers) as ex:
        yield ex


def executor(ex: Executor, payload: dict, make_chunks, todo: list) -> Iterator[dict]:
    """The generator of chunk results of one sweep on ``ex`` (none if nothing is to do)."""
    if not todo:
        return iter(())
    return ex.run(payload, make_chunks)
