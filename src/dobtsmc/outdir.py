"""The one output-folder rule of every command that writes (simulate, reproduce, export, sweep, tune).

* ``--out`` must name a folder: not ``""``, not a file, not under a file, not on a virtual
  file system (``/proc``, ``/sys``, ``/dev``), writable, and **not a symbolic link** (a link
  is refused, never followed or replaced: name its target instead; links higher up the
  path are followed as usual), not inside another process's temporary folder (it would be
  moved or removed with it), and for simulate, reproduce and export not a mount point (the
  result, written beside it, could not be moved in).  All of this is checked before anything runs.
* ``--out`` must be new or empty, or a folder the **same command** wrote before, known by
  the manifest ``.dobtsmc.json`` it keeps there (``{"written_by": "dobtsmc", "command": ...,
  "files": {path: {size, sha256}}, "dirs": [...]}``).  A non-empty folder without it (a
  user's folder), or with another command's, is refused -- with ``--overwrite`` and
  ``--resume`` too.
* ``--overwrite`` (simulate, reproduce, export) replaces such a folder as a whole, only if
  it holds nothing but what the command wrote: any other file or folder anywhere in it, a
  changed file, a link, refuses with one line naming it.  It never replaces the current
  folder or one holding it.
* ``--resume`` (sweep, tune: they are resume-only, their folders hold expensive runs, so
  deleting one is left to the user) continues only a folder the same command started, and
  none holding a link, FIFO or device anywhere: it writes in place, through it otherwise;
  nor one where a result it rewrites (recorded by :func:`record_outputs`) was changed since.
  Only such a folder itself must be writable; the others need the folder they are made in.
  A run stopped before anything worth resuming removes only what it made
  (:func:`abandon_store`).
* simulate, reproduce and export write into a temporary folder beside ``--out`` and move it
  into place on success (into an existing empty folder entry by entry, never replacing
  an entry another run put there meanwhile, so the folder itself, its mode and a shell
  inside it stay); on failure it is removed.  SIGINT and SIGTERM during the move take
  effect once it is complete; a file saved into a folder while ``--overwrite`` swaps it
  out makes it swap back and refuse.  A temporary
  folder is known by its own marker file inside it (:data:`TMP_MARKER`: its path, host,
  boot and owner process), never by its name or age, and removed by a later run only when
  that marker says it is ours and its owner process is gone.
* Folders and files get the user's umask (no 0700 folders); a sweep's ``.lock`` is removed
  when the sweep ends.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import shutil
import socket
import stat
import sys
import tempfile
from collections.abc import Iterator

from ._io import atomic_write_text, file_mode
from .errors import ConfigError

MANIFEST = ".dobtsmc.json"
TMP_MARKER = ".dobtsmc-temporary.json"
TMP_PREFIX = ".dobtsmc-"
LOCK_NAME = ".lock"
VIRTUAL_FS = ("/proc", "/sys", "/dev")
REPLACEABLE = ("simulate", "reproduce", "export")  # --overwrite
RESUMABLE = ("sweep", "tune")  # --resume
_LEGACY = "simulate or reproduce"  # a manifest of dobtsmc <= 20a8ae1 (top-level entries, no command)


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


def check_path(out: "str | os.PathLike", *, in_place: bool = False) -> str:
    """The checks every result folder passes; returns the absolute path.

    Refused: ``""``, a file, a symbolic link, a path under a file, a virtual file system,
    an unwritable place: the folder itself if it exists and is written ``in_place`` (sweep,
    tune), else the folder it is made in (simulate, reproduce and export write a temporary
    folder beside it first).
    """
    if not isinstance(out, (str, os.PathLike)) or not os.fspath(out).strip():
        _fail(out, "must name a folder (an empty name would write into the current folder)")
    shown = os.fspath(out)
    path = os.path.abspath(shown)
    if os.path.islink(path):
        _fail(shown, f"is a symbolic link (to {os.readlink(path)}); name the folder itself, links are not followed")
    real = os.path.realpath(path)
    for v in VIRTUAL_FS:
        if real == v or real.startswith(v + os.sep):
            _fail(shown, f"is under {v}, a virtual file system; choose a folder on a disk")
    if os.path.lexists(path) and not os.path.isdir(path):
        _fail(shown, "is a file, not a folder; choose another --out")
    held = _held_by_temporary(real)
    if held:
        _fail(shown, f"is inside {held}, the temporary folder of another dobtsmc run (moved or removed with it)")
    anchor = _anchor(os.path.dirname(path))
    if not os.path.isdir(anchor):
        what = "a broken symbolic link" if os.path.islink(anchor) else "a file, not a folder"
        _fail(shown, f"is under {anchor}, which is {what}")
    exists = os.path.isdir(path)
    if exists and not os.access(path, os.W_OK | os.X_OK):
        _fail(shown, "cannot be written (it is not writable)")
    if not (in_place and exists) and not os.access(anchor, os.W_OK | os.X_OK):
        beside = ": the result is written beside it first" if exists else ""
        _fail(shown, f"cannot be written ({anchor} is not writable{beside})")
    if exists and not in_place and os.stat(path).st_dev != os.stat(anchor).st_dev:
        _fail(
            shown,
            "is a mount point: the result is written beside it first and cannot be moved in; name a folder inside it",
        )
    return path


_MANIFEST_MAX = 64 << 20  # bytes: a manifest lists file names and hashes, never this much


def _held_by_temporary(real):
    """The temporary folder of another process (by its marker) that holds ``real``, or ``None``.
    (This process's own may: reproduce runs its Fig. 6 sweep inside its temporary folder.)"""
    cur = os.path.dirname(real)
    while True:
        marker = os.path.join(cur, TMP_MARKER)
        if os.path.isfile(marker) and not os.path.islink(marker):
            try:
                with open(marker, encoding="utf-8") as fh:
                    m = json.load(fh)
            except (OSError, ValueError):
                m = None
            if isinstance(m, dict) and m.get("dobtsmc") == "temporary" and m.get("pid") != os.getpid():
                return cur
        if os.path.dirname(cur) == cur:
            return None
        cur = os.path.dirname(cur)


def read_manifest(folder: str) -> "dict | None":
    """The manifest of ``folder`` (``None``: none, unreadable, or not dobtsmc's)."""
    return _manifest(folder)[0]


def _manifest(folder):
    """``(manifest or None, why not)``: ``why`` is ``""`` when there is no manifest file at all."""
    full = os.path.join(folder, MANIFEST)
    if not os.path.lexists(full):
        return None, ""
    if os.path.islink(full) or not os.path.isfile(full):
        return None, "a link" if os.path.islink(full) else "not a file"
    if os.path.getsize(full) > _MANIFEST_MAX:
        return None, "too large"
    try:
        with open(full, encoding="utf-8") as fh:
            man = json.load(fh)
    except (OSError, ValueError):
        return None, "not valid JSON"
    if not isinstance(man, dict) or man.get("written_by") != "dobtsmc":
        return None, "not written by dobtsmc"
    return man, ""


def written_by(folder: str) -> "str | None":
    """Which command wrote ``folder`` (by its manifest); ``None`` if none did."""
    man = read_manifest(folder)
    if man is None:
        return None
    return man.get("command") if isinstance(man.get("command"), str) else _LEGACY


def _listing(entries):
    """The first three names (bytes that are no UTF-8 shown as ``\\xff``), and how many more."""
    more = f" and {len(entries) - 3} more" if len(entries) > 3 else ""
    return ", ".join(os.fsencode(e).decode("utf-8", "backslashreplace") for e in entries[:3]) + more


def check_target(out: "str | os.PathLike", command: str, *, overwrite: bool = False, resume: bool = False) -> str:
    """Check ``out`` for ``command`` before anything runs (the rule of this module); returns its
    absolute path.  Raises :class:`ConfigError` (one line) if the rule refuses it."""
    path = check_path(out, in_place=command in RESUMABLE)
    shown = os.fspath(out)
    entries = sorted(os.listdir(path)) if os.path.isdir(path) else []
    if not entries:
        return path
    who = written_by(path)
    if who is None:
        why = _manifest(path)[1]
        why = f"its {MANIFEST} is not a readable manifest of dobtsmc: {why}" if why else f"it has no {MANIFEST}"
        _fail(
            shown,
            f"is not empty (holds {_listing(entries)}) and is no earlier result of dobtsmc {command} "
            f"({why}), so neither --overwrite nor --resume may touch it; choose another --out",
        )
    if who != command and not (who == _LEGACY and command in _LEGACY.split(" or ")):
        _fail(shown, f"holds a result of dobtsmc {who}, not of dobtsmc {command}; choose another --out")
    if resume and command in RESUMABLE:
        _check_resumable(path, shown)
        return path
    if overwrite and command in REPLACEABLE:
        _check_replaceable(path, shown)
        return path
    how = "continue it with --resume" if command in RESUMABLE else "use --overwrite to replace it"
    _fail(shown, f"is not empty: it holds an earlier result of dobtsmc {command}; {how}, or choose another --out")


def _check_resumable(path, shown):
    """A resumed folder is written in place: a link (or a FIFO, a device) anywhere in it would
    make a write land in, or truncate, something else (a user's file, a user's folder)."""
    odd = []
    for root, subdirs, names in os.walk(path):
        for n in subdirs + names:
            full = os.path.join(root, n)
            if os.path.islink(full) or not (os.path.isdir(full) or os.path.isfile(full)):
                odd.append(os.path.relpath(full, path))
    if odd:
        _fail(
            shown,
            f"holds {_listing(sorted(odd))}, a link or special file that dobtsmc never makes; --resume writes "
            "in place and would write through it -- replace it by the file or folder itself",
        )
    outputs = (read_manifest(path) or {}).get("outputs")
    changed = [
        n
        for n, want in (outputs.items() if isinstance(outputs, dict) else ())
        if _plain_name(n) and isinstance(want, dict) and os.path.lexists(os.path.join(path, n))
        if not _unchanged(os.path.join(path, n), want)
    ]
    if changed:
        _fail(
            shown,
            f"holds {_listing(sorted(changed))}, changed since dobtsmc wrote it; --resume rewrites it: move "
            "your version away (or restore it), then --resume",
        )


def _plain_name(n):
    return isinstance(n, str) and n not in ("", ".", "..") and os.sep not in n and (os.altsep or os.sep) not in n


def record_outputs(folder: str, names) -> None:
    """Record in ``folder``'s manifest the size and SHA-256 of the top-level files ``names`` it
    (re)writes at the end of each run (sweep, tune), so that a later ``--resume`` refuses to
    rewrite one changed since (a user's edits to ``report.md``); the others are not listed."""
    man = read_manifest(folder)
    if man is None:
        return
    rec = {}
    for n in map(os.path.basename, map(os.fspath, names)):
        full = os.path.join(folder, n)
        if _plain_name(n) and os.path.isfile(full) and not os.path.islink(full):
            rec[n] = {"size": os.path.getsize(full), "sha256": _sha256(full)}
    man["outputs"] = rec
    atomic_write_text(os.path.join(folder, MANIFEST), json.dumps(man, indent=1, sort_keys=True) + "\n")


def _check_replaceable(path, shown):
    foreign = foreign_entries(path)
    if foreign:
        _fail(
            shown,
            f"holds {_listing(foreign)}, which dobtsmc did not write there (or changed since); --overwrite "
            "replaces only an unchanged previous result folder -- move it away yourself",
        )
    cwd = os.path.realpath(os.getcwd())
    real = os.path.realpath(path)
    if cwd == real or cwd.startswith(real + os.sep):
        _fail(shown, "is the current folder or holds it; --overwrite cannot replace it: run from elsewhere")


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def foreign_entries(folder: str) -> list:
    """What in ``folder`` (at any depth) its manifest does not list as written by dobtsmc, or lists
    with other contents: a user's file or folder, a changed file, a link (``name/`` for a folder)."""
    files, dirs = _listed(folder, read_manifest(folder) or {})
    foreign = []
    for root, subdirs, names in os.walk(folder):
        rel = os.path.relpath(root, folder)
        for d in list(subdirs):
            r = os.path.normpath(os.path.join(rel, d))
            if os.path.islink(os.path.join(root, d)) or r not in dirs:
                foreign.append(r + ("" if os.path.islink(os.path.join(root, d)) else "/"))
                subdirs.remove(d)
        for n in names:
            r, full = os.path.normpath(os.path.join(rel, n)), os.path.join(root, n)
            if r != MANIFEST and not _unchanged(full, files.get(r, False)):
                foreign.append(r)
    return sorted(foreign)


def _listed(folder, man):
    """``({path: record}, {dir})`` a manifest vouches for.  A record is ``{size, sha256}``, or, in a
    manifest of dobtsmc <= 20a8ae1 (top-level file names, no hashes, written after them), a
    float: the manifest's own modification time, which a file changed since is newer than.
    Whatever is malformed vouches for nothing."""
    if "files" not in man:
        old = man.get("entries") if isinstance(man.get("entries"), dict) else {}
        when = os.path.getmtime(os.path.join(folder, MANIFEST)) if old else 0.0
        return {n: when for n, kind in old.items() if isinstance(n, str) and kind == "file"}, set()
    files = man["files"] if isinstance(man["files"], dict) else {}
    dirs = man.get("dirs") if isinstance(man.get("dirs"), list) else []
    files = {n: w for n, w in files.items() if isinstance(w, dict)}
    return files, {d for d in dirs if isinstance(d, str)}


def _unchanged(full, want):
    """``full`` is a plain file and of the size and SHA-256 that ``want`` records (or, from an
    earlier version's manifest, not modified after it)."""
    if want is False or os.path.islink(full) or not os.path.isfile(full):
        return False
    if isinstance(want, float):
        return os.path.getmtime(full) <= want
    return os.path.getsize(full) == want.get("size") and _sha256(full) == want.get("sha256")


def write_manifest(folder: str, command: str, *, listed: bool = True) -> None:
    """Write ``folder``'s manifest: ``command`` and (``listed``) every file in it with its size and
    SHA-256 (the temporary marker and the manifest itself left out)."""
    files, dirs = {}, []
    if listed:
        for root, subdirs, names in os.walk(folder):
            rel = os.path.relpath(root, folder)
            dirs += [os.path.normpath(os.path.join(rel, d)) for d in subdirs]
            for n in names:
                r = os.path.normpath(os.path.join(rel, n))
                if r not in (MANIFEST, TMP_MARKER):
                    full = os.path.join(root, n)
                    files[r] = {"size": os.path.getsize(full), "sha256": _sha256(full)}
    from . import __version__

    man = {"written_by": "dobtsmc", "command": command, "version": __version__}
    if listed:
        man.update(files=files, dirs=sorted(dirs))
    atomic_write_text(os.path.join(folder, MANIFEST), json.dumps(man, indent=1, sort_keys=True) + "\n")


# ----------------------------------------------------------------------------- temporary folders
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
    os.chmod(tmp, file_mode(0o777))  # mkdtemp makes it 0700
    _mark(tmp, command)
    return tmp


def _mark(tmp, command):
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


def _remove_temporary(tmp: str, command: str = "dobtsmc") -> None:
    """Remove the temporary folder ``tmp``, its marker last (written first if it has none): a run
    killed midway leaves a marked folder, which a later run removes, never an unknown one."""
    if not os.path.isdir(tmp) or os.path.islink(tmp):
        return
    with contextlib.suppress(OSError):
        if not os.path.isfile(os.path.join(tmp, TMP_MARKER)):
            _mark(tmp, command)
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


def _stale_marker(full):
    marker_path = os.path.join(full, TMP_MARKER)
    if os.path.islink(full) or os.path.islink(marker_path) or not os.path.isfile(marker_path):
        return False
    try:
        with open(marker_path, encoding="utf-8") as fh:
            m = json.load(fh)
    except (OSError, ValueError):
        return False
    if not isinstance(m, dict) or m.get("dobtsmc") != "temporary":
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
        if os.path.isdir(full) and _stale_marker(full):
            _remove_temporary(full)
            removed.append(full)
    return removed


# ----------------------------------------------------------------------------- simulate, reproduce, export
class OutputFolder:
    """Write into a temporary folder beside ``out``; move it into place only on success.

    Parameters
    ----------
    out : path
        The result folder (see the module docstring for what is refused).
    command : str
        The command writing it (``"simulate"``, ``"reproduce"``, ``"export"``), kept in its manifest.
    overwrite : bool
        Replace an unchanged previous result folder of ``command`` as a whole.

    Nothing half-written is left behind if anything fails; :meth:`commit` raises
    :class:`~dobtsmc.ConfigError` (one line) if the folder cannot be put in place.
    """

    def __init__(self, out: "str | os.PathLike", command: str, *, overwrite: bool = False) -> None:
        self.shown = os.fspath(out) if isinstance(out, (str, os.PathLike)) else out
        self.command = command
        self.out = check_target(out, command, overwrite=overwrite)
        self.overwrite = overwrite
        self.anchor = _anchor(os.path.dirname(self.out))
        self.cleaned = clean_stale(self.anchor)
        self.tmp = None
        try:
            with signals_deferred():  # a Ctrl-C while it is made takes effect once self.tmp names it
                self.tmp = make_temporary(self.anchor, command)
        except OSError as exc:
            _fail(self.shown, f"cannot be written ({exc.strerror or exc})")
        except KeyboardInterrupt:  # before the `with` block: nobody else would remove it
            if self.tmp is not None:
                self.discard()
            raise

    def path(self, name: str) -> str:
        return os.path.join(self.tmp, name)

    def files(self) -> list:
        """``[(name, bytes)]`` of what is in the folder (top level; folders summed)."""
        out = []
        for name in sorted(os.listdir(self.tmp)):
            full = os.path.join(self.tmp, name)
            if name in (TMP_MARKER, MANIFEST):
                continue
            size = (
                os.path.getsize(full)
                if not os.path.isdir(full)
                else sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(full) for f in fs)
            )
            out.append((name, size))
        return out

    def commit(self) -> None:
        """Move the finished folder into place (replacing an allowed previous one).

        Ctrl-C (SIGINT) and SIGTERM arriving meanwhile take effect once the folder is complete."""
        try:
            with signals_deferred(f"interrupted after {self.shown} was written in full"):
                write_manifest(self.tmp, self.command)
                check_target(self.shown, self.command, overwrite=self.overwrite)  # filled meanwhile?
                os.makedirs(os.path.dirname(self.out), exist_ok=True)
                os.unlink(self.path(TMP_MARKER))  # from here on it is the result, no temporary
                if not os.path.isdir(self.out):
                    _move(self.tmp, self.out)
                elif self.overwrite and os.listdir(self.out):
                    _replace(self.tmp, self.out, self.command)
                else:  # empty when checked; filled by another run since: refused entry by entry
                    _fill(self.tmp, self.out)
        except ConfigError:
            self.discard()
            raise
        except OSError as exc:
            self.discard()
            _fail(self.shown, f"could not be written ({exc.strerror or exc}); nothing was written")
        except BaseException:
            self.discard()
            raise

    def discard(self) -> None:
        with signals_deferred():  # a second Ctrl-C never leaves half a temporary behind
            _remove_temporary(self.tmp, self.command)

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


