"""Plant models by id, their scenario sections and parameter arrays."""

from __future__ import annotations

import math
import os

import numpy as np

from ..errors import ConfigError
from . import eha
from .base import NUMERICAL, PlantModel, canonical_plant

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
)
MODELS = {"numerical-v1": NUMERICAL, "eha-v1": EHA}
USER = "user"


def base_scenario_for(model) -> str:
    """Built-in scenario whose keys a scenario for ``model`` may set."""
    if not isinstance(model, str):
        return "numerical"  # the model value itself is checked (and refused) by plant_model
    return {"numerical-v1": "numerical", "eha-v1": "eha", USER: "numerical"}.get(model, "numerical")


def adapt_defaults(data, model, user_plant) -> None:
    """Adjust the base data for a user plant (extra keys, n-dependent defaults)."""
    if model != USER:
        return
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


def plant_model(section) -> PlantModel:
    """The :class:`PlantModel` for a resolved ``[plant]`` section."""
    model = section.get("model")
    if not isinstance(model, str):
        raise ConfigError("plant.model", model, f"must be one of {', '.join(list(MODELS) + [USER])}")
    if model in MODELS:
        return MODELS[model]
    if model == USER:
        if not section.get("file"):
            raise ConfigError("plant.file", section.get("file"), "must name a Python file defining f(x, t) and g(x, t)")
        for k in ("f", "g"):
            if not isinstance(section[k], str) or not section[k].isidentifier():
                raise ConfigError(f"plant.{k}", section[k], "must be a Python function name")
        pm = canonical_plant(section["n"], section["file"], section["f"], section["g"])
        _check_user_functions(pm)
        return pm
    raise ConfigError("plant.model", model, f"must be one of {', '.join(list(MODELS) + [USER])}")


def _user_module(pm):
    """The user's plant file imported in plain Python (cached per file content)."""
    import importlib.util

    key = (pm.file, pm.digest())
    if key in _USER_MODULES:
        return _USER_MODULES[key]
    spec = importlib.util.spec_from_file_location("dobtsmc_user_check", pm.file)
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
    except BaseException as exc:  # the user's own code: report, do not crash
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise ConfigError("plant.file", _where(pm.file, exc), f"could not be imported ({_exc_text(exc)})") from None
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


def check_user_plant(pm: PlantModel, x0) -> None:
    """Call the user's ``f`` and ``g`` once in plain Python at ``(x0, t = 0)``, before compiling.

    Catches what numba would silently get wrong or report in a long traceback: a read
    past the state (``x[2]`` with n = 2), a NameError, a wrong signature, a result that
    is not a finite number, and ``g = 0`` (no control authority).
    """
    import inspect

    import numpy as np

    if pm.file is None:
        return
    mod = _user_module(pm)
    for k, name in (("f", pm.f), ("g", pm.g)):
        fn = getattr(mod, name)
        fn = getattr(fn, "py_func", fn)  # a function the user decorated with numba's njit: its Python code
        first = getattr(getattr(fn, "__code__", None), "co_firstlineno", None)
        try:
            inspect.signature(fn).bind(0, 0)
        except TypeError:
            raise ConfigError(
                f"plant.{k}",
                f"{pm.file}:{first}" if first else pm.file,
                f"{name}{inspect.signature(fn)} must take exactly two arguments (x, t)",
            ) from None
        except ValueError:
            pass
        x = np.array(x0, dtype=np.float64)  # a fresh array: a plant must not rely on writing into x
        try:
            value = fn(x, 0.0)
        except Exception as exc:
            raise ConfigError(
                f"plant.{k}",
                _where(pm.file, exc),
                f"{name}(x, t) raised {_exc_text(exc)} when called with x = plant.x0 "
                f"({pm.n} states, x[0] .. x[{pm.n - 1}]), t = 0",
            ) from None
        _check_value(pm, k, name, fn, value)


def _check_value(pm, k, name, fn, value):
    import numpy as np

    code = getattr(fn, "__code__", None)
    where = f"{pm.file}:{code.co_firstlineno}" if code else pm.file
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(
            f"plant.{k}",
            where,
            f"{name}(x, t) returned {type(value).__name__} {str(value)[:60]!r}; it must return one number",
        )
    if not math.isfinite(float(value)):
        raise ConfigError(f"plant.{k}", where, f"{name}(x0, 0) = {float(value)}; it must be a finite number")
    if k == "g" and float(value) == 0.0:
        raise ConfigError(
            "plant.g", where, f"{name}(x0, 0) = 0: the control input has no effect (x_n' = f + g u needs g != 0)"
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


def plant_params(plant, section) -> tuple:
    """``(p, pn)``: true and nominal parameter arrays for the plant."""
    if plant.model_id != EHA.model_id:
        return np.zeros(1), np.zeros(1)
    nom = section.get("nominal", {})
    for k, v in nom.items():  # checked here so the message names the scenario key
        if k not in eha.PARAM_NAMES:
            raise ConfigError(
                f"plant.nominal.{k}", v, f"is not an EHA parameter; allowed: {', '.join(eha.PARAM_NAMES)}"
            )
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
            raise ConfigError(f"plant.nominal.{k}", v, "must be a positive number (physical parameter)")
    pn = eha.params_array(nom)  # the values were checked just above
    mode = section.get("variation", "listed")
    if mode not in eha.PERTURB_MODES:
        raise ConfigError("plant.variation", mode, f"must be one of {', '.join(eha.PERTURB_MODES)}")
    signs = rng = None
    if mode == "signs":
        signs = section.get("variation_signs", [])
        n = len(eha.PARAM_NAMES)
        if not isinstance(signs, list) or len(signs) != n or any(x not in (-1, 0, 1) for x in signs):
            raise ConfigError(
                "plant.variation_signs",
                signs,
                f"must be a list of {n} values from -1, 0, 1 (order: {', '.join(eha.PARAM_NAMES)})",
            )
    elif mode == "random":
        seed = section.get("variation_seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError("plant.variation_seed", seed, "must be a non-negative integer")
        rng = np.random.default_rng(seed)
    p = eha.perturbed(mode, signs=signs, rng=rng, nominal=pn)  # Table 4 variance ("listed": every "+")
    for i, name in enumerate(eha.PARAM_NAMES):
        if not p[i] > 0:
            raise ConfigError(
                f"plant.nominal.{name}", float(pn[i]), "with the variance gives a non-positive plant value"
            )
    return p, pn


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
