"""The checks on the ``--out`` path itself: a folder, no link, no virtual file system, writable."""

from __future__ import annotations

import os

from ..errors import ConfigError
from .temporary import held_by_temporary

__all__ = ["VIRTUAL_FS", "anchor", "check_path", "fail", "listing"]

VIRTUAL_FS = ("/proc", "/sys", "/dev")


def fail(out: object, why: str) -> None:
    """Refuse ``out``: one line naming ``--out``, its value and why (:class:`ConfigError`)."""
    raise ConfigError("--out", out, why)


def anchor(path: str) -> str:
    """The nearest existing ancestor of ``path`` (which must be a folder)."""
    cur = path
    while not os.path.lexists(cur):
        parent = os.path.dirname(cur)
        if parent == cur:
            break
        cur = parent
    return cur


def listing(entries: list) -> str:
    """The first three names (bytes that are no UTF-8 shown as ``\\xff``), and how many more."""
    more = f" and {len(entries) - 3} more" if len(entries) > 3 else ""
    return ", ".join(os.fsencode(e).decode("utf-8", "backslashreplace") for e in entries[:3]) + more


def check_path(out: "str | os.PathLike", *, in_place: bool = False) -> str:
    """The checks every result folder passes; returns the absolute path.

    Refused: ``""``, a file, a symbolic link, a path under a file, a virtual file system,
    an unwritable place: the folder itself if it exists and is written ``in_place`` (sweep,
    tune), else the folder it is made in (simulate, reproduce and export write a temporary
    folder beside it first).
    """
    if not isinstance(out, (str, os.PathLike)) or not os.fspath(out).strip():
        fail(out, "must name a folder (an empty name would write into the current folder)")
    shown = os.fspath(out)
    path = os.path.abspath(shown)
    if os.path.islink(path):
        fail(shown, f"is a symbolic link (to {os.readlink(path)}); name the folder itself, links are not followed")
    real = os.path.realpath(path)
    for v in VIRTUAL_FS:
        if real == v or real.startswith(v + os.sep):
            fail(shown, f"is under {v}, a virtual file system; choose a folder on a disk")
    if os.path.lexists(path) and not os.path.isdir(path):
        fail(shown, "is a file, not a folder; choose another --out")
    held = held_by_temporary(real)
    if held:
        fail(shown, f"is inside {held}, the temporary folder of another dobtsmc run (moved or removed with it)")
    base = anchor(os.path.dirname(path))
    if not os.path.isdir(base):
        what = "a broken symbolic link" if os.path.islink(base) else "a file, not a folder"
        fail(shown, f"is under {base}, which is {what}")
    exists = os.path.isdir(path)
    if exists and not os.access(path, os.W_OK | os.X_OK):
        fail(shown, "cannot be written (it is not writable)")
    if not (in_place and exists) and not os.access(base, os.W_OK | os.X_OK):
        beside = ": the result is written beside it first" if exists else ""
        fail(shown, f"cannot be written ({base} is not writable{beside})")
    if exists and not in_place and os.stat(path).st_dev != os.stat(base).st_dev:
        fail(
            shown,
            "is a mount point: the result is written beside it first and cannot be moved in; name a folder inside it",
        )
    return path