@contextlib.contextmanager
def signals_deferred(done: str = "interrupted") -> Iterator[None]:
    """SIGINT and SIGTERM held back while the block runs (in the main thread), delivered after it:
    a folder being moved into place is never left half-moved by Ctrl-C (and a pool being started
    never has a worker that nobody stops, :func:`dobtsmc.analysis.study.executors.run_pool`).  A Ctrl-C held back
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


def _move(src, dst):
    try:
        os.rename(src, dst)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        shutil.copytree(src, dst, symlinks=True)
        shutil.rmtree(src, ignore_errors=True)


def _fill(tmp, out):
    """Move ``tmp``'s entries into the empty folder ``out`` (the manifest last); all moved back on failure."""
    names = sorted(os.listdir(tmp), key=lambda n: (n == MANIFEST, n))
    moved = []
    try:
        for name in names:
            moved.append(name)
            _rename_new(os.path.join(tmp, name), os.path.join(out, name))
    except BaseException:
        for name in moved:
            with contextlib.suppress(OSError):
                if os.path.lexists(os.path.join(out, name)) and not os.path.lexists(os.path.join(tmp, name)):
                    os.rename(os.path.join(out, name), os.path.join(tmp, name))
        raise
    os.rmdir(tmp)


def _rename_new(src, dst):
    """Rename ``src`` to ``dst``, which must not exist (another run filling the same folder at once
    never has its files replaced): ``renameat2(RENAME_NOREPLACE)`` on Linux."""
    rc = _renameat2(src, dst, 1)
    if rc is None:  # not Linux: checked, then renamed (a small window remains)
        if os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), dst)
        os.rename(src, dst)
    elif rc != 0:
        raise OSError(rc, os.strerror(rc), dst)


