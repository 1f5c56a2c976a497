"""The resumable store (sweep, tune): a folder filled in place, continued with ``--resume``, and held
by an exclusive ``flock`` on its ``.lock`` file while a run fills it."""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from collections.abc import Iterator

from .._io import file_mode
from .manifest import MANIFEST, write_manifest, written_by
from .paths import fail
from .target import check_target

__all__ = ["LOCK_NAME", "abandon_store", "open_store", "store_lock"]

LOCK_NAME = ".lock"
_LOCK_TRIES = 5  # a lock file removed by a run that just ended is taken again, at most this often


def open_store(out: "str | os.PathLike", command: str, *, resume: bool = False) -> tuple:
    """Check (:func:`~dobtsmc.outdir.check_target`) and open the resumable folder of ``command``
    (``"sweep"``, ``"tune"``), written in place; returns ``(path, created)``.

    A new or empty folder gets the manifest that marks it as ``command``'s; a folder holding
    it is continued with ``resume`` only.  Raises :class:`~dobtsmc.ConfigError` (one line).
    """
    path = check_target(out, command, resume=resume)
    created = not os.path.lexists(path)
    try:
        os.makedirs(path, exist_ok=True)
        if written_by(path) is None:
            write_manifest(path, command, listed=False)
    except OSError as exc:  # (a full disk) a folder made here goes again, with what was begun in it
        if created:
            with contextlib.suppress(OSError):
                for name in os.listdir(path):
                    os.unlink(os.path.join(path, name))
                os.rmdir(path)
        fail(os.fspath(out), f"cannot be written ({exc.strerror or exc})")
    return path, created


def abandon_store(path: str, created: bool, made: "tuple[str, ...]" = ()) -> None:
    """Undo :func:`open_store` for a run that left nothing to resume: remove the entries ``made``
    (files; folders only if empty), then the manifest if nothing else is left, then ``path``
    itself if this run created it.  Nothing else is removed: a file the user saved there
    meanwhile stays (and the manifest with it, so the same command may ``--resume``)."""
    for name in (*made, LOCK_NAME):
        full = os.path.join(path, name)
        with contextlib.suppress(OSError):
            os.rmdir(full) if os.path.isdir(full) and not os.path.islink(full) else os.unlink(full)
    with contextlib.suppress(OSError):
        if os.listdir(path) == [MANIFEST]:
            os.unlink(os.path.join(path, MANIFEST))
            if created:
                os.rmdir(path)


def _open_lock_file(folder: str, path: str, what: str):
    """``folder/.lock`` opened for writing: never through a link (it would truncate what it points to),
    never a FIFO or a device (one line naming it otherwise)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, file_mode())
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise OSError(errno.EINVAL, "not a plain file")
    except OSError as exc:
        fail(folder, f"cannot take its lock {LOCK_NAME} ({exc.strerror or exc}); remove it if no {what} runs")
    return os.fdopen(fd, "r+")


def _take_lock(folder: str, what: str):
    """The lock file of ``folder``, opened and exclusively locked (``flock``); refused (one line) while
    another process holds it."""
    import fcntl

    path = os.path.join(folder, LOCK_NAME)
    for _ in range(_LOCK_TRIES):
        fh = _open_lock_file(folder, path, what)
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            owner = fh.read().strip() or "?"
            fh.close()
            fail(
                folder, f"is in use by another {what} (process {owner}); wait for it to finish or choose another --out"
            )
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(fh.fileno()), os.stat(path)):
                return fh
        fh.close()  # the lock file was removed by a run that just ended: take the new one
    fail(folder, f"is in use by another {what}; try again")  # pragma: no cover - five runs ending in a row


@contextlib.contextmanager
def store_lock(folder: str, what: str = "sweep") -> Iterator[None]:
    """An exclusive lock (``flock``) on ``folder/.lock`` while the block runs (released when the process
    ends, even by SIGKILL); the file, holding the owner's process id, is removed when the block ends.
    A second ``what`` of the same folder is refused (one line) while one runs."""
    try:
        import fcntl  # noqa: F401
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    fh = _take_lock(folder, what)
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(os.path.join(folder, LOCK_NAME))  # still locked: nobody else holds this file
        fh.close()
