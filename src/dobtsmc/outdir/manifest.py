"""The manifest ``.dobtsmc.json`` a command keeps in the folder it wrote: which command, and every
file it wrote with its size and SHA-256 (what ``--overwrite`` and ``--resume`` vouch for)."""

from __future__ import annotations

import hashlib
import json
import os

from .._io import atomic_write_text
from .._version import __version__
from .temporary import TMP_MARKER

__all__ = [
    "LEGACY",
    "MANIFEST",
    "foreign_entries",
    "manifest_or_why",
    "plain_name",
    "read_manifest",
    "record_outputs",
    "unchanged",
    "write_manifest",
    "written_by",
]

MANIFEST = ".dobtsmc.json"
LEGACY = "simulate or reproduce"  # a manifest of dobtsmc <= 20a8ae1 (top-level entries, no command)
_MANIFEST_MAX = 64 << 20  # bytes: a manifest lists file names and hashes, never this much


def read_manifest(folder: str) -> "dict | None":
    """The manifest of ``folder`` (``None``: none, unreadable, or not dobtsmc's)."""
    return manifest_or_why(folder)[0]


def manifest_or_why(folder: str) -> tuple:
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
    return man.get("command") if isinstance(man.get("command"), str) else LEGACY


def plain_name(n: object) -> bool:
    """``n`` is the name of an entry right in the folder (no separator, not ``.`` or ``..``)."""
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
        if plain_name(n) and os.path.isfile(full) and not os.path.islink(full):
            rec[n] = {"size": os.path.getsize(full), "sha256": _sha256(full)}
    man["outputs"] = rec
    atomic_write_text(os.path.join(folder, MANIFEST), json.dumps(man, indent=1, sort_keys=True) + "\n")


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
            if r != MANIFEST and not unchanged(full, files.get(r, False)):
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


def unchanged(full: str, want: object) -> bool:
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
    man = {"written_by": "dobtsmc", "command": command, "version": __version__}
    if listed:
        man.update(files=files, dirs=sorted(dirs))
    atomic_write_text(os.path.join(folder, MANIFEST), json.dumps(man, indent=1, sort_keys=True) + "\n")