def _renameat2(a, b, flags):
    """Linux ``renameat2(a, b, flags)``: ``0``, an errno, or ``None`` where unsupported."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    at_fdcwd = -100
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), flags) == 0:
        return 0
    err = ctypes.get_errno()
    return None if err in (errno.ENOSYS, errno.EINVAL) else err


def _exchange(a, b):
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); ``False`` where unsupported."""
    return _renameat2(a, b, 2) == 0


def _replace(tmp, out, command):
    """Replace the (checked) previous result folder ``out`` by ``tmp`` as a whole."""
    if _exchange(tmp, out):  # one atomic swap: the new folder in, the old one out (now at ``tmp``)
        added = foreign_entries(tmp)  # a file saved into it since it was checked
        if added:
            if not _exchange(tmp, out):  # pragma: no cover - the same swap just worked
                os.rename(tmp, tmp + "-previous")  # never discarded with the temporary
                _fail(out, f"changed while it was being replaced ({_listing(added)}); it is kept as {tmp}-previous")
            _fail(out, f"changed while it was being replaced ({_listing(added)}); nothing was replaced")
        _remove_temporary(tmp, command)  # the previous folder, marked first
        return
    old = make_temporary(os.path.dirname(out), command)
    os.replace(out, os.path.join(old, "previous"))
    try:
        _move(tmp, out)
    except OSError:
        os.replace(os.path.join(old, "previous"), out)  # put the previous folder back
        raise
    _remove_temporary(old, command)


