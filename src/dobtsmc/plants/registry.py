"""Plant models by id, their scenario sections and parameter arrays."""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from ..errors import ConfigError
from . import eha
from .base import (
    NUMERICAL,
    VARIATION_MODES,
    Param,
    PlantModel,
    canonical_plant,
    load_user_module,
    perturb,
)

EHA = PlantModel(
    model_id="eha-v1",
    n=3,
    kind="physical",
    module="dobtsmc.plants.eha",
    state_names=("x", "xdot", "P1", "P2"),
    input_names=("delta2", "delta31", "delta32"),
    mismatched=(1,),
    labels=("d_x1", "d1", "d2"),  # eq. (46): the paper calls the channel-2 disturbance d1
    state_units=("m", "m/s", "Pa", "Pa"),
    canonical_units=("m", "m/s", "m/s^2"),  # eq. (46): x1 = x, x2 = xdot, x3 = acceleration
    input_unit="V",
    params=tuple(
        Param(name, float(eha.NOMINAL[i]), eha.PARAM_UNITS[i], float(eha.VARIANCE[i]), positive=True)
        for i, name in enumerate(eha.PARAM_NAMES)
    ),
    scale=(eha.STROKE, 1.0, eha.P_MAX, eha.P_MAX),  # the stroke, 1 m/s, the relief pressure (divergence)
)
MODELS = {"numerical-v1": NUMERICAL, "eha-v1": EHA}
USER = "user"


def base_scenario_for(model) -> str:
    """Built-in scenario whose keys a scenario for ``model`` may set."""
    if not isinstance(model, str):
        return "numerical"  # the model value itself is checked (and refused) by plant_model
    return {"numerical-v1": "numerical", "eha-v1": "eha", USER: "numerical"}.get(model, "numerical")


def adapt_defaults(data, model, user_plant) -> None:
    """Adjust the base data for the plant (a user plant's extra keys and n-dependent defaults) and
    fill its parameter tables: ``plant.nominal`` (the declared values), ``plant.variance``
    (the declared variances), ``plant.param_units``; ``plant.params`` starts empty (each
    value defaults to the nominal one)."""
    pl = data["plant"]
    if model == USER:
        _user_defaults(data, user_plant)
        params = declared_params(user_plant.get("file"), user_plant.get("f", "f"), user_plant.get("g", "g"))[0]
    else:
        params = MODELS[model].params if model in MODELS else ()
    pl["nominal"] = {q.name: pl.get("nominal", {}).get(q.name, q.value) for q in params}
    pl["params"] = {}
    pl["variance"] = {q.name: pl.get("variance", {}).get(q.name, q.variance) for q in params}
    pl["param_units"] = {q.name: q.unit for q in params}
    pl.setdefault("variation", "nominal")
    pl.setdefault("variation_signs", [])
    pl.setdefault("variation_seed", 0)
    pm = MODELS.get(model)
    n = pl["n"] if model == USER else (pm.nphys if pm else 2)
    names = pm.state_names if pm and pm.kind == "physical" else tuple(f"x{i}" for i in range(1, n + 1))
    units = pm.state_units if pm and pm.state_units else ("1",) * len(names)
    pl.setdefault("state_names", list(names))
    pl.setdefault("state_units", list(units))
    pl.setdefault("input_unit", pm.input_unit if pm else "1")


def param_tables() -> tuple:
    """The ``[plant]`` tables keyed by parameter name (their allowed keys: the plant's parameters)."""
    return ("nominal", "params", "variance", "param_units")


def _user_defaults(data, user_plant):
    n = user_plant.get("n", 2)
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise ConfigError("plant.n", n, "must be an integer >= 2")
    pl = data["plant"]
    pl.update({"model": USER, "file": "", "n": n, "f": "f", "g": "g"})
    pl["x0"] = [0.0] * n
    pl["mismatched_channels"] = list(range(1, n))
    dist = data["disturbance"]
    for i in range(1, n + 1):
        dist.setdefault(f"d{i}", "0")
        dist.setdefault(f"d{i}_on", 0.0)
    if n != 2:
        data["noise"]["level"] = [0.0] * n
        data["noise"]["quantum"] = [0.0] * n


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


