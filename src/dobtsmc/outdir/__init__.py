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
  when the sweep ends (the lock is an exclusive ``flock``, released by the kernel when the
  process ends, even by SIGKILL).

The package, one job per module: :mod:`.paths` (the checks on the path itself), :mod:`.target`
(the rule: new, ``--overwrite`` or ``--resume``), :mod:`.manifest` (``.dobtsmc.json``: what a
command wrote), :mod:`.temporary` (temporary folders and their markers), :mod:`.moves` (a finished
folder moved into place), :mod:`.folder` (:class:`OutputFolder`: simulate, reproduce, export),
:mod:`.store` (the resumable store of sweep and tune and its ``flock`` on ``.lock``),
:mod:`.signals` (Ctrl-C and SIGTERM held back over a block).
"""

from __future__ import annotations

from .folder import OutputFolder
from .manifest import MANIFEST, foreign_entries, read_manifest, record_outputs, write_manifest, written_by
from .paths import VIRTUAL_FS, check_path
from .signals import signals_deferred
from .store import LOCK_NAME, abandon_store, open_store, store_lock
from .target import REPLACEABLE, RESUMABLE, check_target
from .temporary import TMP_MARKER, TMP_PREFIX, clean_stale, make_temporary

__all__ = [
    "LOCK_NAME",
    "MANIFEST",
    "REPLACEABLE",
    "RESUMABLE",
    "TMP_MARKER",
    "TMP_PREFIX",
    "VIRTUAL_FS",
    "OutputFolder",
    "abandon_store",
    "check_path",
    "check_target",
    "clean_stale",
    "foreign_entries",
    "make_temporary",
    "open_store",
    "read_manifest",
    "record_outputs",
    "signals_deferred",
    "store_lock",
    "write_manifest",
    "written_by",
]
