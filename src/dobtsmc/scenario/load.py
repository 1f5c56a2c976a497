"""Reading scenarios: the built-in files, a user's TOML file and the files it builds on (``base``).

A file's ``base`` names a built-in scenario or another TOML file, relative to the file that names it;
a chain of files is read from the last one back, each file's keys over the one it builds on (tables
merged key by key), and a chain that returns to a file is refused, naming the files.  ``plant.file``
is relative to the file that sets it.  What this module returns is the user's data over no built-in:
:func:`dobtsmc.scenario.merge.resolve` merges it into its built-in base and checks every key.
"""

from __future__ import annotations

import copy
import difflib
import functools
import os
import tomllib
from importlib import resources

from ..controllers.params import fill_defaults
from ..errors import ConfigError

__all__ = [
    "NESTED",
    "builtin_names",
    "suggest",
    "builtin_file",
    "read_builtin",
    "builtin_data",
    "overlay",
    "parse_toml_text",
    "is_file_base",
    "read_chain",
    "user_data",
]

NESTED = "arrays or tables nested too deeply (Python's recursion limit)"


@functools.lru_cache(maxsize=None)
def _builtin_names():
    return tuple(
        sorted(p.name[:-5] for p in resources.files("dobtsmc.scenarios").iterdir() if p.name.endswith(".toml"))
    )


def builtin_names() -> list:
    """Names of the built-in scenarios."""
    return list(_builtin_names())


def suggest(word: object, choices) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices`` (difflib), else ``""``."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


@functools.lru_cache(maxsize=None)
def builtin_file(name: str) -> dict:
    """The built-in scenario file ``name`` as written (its own keys, its ``base`` not read; cached: not to change)."""
    return tomllib.loads((resources.files("dobtsmc.scenarios") / f"{name}.toml").read_text())


def read_builtin(name: str) -> dict:
    """A fresh copy of the built-in scenario ``name`` as read (before any override)."""
    return copy.deepcopy(builtin_data(name))


@functools.lru_cache(maxsize=None)
def builtin_data(name: str) -> dict:
    """The built-in scenario ``name`` as read (cached: the caller must not change it; :func:`read_builtin` copies)."""
    path = resources.files("dobtsmc.scenarios") / f"{name}.toml"
    if not path.is_file():
        raise ConfigError("scenario", name, f"is neither a file nor a built-in scenario ({', '.join(builtin_names())})")
    data = tomllib.loads(path.read_text())
    if "base" in data:  # a built-in variant (numerical-tracking): its keys over another built-in's
        data = overlay(read_builtin(data.pop("base")), data)
    return fill_defaults(data)  # a controller key the file leaves out: its row's default


def overlay(base: dict, over: dict) -> dict:
    """``base`` with ``over``'s keys set (tables merged key by key), in place."""
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            overlay(base[k], v)
        else:
            base[k] = v
    return base


def parse_toml_text(text, where) -> dict:
    """The TOML ``text`` of the file ``where`` (one line naming it for text that is not TOML)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("scenario", where, f"is not valid TOML ({exc})") from None
    except ValueError as exc:  # an integer beyond Python's digit limit (sys.get_int_max_str_digits)
        raise ConfigError("scenario", where, f"cannot be read: {str(exc).splitlines()[0]}") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise ConfigError("scenario", where, f"cannot be read: {NESTED}") from None


def _read_file(path: str) -> dict:
    """One scenario file's own data, ``plant.file`` and ``reference.table`` made relative to the current folder."""
    try:
        with open(path, "rb") as fh:
            text = fh.read().decode()
    except OSError as exc:
        raise ConfigError("scenario", str(path), f"cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(
            "scenario",
            str(path),
            f"is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at position {exc.start}); save it as UTF-8",
        ) from None
    user = parse_toml_text(text, str(path))
    for table, key in (("plant", "file"), ("reference", "table")):
        pf = user.get(table, {}).get(key) if isinstance(user.get(table), dict) else None
        if isinstance(pf, str) and pf and not os.path.isabs(pf):  # relative to the scenario file
            user[table][key] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), pf))
    return user


def is_file_base(base: object) -> bool:
    """Whether a ``base`` value names a file (not a built-in scenario): anything but a built-in's name."""
    return isinstance(base, str) and base not in builtin_names()


def read_chain(path: str) -> dict:
    """The data of the file ``path`` over the files it builds on (``base = "other.toml"``, relative to the
    file that names it), down to a built-in ``base`` (kept) or none.  The scenario's ``name`` is the first
    file's (or its file name: :func:`~dobtsmc.scenario.merge.resolve`), not a file's it builds on."""
    files, seen = [os.path.abspath(path)], [os.path.realpath(path)]
    layers = [_read_file(path)]
    while is_file_base(layers[-1].get("base")):
        name = layers[-1].pop("base")
        parent = os.path.join(os.path.dirname(files[-1]), name)
        if not os.path.isfile(parent):
            raise ConfigError(
                "base",
                name,
                f"(in {files[-1]}) must be a built-in scenario ({', '.join(builtin_names())}) or a TOML file "
                f"relative to it; {parent}: no such file{suggest(name, builtin_names())}",
            )
        if os.path.realpath(parent) in seen:
            start = seen.index(os.path.realpath(parent))
            loop = " -> ".join(os.path.basename(f) for f in files[start:] + [parent])
            raise ConfigError("base", name, f"makes a cycle of scenario files: {loop} (in {os.path.dirname(parent)})")
        files.append(os.path.abspath(parent))
        seen.append(os.path.realpath(parent))
        layers.append(_read_file(parent))
    merged = layers[-1]
    for layer in reversed(layers[:-1]):
        merged = overlay(merged, copy.deepcopy(layer))
    if "name" not in layers[0]:
        merged.pop("name", None)
    return merged


def user_data(source) -> tuple:
    """The user's own data (before the built-in base is merged in) and where it came from (for messages, the name)."""
    if isinstance(source, dict):
        return copy.deepcopy(source), "scenario"
    if isinstance(source, (str, os.PathLike)) and os.path.isfile(source):
        return read_chain(os.fspath(source)), str(source)
    if isinstance(source, str) and source in builtin_names():
        return {"base": source}, source
    if isinstance(source, (str, os.PathLike)) and os.path.exists(source):  # a folder, a device, a pipe
        raise ConfigError("scenario", str(source), "is not a regular file: give a TOML file or a built-in name")
    if isinstance(source, str) and (source.endswith(".toml") or os.sep in source):
        raise ConfigError("scenario", str(source), "no such file")
    raise ConfigError(
        "scenario",
        str(source),
        f"is neither a file nor a built-in scenario "
        f"({', '.join(builtin_names())}){suggest(str(source), builtin_names())}",
    )