def plant_model(section) -> PlantModel:
    """The :class:`PlantModel` for a resolved ``[plant]`` section."""
    model = section.get("model")
    if not isinstance(model, str):
        raise ConfigError("plant.model", model, f"must be one of {', '.join(list(MODELS) + [USER])}")
    if model in MODELS:
        return _labelled(MODELS[model], section)
    if model == USER:
        if not section.get("file"):
            raise ConfigError("plant.file", section.get("file"), "must name a Python file defining f(x, t) and g(x, t)")
        for k in ("f", "g"):
            if not isinstance(section[k], str) or not section[k].isidentifier():
                raise ConfigError(f"plant.{k}", section[k], "must be a Python function name")
        pm = canonical_plant(section["n"], section["file"], section["f"], section["g"])
        _check_user_functions(pm)
        params, fp, gp = declared_params(pm.file, pm.f, pm.g)
        pm = dataclasses.replace(pm, params=params, f_params=fp, g_params=gp)
        return _with_declared_scale(_labelled(pm, section))
    raise ConfigError("plant.model", model, f"must be one of {', '.join(list(MODELS) + [USER])}")


def _labelled(pm, section):
    """``pm`` with the scenario's names and units: ``plant.state_names``, ``.state_units``, ``.input_unit``,
    ``.param_units`` (record columns keep ``pm.state_names``)."""
    n = len(pm.state_names)
    names = section.get("state_names", list(pm.state_names))
    units = section.get("state_units", list(pm.state_units) or ["1"] * n)
    for key, v in (("plant.state_names", names), ("plant.state_units", units)):
        if not isinstance(v, list) or len(v) != n or any(not isinstance(x, str) or not x.strip() for x in v):
            raise ConfigError(
                key, v, f"must be a list of {n} non-empty strings (one per state: {', '.join(pm.state_names)})"
            )
    iu = section.get("input_unit", pm.input_unit)
    if not isinstance(iu, str) or not iu.strip():
        raise ConfigError("plant.input_unit", iu, "must be a non-empty string (CF/UDUNITS text, e.g. 'V', 'N m')")
    pu = section.get("param_units", {})
    for k, v in pu.items():
        if not isinstance(v, str) or not v.strip():
            raise ConfigError(f"plant.param_units.{k}", v, "must be a non-empty unit string")
    params = tuple(dataclasses.replace(q, unit=pu.get(q.name, q.unit)) for q in pm.params)
    if set(units) == {"1"} and iu == "1":  # a dimensionless plant: every signal "1" (no "s-1" derivatives)
        units = list(pm.state_units)
    return dataclasses.replace(pm, state_labels=tuple(names), state_units=tuple(units), input_unit=iu, params=params)


def _user_module(pm):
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
        raise ConfigError("plant.file", _where(file, exc), f"could not be imported ({_exc_text(exc)})") from None
    _USER_MODULES.clear()
    _USER_MODULES[key] = mod
    return mod


_USER_MODULES = {}


def _exc_text(exc):
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def _where(file, exc):
    """``file:line`` of the deepest traceback frame in ``file`` (else just the file)."""
    import traceback

    line = None
    for fr in traceback.extract_tb(exc.__traceback__):
        if os.path.abspath(fr.filename) == os.path.abspath(file):
            line = fr.lineno
    if line is None and isinstance(exc, SyntaxError) and exc.lineno:
        line = exc.lineno
    return f"{file}:{line}" if line else file


def _check_user_functions(pm):
    mod = _user_module(pm)
    for k, name in (("f", pm.f), ("g", pm.g)):
        if not callable(getattr(mod, name, None)):
            raise ConfigError(f"plant.{k}", name, f"must be a function defined in {pm.file}")


