"""SIGINT and SIGTERM held back over a block that must not be cut in two."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = ["signals_deferred"]


@contextlib.contextmanager
def signals_deferred(done: str = "interrupted") -> Iterator[None]:
    """SIGINT and SIGTERM held back while the block runs (in the main thread), delivered after it:
    a folder being moved into place is never left half-moved by Ctrl-C (and a pool being started
    never has a worker that nobody stops, :mod:`dobtsmc.analysis.study.executors`).  A Ctrl-C held back
    over a block that succeeded raises ``KeyboardInterrupt(done)`` (saying what was finished)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught, old = [], {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if handler is not None:  # None: set outside Python, left alone
            old[sig] = signal.signal(sig, lambda signum, frame: caught.append(signum))
    ok = False
    try:
        yield
        ok = True
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if caught and ok and caught[0] == signal.SIGINT and old[caught[0]] is signal.default_int_handler:
            raise KeyboardInterrupt(done)
        if caught:
            signal.raise_signal(caught[0])
