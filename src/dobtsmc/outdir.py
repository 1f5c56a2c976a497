"""Result folders: checked before anything runs, filled in a hidden temporary folder, moved into place.

Rules (``dobtsmc simulate`` / ``reproduce``):

* ``--out`` must name a folder: not ``""``, not a file, not under a file, not on a virtual
  file system (``/proc``, ``/sys``, ``/dev``), writable.  Checked (and a temporary folder
  created beside it) before the simulation starts.
* A new or empty folder is filled.  A non-empty one is refused unless ``overwrite``; then it
  is replaced as a whole (no stale file of an earlier run stays; one atomic swap on Linux,
  ``renameat2(RENAME_EXCHANGE)``, else two renames), but only if it holds
  nothing except what dobtsmc wrote there (listed in its ``.dobtsmc.json`` manifest, or,
  for folders of earlier versions, the usual output file names).  Anything else in it
  (a user's file, a folder where an output file would go) refuses the overwrite: existing
  data is never deleted.
* Everything is written into ``.dobtsmc-<pid>-<random>`` beside the target and renamed
  into place on success; on any failure it is removed.  Such folders whose process is
  gone (e.g. killed by SIGKILL) are removed when the next run starts there.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import sys
import tempfile
import time

from .errors import ConfigError

MANIFEST = ".dobtsmc.json"
TMP_PREFIX = ".dobtsmc-"
VIRTUAL_FS = ("/proc", "/sys", "/dev")
_LEGACY_NAMES = re.compile(r"^((tsmc|esosmc|dobtsmc)\.(csv|parquet|nc)|metrics\.json|scenario\.toml|comparison\.png)$")
_TMP_RE = re.compile(r"^\.dobtsmc-(\d+)-")
_STALE_UNOWNED_S = 3600.0  # an old-style temporary folder (no pid in its name) this old is stale


def _fail(out, why):
    raise ConfigError("--out", out, why)


def _anchor(path):
    """The nearest existing ancestor of ``path`` (which must be a folder)."""
    cur = path
    while not os.path.lexists(cur):
        parent = os.path.dirname(cur)
        if parent == cur:
            break
        cur = parent
    return cur


def check_path(out: "str | os.PathLike") -> str:
    """Checks every result folder passes (simulate, reproduce, sweep); returns the absolute path.

    Refused: ``""``, a file, a path under a file, a virtual file system, an unwritable place.
    """
    if not isinstance(out, (str, os.PathLike)) or not os.fspath(out).strip():
        _fail(out, "must name a folder (an empty name would write into the current folder)")
    shown = os.fspath(out)
    path = os.path.abspath(shown)
    real = os.path.realpath(path)
    for v in VIRTUAL_FS:
        if real == v or real.startswith(v + os.sep):
            _fail(shown, f"is under {v}, a virtual file system; choose a folder on a disk")
    if os.path.lexists(path) and not os.path.isdir(path):
        _fail(shown, "is a file, not a folder; choose another --out")
    anchor = _anchor(os.path.dirname(path))
    if not os.path.isdir(anchor):
        _fail(shown, f"is under {anchor}, which is a file, not a folder")
    if not os.access(anchor, os.W_OK | os.X_OK):
        _fail(shown, f"cannot be written ({anchor} is not writable)")
    return path


def check_target(out: "str | os.PathLike", *, overwrite: bool = False) -> str:
    """Check ``out`` before anything runs; returns its absolute path.  Raises ConfigError."""
    path = check_path(out)
    shown = os.fspath(out)
    if os.path.isdir(path):
        entries = sorted(os.listdir(path))
        if entries and not overwrite:
            more = f" and {len(entries) - 3} more" if len(entries) > 3 else ""
            _fail(
                shown,
                f"is not empty (holds {', '.join(entries[:3])}{more}); use --overwrite to replace "
                "a previous result folder, or choose another --out",
            )
        if entries:
            foreign = _foreign_entries(path, entries)
            if foreign:
                _fail(
                    shown,
                    f"holds {', '.join(foreign[:3])}, which dobtsmc did not write there; --overwrite "
                    "replaces only a previous result folder -- move it away yourself",
                )
    return path


def _foreign_entries(path, entries):
    """Entries of ``path`` that are not outputs of an earlier dobtsmc run (by manifest or name)."""
    listed = {}
    try:
        with open(os.path.join(path, MANIFEST)) as fh:
            listed = json.load(fh).get("entries", {})
    except (OSError, ValueError, AttributeError):
        listed = {}
    foreign = []
    for name in entries:
        full = os.path.join(path, name)
        kind = "dir" if os.path.isdir(full) and not os.path.islink(full) else "file"
        if name == MANIFEST:
            continue
        if listed.get(name) == kind or (not listed and kind == "file" and _LEGACY_NAMES.match(name)):
            continue
        foreign.append(name + ("/" if kind == "dir" else ""))
    return foreign


def _exchange(a, b):
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); ``False`` where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    rc = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return rc == 0


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(folder: str) -> list:
    """Remove ``.dobtsmc-*`` temporary folders in ``folder`` left by runs that no longer exist."""
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    removed = []
    now = time.time()
    for name in names:
        full = os.path.join(folder, name)
        if not name.startswith(TMP_PREFIX) or not os.path.isdir(full) or os.path.islink(full):
            continue
        m = _TMP_RE.match(name)
        try:
            stale = (not _pid_alive(int(m.group(1)))) if m else now - os.path.getmtime(full) > _STALE_UNOWNED_S
        except OSError:
            continue
        if stale:
            shutil.rmtree(full, ignore_errors=True)
            removed.append(full)
    return removed


class OutputFolder:
    """Write into a hidden temporary folder; move into place only on success.

    Parameters
    ----------
    out : path
        The result folder (see the module docstring for what is refused).
    overwrite : bool
        Replace a non-empty previous result folder as a whole.

    Nothing half-written is left behind if anything fails; :meth:`commit` raises
    :class:`~dobtsmc.ConfigError` (one line) if the folder cannot be put in place.
    """

    def __init__(self, out: "str | os.PathLike", *, overwrite: bool = False) -> None:
        self.shown = os.fspath(out) if isinstance(out, (str, os.PathLike)) else out
        self.out = check_target(out, overwrite=overwrite)
        self.overwrite = overwrite
        self.anchor = _anchor(os.path.dirname(self.out))
        self.cleaned = clean_stale(self.anchor)
        try:
            self.tmp = tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{os.getpid()}-", dir=self.anchor)
        except OSError as exc:
            _fail(self.shown, f"cannot be written ({exc.strerror or exc})")

    def path(self, name: str) -> str:
        return os.path.join(self.tmp, name)

    def files(self) -> list:
        """``[(name, bytes)]`` of what is in the folder (top level; folders summed)."""
        out = []
        for name in sorted(os.listdir(self.tmp)):
            full = os.path.join(self.tmp, name)
            size = (
                os.path.getsize(full)
                if not os.path.isdir(full)
                else sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(full) for f in fs)
            )
            out.append((name, size))
        return out

    def _write_manifest(self):
        entries = {n: ("dir" if os.path.isdir(self.path(n)) else "file") for n in os.listdir(self.tmp)}
        with open(self.path(MANIFEST), "w") as fh:
            json.dump({"written_by": "dobtsmc", "entries": entries}, fh, indent=1)

    def commit(self) -> None:
        """Move the finished folder into place (replacing an allowed previous one)."""
        try:
            self._write_manifest()
            os.makedirs(os.path.dirname(self.out), exist_ok=True)
            old = None
            if os.path.isdir(self.out):
                if os.listdir(self.out):
                    check_target(self.shown, overwrite=self.overwrite)  # filled meanwhile?
                    os.chmod(self.tmp, 0o755)
                    if _exchange(self.tmp, self.out):  # one atomic swap: the new folder in, the old one out
                        shutil.rmtree(self.tmp, ignore_errors=True)
                        return
                    old = tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{os.getpid()}-old-", dir=os.path.dirname(self.out))
                    os.replace(self.out, os.path.join(old, "previous"))
                else:
                    os.rmdir(self.out)
            try:
                self._move_into_place()
            except OSError:
                if old is not None:  # put the previous folder back
                    os.replace(os.path.join(old, "previous"), self.out)
                raise
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        except ConfigError:
            self.discard()
            raise
        except OSError as exc:
            self.discard()
            _fail(self.shown, f"could not be written ({exc.strerror or exc}); nothing was written")

    def _move_into_place(self):
        os.chmod(self.tmp, 0o755)  # mkdtemp made it private
        try:
            os.rename(self.tmp, self.out)
        except OSError as exc:
            if exc.errno != errno.EXDEV:
                raise
            shutil.copytree(self.tmp, self.out)
            shutil.rmtree(self.tmp, ignore_errors=True)

    def discard(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, et, ev, tb):
        if et is None:
            self.commit()
            return False
        self.discard()
        if isinstance(ev, OSError):  # a full disk, a vanished folder: one line, nothing half-written
            _fail(self.shown, f"could not be written ({ev.strerror or ev}); nothing was written")
        return False