def _with_declared_scale(pm):
    """The plant with the ``STATE_SCALE`` its file may declare (n positive numbers; divergence bound)."""
    scale = getattr(_user_module(pm), "STATE_SCALE", None)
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
    if pm.file is None:
        return
    mod = _user_module(pm)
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
            _where(pm.file, exc),
            f"{name}(x, t) raised {_exc_text(exc)} when called with x = plant.x0 "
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
    if pm.file is None or not mod.startswith("numba"):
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
    what = _exc_text(exc)
    if k is None:
        return ConfigError("plant.file", pm.file, f"the plant raised {what} during the run")
    dt = scenario.dt
    h = dt / nsub
    times = [k * dt + (j + a) * h for j in range(nsub) for a in (0.0, 0.5, 1.0)]
    mod = _user_module(pm)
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
                        _where(pm.file, err),
                        f"{name}(x, t) raised {_exc_text(err)} at t = {t:.6g} s during the run "
                        f"(x = {[float(v) for v in xp]})",
                    )
    return ConfigError(
        "plant.file", pm.file, f"the plant raised {what} in the sample at t = {k * dt:.6g} s during the run"
    )


def plant_params(plant, section) -> tuple:
    """``(p, pn)``: the simulated plant's and the nominal model's parameter arrays (``plant.params`` order).

    ``pn``: ``plant.nominal.NAME`` (default: the declared value).  The simulated plant:
    ``plant.params.NAME`` (default: the nominal value), moved by ``plant.variation``
    (:func:`dobtsmc.plants.base.perturb`) with ``plant.variance.NAME`` (an amount in the
    parameter's unit, or ``"10%"``: a fraction of the ``plant.params`` value).  A plant
    without parameters gets one unused zero each.
    """
    names = plant.param_names
    mode = section.get("variation", "nominal")
    if not isinstance(mode, str) or mode not in VARIATION_MODES:
        raise ConfigError("plant.variation", mode, f"must be one of {', '.join(VARIATION_MODES)}")
    signs = _signs(section, names, mode)
    seed = section.get("variation_seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("plant.variation_seed", seed, "must be a non-negative integer")
    if not names:
        for t in ("nominal", "params", "variance"):
            for k, v in (section.get(t) or {}).items():
                raise ConfigError(f"plant.{t}.{k}", v, "is not a parameter: this plant declares none")
        return np.zeros(1), np.zeros(1)
    pn = _table(plant, section, "nominal", {q.name: q.value for q in plant.params})
    base = _table(plant, section, "params", dict(zip(names, pn)))
    var = np.array(
        [
            _variance(q, (section.get("variance") or {}).get(q.name, q.variance), base[i])
            for i, q in enumerate(plant.params)
        ]
    )
    rng = np.random.default_rng(seed) if mode == "random" else None
    p = perturb(mode, base, var, signs=signs, rng=rng)
    for i, q in enumerate(plant.params):
        if not math.isfinite(p[i]) or (q.positive and not p[i] > 0):
            key = f"plant.params.{q.name}" if q.name in (section.get("params") or {}) else f"plant.nominal.{q.name}"
            raise ConfigError(
                key, float(base[i]), f"with the variance {var[i]:g} gives a non-positive plant value {p[i]:g}"
            )
    return p, pn


def effective_data(data: dict, key: str) -> dict:
    """``data`` itself, or (for ``plant.params.NAME`` not set) a copy with the value it defaults to
    filled in: the nominal one.  What a study axis or a tuning variable over the key starts from."""
    parts = key.split(".")
    pl = data.get("plant") if isinstance(data, dict) else None
    if len(parts) != 3 or parts[:2] != ["plant", "params"] or not isinstance(pl, dict):
        return data
    nominal, params = pl.get("nominal") or {}, pl.get("params") or {}
    if parts[2] in params or parts[2] not in nominal:
        return data
    out = dict(data)
    out["plant"] = dict(pl, params=dict(params, **{parts[2]: nominal[parts[2]]}))
    return out


def _signs(section, names, mode):
    """``plant.variation_signs``: checked whenever given (a list that is not used is still refused if wrong)."""
    signs = section.get("variation_signs", [])
    n = len(names)
    if mode == "signs" or signs != []:
        if (
            not isinstance(signs, list)
            or len(signs) != n
            or any(isinstance(x, bool) or x not in (-1, 0, 1) for x in signs)
        ):
            raise ConfigError(
                "plant.variation_signs",
                signs,
                f"must be a list of {n} values from -1, 0, 1 (order: {', '.join(names) or 'no parameters'})",
            )
    return signs if mode == "signs" else None


def _table(plant, section, table, default):
    """The values of ``plant.<table>.NAME`` over the plant's parameters (``default`` for those not set)."""
    given = section.get(table) or {}
    if not isinstance(given, dict):
        raise ConfigError(f"plant.{table}", given, "must be a table of parameter values")
    names = plant.param_names
    for k, v in given.items():  # checked here so the message names the scenario key
        if k not in names:
            raise ConfigError(f"plant.{table}.{k}", v, f"is not a parameter of this plant; allowed: {', '.join(names)}")
    out = np.empty(len(names))
    for i, q in enumerate(plant.params):
        v = given.get(q.name, default[q.name])
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
            raise ConfigError(f"plant.{table}.{q.name}", v, "must be a finite number")
        if q.positive and not v > 0:
            raise ConfigError(f"plant.{table}.{q.name}", v, "must be a positive number (physical parameter)")
        out[i] = float(v)
    return out


def _variance(q, v, base) -> float:
    """``plant.variance.NAME``: an amount >= 0 in the parameter's unit, or ``"X%"`` with 0 <= X < 100 of ``base``."""
    key = f"plant.variance.{q.name}"
    if isinstance(v, str):
        text = v.strip()
        try:
            pct = float(text[:-1]) if text.endswith("%") else math.nan
        except ValueError:
            pct = math.nan
        if not (0.0 <= pct < 100.0):
            raise ConfigError(
                key, v, "must be an amount >= 0 in the parameter's unit or a percentage in [0%, 100%), e.g. '10%'"
            )
        return pct / 100.0 * abs(float(base))
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ConfigError(
            key, v, "must be an amount >= 0 in the parameter's unit or a percentage in [0%, 100%), e.g. '10%'"
        )
    return float(v)


def check_x0(plant, x0, p) -> None:
    """Physical admissibility of the initial state."""
    if plant.model_id != EHA.model_id:
        return
    shown = [float(v) for v in x0]  # plain floats in the message, not np.float64(...)
    if abs(x0[0]) > eha.STROKE:
        raise ConfigError("plant.x0", shown, f"position x0[0] must lie within +-{eha.STROKE} m (stroke)")
    for j, nm in ((2, "P1"), (3, "P2")):
        if not (eha.P_MIN <= x0[j] <= eha.P_MAX):
            raise ConfigError("plant.x0", shown, f"{nm} = x0[{j}] must lie within [0, {eha.P_MAX:g}] Pa (relief valve)")


# ----------------------------------------------------------------------------- names
def signal_labels(pm: PlantModel, names) -> dict:
    """Display name of every recorded signal of plant ``pm`` (as the scenario labels it,
    :func:`plant_model`): a canonical plant's ``x_i`` is its ``plant.state_names`` entry,
    ``plant_<s>`` the name of physical state ``s``; any other signal its column name."""
    out = {"t": "t"}
    for name in names:
        out[name] = name
        if name.startswith("plant_") and name[6:] in pm.state_names:
            out[name] = pm.state_label(pm.state_names.index(name[6:]))
        elif pm.kind == "canonical" and name[:1] == "x" and name[1:].isdigit() and 1 <= int(name[1:]) <= pm.n:
            out[name] = pm.state_label(int(name[1:]) - 1)
    return out
