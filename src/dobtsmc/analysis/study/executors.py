"""Executors: where a sweep's chunks run (this process, a local pool, a map callable, Dask).

Each executor is a generator ``(payload, make_chunks, ...) -> chunk results`` as they
finish; ``make_chunks(n_workers)`` splits the runs still to do into chunks.  A new
executor is one more such generator, chosen in :func:`~.run.run_study`'s dispatch.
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
    """``(mapper, n_workers)`` from the ``workers`` / ``dask`` arguments (checked)."""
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
    """A local process pool of ``n`` workers; closing the generator stops the workers."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    chunks = make_chunks(n)
    ctx = mp_context()
    start_forkserver(ctx)
    ex = ProcessPoolExecutor(max_workers=min(n, len(chunks)), mp_context=ctx, initializer=worker_init)
    finished = False
    try:
        # Ctrl-C held back while the workers start: one that landed inside a worker's start (forked by the
        # fork server, not yet registered in the pool) left that worker to nobody, and after this process
        # had gone it printed a FileNotFoundError traceback (its semaphores were gone); after the block
        # every worker is the pool's, and stop_pool stops them all
        with signals_deferred():
            pending = {ex.submit(run_chunk, payload, c) for c in chunks}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield _result(f)
        finished = True
    finally:
        if finished:
            ex.shutdown(wait=True)
        else:  # Ctrl-C or an error: never wait on busy workers (a shutdown could hang)
            stop_pool(ex)


def start_forkserver(ctx) -> None:
    """Start ``ctx``'s fork server with Ctrl-C ignored: it and every process it forks (the pool's
    workers, Dask's) inherit that, so a Ctrl-C never prints the traceback of a worker that is
    still importing; the parent alone handles it.  Ignored in the parent for a few
    milliseconds only (the fork server's start does not wait for its imports)."""
    import signal
    import threading

    if ctx.get_start_method() != "forkserver" or threading.current_thread() is not threading.main_thread():
        return
    from multiprocessing import forkserver

    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, old)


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


def run_dask(payload: dict, make_chunks, address: str, n: int) -> Iterator[dict]:
    """A Dask LocalCluster of ``n`` workers (``address = "local"``) or a running scheduler."""
    try:
        import distributed
    except ImportError:
        raise ConfigError("--dask", address, "needs dask.distributed: pip install 'dobtsmc[dask]'") from None
    import logging

    cluster = None
    if address == "local":
        n = min(n, len(make_chunks(n)))
        with _dask_forkserver():  # its workers are forked by a fork server that ignores Ctrl-C
            cluster = distributed.LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,  # a cancelled task on Ctrl-C is a WARNING: not for the user
            )
        target = cluster
    else:
        target = address
    try:
        yield from _dask_chunks(distributed, target, address, payload, make_chunks)
    finally:
        if cluster is not None:
            cluster.close()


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


def _dask_chunks(distributed, target, address, payload, make_chunks):
    try:
        client = distributed.Client(target, timeout="20s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError("--dask", address, f"cannot connect to the scheduler ({exc})") from None
    try:
        # chunks sized for the workers the scheduler actually has (a running cluster brings its own)
        chunks = make_chunks(sum(client.nthreads().values()) or 1)
        pl = client.scatter(payload, broadcast=True)
        futs = [client.submit(run_chunk, pl, c, pure=False) for c in chunks]
        try:
            for f in distributed.as_completed(futs):
                yield f.result()
        finally:
            client.cancel(futs)
    finally:
        client.close()


def executor(payload: dict, make_chunks, mapper, dask, n_workers: int, todo: list) -> Iterator[dict]:
    """The generator of chunk results for the chosen executor (none if nothing is to do)."""
    if not todo:
        return iter(())
    if mapper is not None:
        return run_map(payload, make_chunks, mapper)
    if dask is not None:
        return run_dask(payload, make_chunks, dask, n_workers)
    if n_workers == 1:
        return run_serial(payload, make_chunks)
    return run_pool(payload, make_chunks, n_workers)
