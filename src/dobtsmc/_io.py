"""Atomic file writing: nothing half-written is ever left behind."""
from __future__ import annotations

import os
import tempfile


def atomic_write(path, writer, suffix=".part"):
    """Call ``writer(tmp_path)`` on a hidden temporary file beside ``path``, then rename it into place.

    On any error the temporary file is removed and ``path`` is untouched.
    """
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".", suffix=suffix)
    os.close(fd)
    try:
        writer(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text):
    """Write ``text`` to ``path`` atomically."""
    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)

    atomic_write(path, write)
