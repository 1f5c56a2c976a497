"""A user's plant file: its declared parameters, its import, and the checks of ``f`` and ``g`` before and
after compiling (one line naming the file, the line and the value, never a numba traceback)."""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from ..errors import ConfigError
from .base import Param, PlantModel, load_user_module

__all__ = [
    "exception_text",
    "where_in_file",
    "declared_params",
    "user_module",
    "check_user_functions",
    "with_declared_scale",
    "check_user_plant",
    "explain_compile_error",
    "explain_runtime_error",
]


def declared_params(file, f="f", g="g") -> tuple:
    """``(params, f_params, g_params)`` a user plant file declares: the keyword arguments of ``f`` and
    ``g`` after ``(x, t)``, each with its nominal value as the default (one default per name).

    ``params`` is in the fixed order of the plant (``f``'s, then ``g``'s that ``f`` has not).
    A file that is not there yet declares none (:func:`plant_model` reports it).
    """
    if not isinstance(file, str) or not file or not os.path.isfile(file):
        return (), (), ()
    file = os.path.abspath(file)
    if not all(isinstance(k, str) and k.isidentifier() for k in (f, g)):
        return (), (), ()
    mod = _import_user(file)
    values, own = {}, {}
    for k, name in (("f", f), ("g", g)):
        fn = getattr(mod, name, None)
        if not callable(fn):
            raise ConfigError(f"plant.{k}", name, f"must be a function defined in {file}")
        own[k] = _own_params(file, k, name, getattr(fn, "py_func", fn), values)
    params = tuple(Param(q, values[q]) for q in dict.fromkeys(own["f"] + own["g"]))
    return params, own["f"], own["g"]


def _own_params(file, k, name, fn, values):
    """The parameter names of ``fn(x, t, name=default, ...)``, their defaults checked into ``values``."""
    import inspect

    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return ()
    code = getattr(fn, "__code__", None)
    where = f"{file}:{code.co_firstlineno}" if code else file
    args = list(sig.parameters.values())
    shape = f"{name}{sig}"
    if len(args) < 2 or any(a.kind not in (a.POSITIONAL_ONLY, a.POSITIONAL_OR_KEYWORD) for a in args[:2]):
        raise ConfigError(f"plant.{k}", where, f"{shape} must take (x, t) and then the plant's parameters")
    if any(a.default is not a.empty for a in args[:2]):
        raise ConfigError(f"plant.{k}", where, f"{shape}: x and t take no default")
    own = []
    for a in args[2:]:
        if a.kind != a.POSITIONAL_OR_KEYWORD:
            raise ConfigError(f"plant.{k}", where, f"{shape}: parameter '{a.name}' must be a plain keyword argument")
        d = a.default
        if d is a.empty:
            raise ConfigError(
                f"plant.{k}",
                where,
                f"{shape}: parameter '{a.name}' has no default (its nominal value, e.g. {a.name}=0.5)",
            )
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d):
            raise ConfigError(f"plant.{k}", where, f"{shape}: the default of '{a.name}' must be a finite number")
        if a.name in values and float(values[a.name]) != float(d):
            raise ConfigError(
                f"plant.{k}",
                where,
                f"{shape}: '{a.name}' = {d!r} conflicts with its default {values[a.name]!r} in the other function "
                "(a parameter has one nominal value)",
            )
        values[a.name] = float(d)
        own.append(a.name)
    return tuple(own)


def user_module(pm) -> object:
    """The user's plant file imported in plain Python (cached per file content)."""
    return _import_user(pm.file)


def _import_user(file):
    import hashlib

    with open(file, "rb") as fh:
        key = (file, hashlib.sha256(fh.read()).hexdigest())
    if key in _USER_MODULES:
        return _USER_MODULES[key]
    try:
        mod = load_user_module("dobtsmc_user_check", file, register=False)  # from its text, never a .pyc
    except BaseException as exc:  # the user's own code: report, do not crash
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise ConfigError(
            "plant.file", where_in_file(file, exc), f"could not be imported ({exception_text(exc)})"
        ) from None
    _USER_MODULES.clear()
    _USER_MODULES[key] = mod
    return mod


