"""Reading configuration files, and atomic file writing: nothing half-written is ever left behind."""

from __future__ import annotations

import os
import tempfile
from importlib import resources

__all__ = ["read_config", "file_mode", "atomic_write", "atomic_write_text"]


def read_config(source, key: str, package: str, builtins) -> "tuple[str, str] | None":
    """``(text, folder)`` of a TOML file, or of the built-in ``source`` of ``package``; ``None`` if neither.

    ``folder`` is where relative paths in it resolve (the file's folder; the current one for
    a built-in).  A file that cannot be read or is not UTF-8 is a :class:`ConfigError` on ``key``.
    """
    from .errors import ConfigError

    src = os.fspath(source)
    if os.path.isfile(src):
        try:
            with open(src, "rb") as fh:
                return fh.read().decode(), os.path.dirname(os.path.abspath(src))
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(key, src, f"cannot be read ({exc})") from None
    if src in builtins:
        return (resources.files(package) / f"{src}.toml").read_text(), os.getcwd()
    if os.path.exists(src):  # a folder, a device (/dev/zero), a pipe: never read
        raise ConfigError(key, src, "is not a regular file: give a TOML file or a built-in name")
    return None


def file_mode(full: int = 0o666) -> int:
    """``full`` masked by the process's umask: the mode ``open``/``mkdir`` give a new file/folder."""
    try:
        with open("/proc/self/status") as fh:  # read without changing it (os.umask sets it)
            for line in fh:
                if line.startswith("Umask:"):
                    return full & ~int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return full & ~mask


def atomic_write(path, writer, suffix=".part"):
    """Call ``writer(tmp_path)`` on a hidden temporary file beside ``path``, then rename it into place.

    On any error the temporary file is removed and ``path`` is untouched.
    """
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".", suffix=suffix)
    os.close(fd)
    try:
        writer(tmp)
        os.chmod(tmp, file_mode())  # mkstemp makes it 0600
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