# ----------------------------------------------------------------------------- sweep, tune
def open_store(out: "str | os.PathLike", command: str, *, resume: bool = False) -> tuple:
    """Check (:func:`check_target`) and open the resumable folder of ``command`` (``"sweep"``,
    ``"tune"``), written in place; returns ``(path, created)``.

    A new or empty folder gets the manifest that marks it as ``command``'s; a folder holding
    it is continued with ``resume`` only.  Raises :class:`ConfigError` (one line).
    """
    path = check_target(out, command, resume=resume)
    created = not os.path.lexists(path)
    try:
        os.makedirs(path, exist_ok=True)
        if written_by(path) is None:
            write_manifest(path, command, listed=False)
    except OSError as exc:
        _fail(os.fspath(out), f"cannot be written ({exc.strerror or exc})")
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


@contextlib.contextmanager
def store_lock(folder: str, what: str = "sweep") -> Iterator[None]:
    """An exclusive lock on ``folder/.lock`` while the block runs (released when the process ends,
    even by SIGKILL); the file is removed when the block ends.  A second ``what`` of the same
    folder is refused (one line) while one runs."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    path = os.path.join(folder, LOCK_NAME)
    for _ in range(5):
        try:  # never through a link (it would truncate what it points to), never a FIFO or device
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, file_mode())
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                raise OSError(errno.EINVAL, "not a plain file")
        except OSError as exc:
            _fail(folder, f"cannot take its lock {LOCK_NAME} ({exc.strerror or exc}); remove it if no {what} runs")
        fh = os.fdopen(fd, "r+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            owner = fh.read().strip() or "?"
            fh.close()
            _fail(
                folder, f"is in use by another {what} (process {owner}); wait for it to finish or choose another --out"
            )
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(fh.fileno()), os.stat(path)):
                break
        fh.close()  # the lock file was removed by a run that just ended: take the new one
    else:  # pragma: no cover - five runs ending in a row
        _fail(folder, f"is in use by another {what}; try again")
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)  # still locked: nobody else holds this file
        fh.close()
