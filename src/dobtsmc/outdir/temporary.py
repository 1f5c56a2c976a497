"""Temporary folders: made beside ``--out``, known by a marker file of their own inside them (never
by their name or age), and removed by a later run only when that marker says they are this
machine's, made right there, by a process that has ended."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import tempfile

from .._io import file_mode

__all__ = [
    "TMP_MARKER",
    "TMP_PREFIX",
    "clean_stale",
    "held_by_temporary",
    "make_temporary",
    "mark",
    "read_marker",
    "remove_temporary",
]

TMP_MARKER = ".dobtsmc-temporary.json"
TMP_PREFIX = ".dobtsmc-"


def read_marker(folder: str) -> "dict | None":
    """The temporary-folder marker in ``folder`` (a plain file, not a link, of dobtsmc's), or ``None``."""
    path = os.path.join(folder, TMP_MARKER)
    if os.path.islink(path) or not os.path.isfile(path):
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            m = json.load(fh)
    except (OSError, ValueError):
        return None
    return m if isinstance(m, dict) and m.get("dobtsmc") == "temporary" else None


def held_by_temporary(real: str) -> "str | None":
    """The temporary folder of another process (by its marker) that holds ``real``, or ``None``.
    (This process's own may: reproduce runs its Fig. 6 sweep inside its temporary folder.)"""
    cur = os.path.dirname(real)
    while True:
        m = read_marker(cur)
        if m is not None and m.get("pid") != os.getpid():
            return cur
        if os.path.dirname(cur) == cur:
            return None
        cur = os.path.dirname(cur)


def _boot_id():
    try:
        with open("/proc/sys/kernel/random/boot_id") as fh:
            return fh.read().strip()
    except OSError:
        return None


def _start_time(pid):
    """The start time of process ``pid`` (clock ticks since boot; ``None`` where unknown)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return int(fh.read().rsplit(")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _owner_gone(marker):
    """The process that made a temporary folder has ended (on this machine, since this boot)."""
    pid = marker.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return False
    if marker.get("boot") is not None and _boot_id() is not None and marker["boot"] != _boot_id():
        return True  # rebooted since: every process of then has ended
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass
    start = _start_time(pid)
    return start is not None and marker.get("start") is not None and start != marker["start"]  # pid reused


def make_temporary(anchor: str, command: str) -> str:
    """A new temporary folder in ``anchor`` (the user's umask), with its marker inside."""
    tmp = tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{command}-", dir=anchor)
    try:
        os.chmod(tmp, file_mode(0o777))  # mkdtemp makes it 0700
        mark(tmp, command)
    except OSError:  # a full disk: the marker could not be written; nothing of this process may stay behind
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp


def mark(tmp: str, command: str) -> None:
    """Write (or rewrite) the marker that makes ``tmp`` a temporary folder of this process."""
    marker = {
        "dobtsmc": "temporary",
        "command": command,
        "path": os.path.realpath(tmp),
        "host": socket.gethostname(),
        "boot": _boot_id(),
        "pid": os.getpid(),
        "start": _start_time(os.getpid()),
    }
    with open(os.path.join(tmp, TMP_MARKER), "w") as fh:
        json.dump(marker, fh)


def remove_temporary(tmp: str, command: str = "dobtsmc") -> None:
    """Remove the temporary folder ``tmp``, its marker last (written first if it has none): a run
    killed midway leaves a marked folder, which a later run removes, never an unknown one."""
    if not os.path.isdir(tmp) or os.path.islink(tmp):
        return
    with contextlib.suppress(OSError):
        if not os.path.isfile(os.path.join(tmp, TMP_MARKER)):
            mark(tmp, command)
    with contextlib.suppress(OSError):
        for name in os.listdir(tmp):
            full = os.path.join(tmp, name)
            if name == TMP_MARKER:
                continue
            if os.path.isdir(full) and not os.path.islink(full):
                shutil.rmtree(full, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    os.unlink(full)
    shutil.rmtree(tmp, ignore_errors=True)


def _stale(full):
    """``full`` is a temporary folder made right there on this machine by a process that has ended."""
    if os.path.islink(full):
        return False
    m = read_marker(full)
    if m is None:
        return False
    ours = m.get("path") == os.path.realpath(full) and m.get("host") == socket.gethostname()
    return ours and _owner_gone(m)


def clean_stale(folder: str) -> list:
    """Remove the temporary folders in ``folder`` whose marker says they are dobtsmc's, made
    right there on this machine, by a process that has ended (e.g. killed by SIGKILL)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    removed = []
    for name in sorted(names):
        full = os.path.join(folder, name)
        if os.path.isdir(full) and _stale(full):
            remove_temporary(full)
            removed.append(full)
    return removed