_USER_MODULES = {}


def exception_text(exc) -> str:
    """``Type: first line of the message`` of an exception raised by a user's file."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def where_in_file(file, exc) -> str:
    """``file:line`` of the deepest traceback frame in ``file`` (else just the file)."""
    import traceback

    line = None
    for fr in traceback.extract_tb(exc.__traceback__):
        if os.path.abspath(fr.filename) == os.path.abspath(file):
            line = fr.lineno
    if line is None and isinstance(exc, SyntaxError) and exc.lineno:
        line = exc.lineno
    return f"{file}:{line}" if line else file


def check_user_functions(pm) -> None:
    mod = user_module(pm)
    for k, name in (("f", pm.f), ("g", pm.g)):
        if not callable(getattr(mod, name, None)):
            raise ConfigError(f"plant.{k}", name, f"must be a function defined in {pm.file}")


def with_declared_scale(pm) -> PlantModel:
    """The plant with the ``STATE_SCALE`` its file may declare (n positive numbers; divergence bound)."""
    scale = getattr(user_module(pm), "STATE_SCALE", None)
    if scale is None:
        return pm
    try:
        values = [float(v) for v in scale]
    except (TypeError, ValueError):
        values = []
    if len(values) != pm.n or not all(math.isfinite(v) and v > 0 for v in values):
        raise ConfigError(
            f"STATE_SCALE in {pm.file}", scale, f"must be a list of {pm.n} positive numbers (one per state x1..x{pm.n})"
        )
    return dataclasses.replace(pm, scale=tuple(values))


def check_user_plant(pm: PlantModel, x0, p=None, pn=None) -> None:
    """Call the user's ``f`` and ``g`` in plain Python at ``(x0, t = 0)``, before compiling: once with
    the nominal parameters ``pn`` (the controller's model) and once with the true ones ``p``.

    Catches what numba would silently get wrong or report in a long traceback: a read
    past the state (``x[2]`` with n = 2), a NameError, a wrong signature, a result that
    is not a finite number, and ``g = 0`` (no control authority).
    """
    if pm.file is None or pm.kind != "canonical":  # a physical plant file: plants/physical/model.check_physical
        return
    mod = user_module(pm)
    sets = [("nominal", pn)] + ([("true", p)] if p is not None and pn is not None and not np.array_equal(p, pn) else [])
    for which, arr in sets:
        for k, name, own in (("f", pm.f, pm.f_params), ("g", pm.g, pm.g_params)):
            fn = getattr(mod, name)
            fn = getattr(fn, "py_func", fn)  # a function the user decorated with numba's njit: its Python code
            kw = {q: float(arr[pm.param_names.index(q)]) for q in own} if arr is not None else {}
            _call_once(pm, k, name, fn, x0, kw, which)


def _call_once(pm, k, name, fn, x0, kw, which):
    import inspect

    first = getattr(getattr(fn, "__code__", None), "co_firstlineno", None)
    try:
        inspect.signature(fn).bind(0, 0, **kw)
    except TypeError:
        raise ConfigError(
            f"plant.{k}",
            f"{pm.file}:{first}" if first else pm.file,
            f"{name}{inspect.signature(fn)} must take (x, t) and then the plant's parameters with defaults",
        ) from None
    except ValueError:
        pass
    x = np.array(x0, dtype=np.float64)  # a fresh array: a plant must not rely on writing into x
    shown = ", ".join(f"{q} = {v:g}" for q, v in kw.items())
    params = f" and the {which} parameters ({shown})" if kw else ""
    try:
        value = fn(x, 0.0, **kw)
    except Exception as exc:
        raise ConfigError(
            f"plant.{k}",
            where_in_file(pm.file, exc),
            f"{name}(x, t) raised {exception_text(exc)} when called with x = plant.x0 "
            f"({pm.n} states, x[0] .. x[{pm.n - 1}]), t = 0{params}",
        ) from None
    _check_value(pm, k, name, fn, value, params)


def _check_value(pm, k, name, fn, value, params=""):
    code = getattr(fn, "__code__", None)
    where = f"{pm.file}:{code.co_firstlineno}" if code else pm.file
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(
            f"plant.{k}",
            where,
            f"{name}(x, t) returned {type(value).__name__} {str(value)[:60]!r}; it must return one number",
        )
    if not math.isfinite(float(value)):
        raise ConfigError(f"plant.{k}", where, f"{name}(x0, 0) = {float(value)}{params}; it must be a finite number")
    if k == "g" and float(value) == 0.0:
        raise ConfigError(
            "plant.g",
            where,
            f"{name}(x0, 0) = 0{params}: the control input has no effect (x_n' = f + g u needs g != 0)",
        )


def explain_compile_error(exc: BaseException, pm: PlantModel) -> "ConfigError | None":
    """A one-line :class:`ConfigError` for numba failing to compile a user plant, else ``None``.

    Names the file, the line (and its code) and what numba could not type.
    """
    import re

    mod = type(exc).__module__ or ""
    if pm.file is None or pm.kind != "canonical" or not mod.startswith("numba"):
        return None
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))
    base = os.path.basename(pm.file)
    line = None
    for m in re.finditer(r'File "([^"]+)", line (\d+)|at (\S+) \((\d+)\)', text):
        name, num = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
        if os.path.basename(name) == base:
            line = int(num)
            break
    skip = ("Failed in", "During:", "File ", "^")
    what = next(
        (ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith(skip)), type(exc).__name__
    )
    what = re.sub(r"\s+", " ", re.sub(r" from '[^']*'", "", what))[:200]
    where = f"{pm.file}:{line}" if line else pm.file
    code = ""
    if line:
        try:
            with open(pm.file, encoding="utf-8", errors="replace") as fh:
                code = f" in `{fh.read().splitlines()[line - 1].strip()[:80]}`"
        except (OSError, IndexError):
            code = ""
    return ConfigError(
        "plant.file",
        where,
        f"numba cannot compile the plant{code}: {what}; use math functions, numbers and indexing of x only",
    )


def explain_runtime_error(exc: BaseException, pm: PlantModel, k, xp, scenario, nsub: int) -> ConfigError:
    """One line for a user plant that raised inside the compiled loop (a read past the state under
    bounds checks, a division by zero, its own ``raise``): the file, the line and ``t``.

    The compiled code does not know the line: ``f`` and ``g`` are called in plain Python at the
    failing sample's state ``xp`` and its RK4 stage times, with the true and the nominal
    parameters, to find it.
    """
    what = exception_text(exc)
    if k is None:
        return ConfigError("plant.file", pm.file, f"the plant raised {what} during the run")
    dt = scenario.dt
    h = dt / nsub
    times = [k * dt + (j + a) * h for j in range(nsub) for a in (0.0, 0.5, 1.0)]
    mod = user_module(pm)
    for t in times:
        for arr in (scenario.p, scenario.pn):
            for name, own in ((pm.f, pm.f_params), (pm.g, pm.g_params)):
                fn = getattr(mod, name)
                fn = getattr(fn, "py_func", fn)
                kw = {q: float(arr[pm.param_names.index(q)]) for q in own}
                try:
                    fn(np.array(xp, dtype=np.float64), t, **kw)
                except Exception as err:
                    return ConfigError(
                        "plant.file",
                        where_in_file(pm.file, err),
                        f"{name}(x, t) raised {exception_text(err)} at t = {t:.6g} s during the run "
                        f"(x = {[float(v) for v in xp]})",
                    )
    return ConfigError(
        "plant.file", pm.file, f"the plant raised {what} in the sample at t = {k * dt:.6g} s during the run"
    )
