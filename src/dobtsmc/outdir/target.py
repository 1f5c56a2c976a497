"""The folder rule: may ``command`` write into ``--out``, as new, replaced (``--overwrite``) or
continued (``--resume``)?  Checked before anything runs."""

from __future__ import annotations

import os

from . import manifest
from .paths import check_path, fail, listing

__all__ = ["REPLACEABLE", "RESUMABLE", "check_target"]

REPLACEABLE = ("simulate", "reproduce", "export")  # --overwrite
RESUMABLE = ("sweep", "tune")  # --resume


def check_target(out: "str | os.PathLike", command: str, *, overwrite: bool = False, resume: bool = False) -> str:
    """Check ``out`` for ``command`` before anything runs (the rule of :mod:`dobtsmc.outdir`); returns its
    absolute path.  Raises :class:`~dobtsmc.ConfigError` (one line) if the rule refuses it."""
    path = check_path(out, in_place=command in RESUMABLE)
    shown = os.fspath(out)
    entries = sorted(os.listdir(path)) if os.path.isdir(path) else []
    if not entries:
        return path
    who = manifest.written_by(path)
    if who is None:
        why = manifest.manifest_or_why(path)[1]
        name = manifest.MANIFEST
        why = f"its {name} is not a readable manifest of dobtsmc: {why}" if why else f"it has no {name}"
        fail(
            shown,
            f"is not empty (holds {listing(entries)}) and is no earlier result of dobtsmc {command} "
            f"({why}), so neither --overwrite nor --resume may touch it; choose another --out",
        )
    if who != command and not (who == manifest.LEGACY and command in manifest.LEGACY.split(" or ")):
        fail(shown, f"holds a result of dobtsmc {who}, not of dobtsmc {command}; choose another --out")
    if resume and command in RESUMABLE:
        _check_resumable(path, shown)
        return path
    if overwrite and command in REPLACEABLE:
        _check_replaceable(path, shown)
        return path
    how = "continue it with --resume" if command in RESUMABLE else "use --overwrite to replace it"
    fail(shown, f"is not empty: it holds an earlier result of dobtsmc {command}; {how}, or choose another --out")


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
        fail(
            shown,
            f"holds {listing(sorted(odd))}, a link or special file that dobtsmc never makes; --resume writes "
            "in place and would write through it -- replace it by the file or folder itself",
        )
    outputs = (manifest.read_manifest(path) or {}).get("outputs")
    changed = [
        n
        for n, want in (outputs.items() if isinstance(outputs, dict) else ())
        if manifest.plain_name(n) and isinstance(want, dict) and os.path.lexists(os.path.join(path, n))
        if not manifest.unchanged(os.path.join(path, n), want)
    ]
    if changed:
        fail(
            shown,
            f"holds {listing(sorted(changed))}, changed since dobtsmc wrote it; --resume rewrites it: move "
            "your version away (or restore it), then --resume",
        )


def _check_replaceable(path, shown):
    foreign = manifest.foreign_entries(path)
    if foreign:
        fail(
            shown,
            f"holds {listing(foreign)}, which dobtsmc did not write there (or changed since); --overwrite "
            "replaces only an unchanged previous result folder -- move it away yourself",
        )
    cwd = os.path.realpath(os.getcwd())
    real = os.path.realpath(path)
    if cwd == real or cwd.startswith(real + os.sep):
        fail(shown, "is the current folder or holds it; --overwrite cannot replace it: run from elsewhere")
