"""Moving a finished temporary folder into place: renamed, filled into an empty folder entry by entry
(never replacing an entry another run put there meanwhile), or swapped with the previous result."""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import sys

from . import manifest
from .paths import fail, listing
from .temporary import make_temporary, remove_temporary

__all__ = ["exchange", "fill", "move", "rename_new", "replace"]


def move(src: str, dst: str) -> None:
    """Rename ``src`` to ``dst`` (copied, then removed, across file systems)."""
    try:
        os.rename(src, dst)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        shutil.copytree(src, dst, symlinks=True)
        shutil.rmtree(src, ignore_errors=True)


def fill(tmp: str, out: str) -> None:
    """Move ``tmp``'s entries into the empty folder ``out`` (the manifest last); all moved back on failure."""
    names = sorted(os.listdir(tmp), key=lambda n: (n == manifest.MANIFEST, n))
    moved = []
    try:
        for name in names:
            moved.append(name)
            rename_new(os.path.join(tmp, name), os.path.join(out, name))
    except BaseException:
        for name in moved:
            with contextlib.suppress(OSError):
                if os.path.lexists(os.path.join(out, name)) and not os.path.lexists(os.path.join(tmp, name)):
                    os.rename(os.path.join(out, name), os.path.join(tmp, name))
        raise
    os.rmdir(tmp)


def rename_new(src: str, dst: str) -> None:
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


def exchange(a: str, b: str) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); ``False`` where unsupported."""
    return _renameat2(a, b, 2) == 0


def replace(tmp: str, out: str, command: str) -> None:
    """Replace the (checked) previous result folder ``out`` by ``tmp`` as a whole."""
    if exchange(tmp, out):  # one atomic swap: the new folder in, the old one out (now at ``tmp``)
        added = manifest.foreign_entries(tmp)  # a file saved into it since it was checked
        if added:
            if not exchange(tmp, out):  # pragma: no cover - the same swap just worked
                os.rename(tmp, tmp + "-previous")  # never discarded with the temporary
                fail(out, f"changed while it was being replaced ({listing(added)}); it is kept as {tmp}-previous")
            fail(out, f"changed while it was being replaced ({listing(added)}); nothing was replaced")
        remove_temporary(tmp, command)  # the previous folder, marked first
        return
    old = make_temporary(os.path.dirname(out), command)
    os.replace(out, os.path.join(old, "previous"))
    try:
        move(tmp, out)
    except OSError:
        os.replace(os.path.join(old, "previous"), out)  # put the previous folder back
        raise
    remove_temporary(old, command)
