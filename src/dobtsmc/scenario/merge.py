"""Merging: a user's data into its built-in base, then ``--set KEY=VALUE`` and ``--unset KEY``.

Every key must be a row of :mod:`dobtsmc.scenario.rows` for the scenario's plant (an unknown key is
refused with the allowed ones and the closest); the values are checked later, by
:func:`dobtsmc.scenario.load_scenario`.  ``--set`` reads VALUE as TOML, else as a plain string.
``--unset KEY`` removes a key: it takes its row's default (``noise.level``: zeros), an optional key
with none (``reference.r``, ``controller.<kind>.<key>``, ``plant.params.<param>``) is left out, and
a required key (``sim.dt``) is refused; a table is unset key by key.
"""

from __future__ import annotations

import copy
import os
import sys
import tomllib

from ..errors import ConfigError
from ..plants import registry
from . import rows
from .load import builtin_file, builtin_names, read_builtin, suggest, user_data

__all__ = [
    "UNSET",
    "parse_value",
    "parse_set",
    "context",
    "adapt_defaults",
    "fill_defaults",
    "merge",
    "set_dotted",
    "unset",
    "base_scenario_for",
    "override",
    "resolve",
]


class _Unset:
    """The value of a ``(key, UNSET)`` item of ``sets``: remove ``key`` (``--unset KEY``)."""

    def __repr__(self) -> str:
        return "--unset"


UNSET = _Unset()


def parse_value(text, key: str = "--set") -> object:
    """A ``--set`` value: TOML if it parses as one, else the raw string (``key`` names it in an error)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):  # not TOML (or nested thousands deep): the raw string
        return text
    except ValueError:  # an integer of more digits than Python converts (4300 by default)
        raise ConfigError(
            key,
            f"{text[:40]}..." if len(text) > 40 else text,
            f"holds a number of {len(text)} characters; at most {sys.get_int_max_str_digits() or 'any'} digits are read",
        ) from None


def parse_set(item) -> tuple:
    """Split ``KEY=VALUE`` into ``(key, value)``."""
    if "=" not in item:
        raise ConfigError("--set", item, "must be KEY=VALUE with a dotted KEY, e.g. sim.dt=1e-4")
    key, _, val = item.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError("--set", item, "must be KEY=VALUE with a dotted KEY, e.g. sim.dt=1e-4")
    return key, parse_value(val.strip(), key)


# ----------------------------------------------------------------------------- the plant's keys
def context(model, user_plant: dict) -> rows.Context:
    """What the keys depend on for plant ``model`` (a user plant: its ``n`` and the parameters its file declares; a
    physical plant file: what its file declares and its derived relative degree; a ``model`` that is not a string:
    the numerical example's keys, and the plant's own check names the bad value)."""
    if not isinstance(model, str):
        model = None
    if model == registry.PHYSICAL:
        from ..plants.physical.model import context as physical_context  # SymPy: a physical plant only

        info = physical_context(user_plant.get("file"))
        return rows.Context(
            params=info.get("params", ()),
            input_names=info.get("input_names", ()),
            state_names=info.get("state_names", ()),
            state_units=info.get("state_units", ()),
            input_unit=info.get("input_unit", "1"),
            mismatched=info.get("mismatched", ()),
            user=True,
            physical=True,
            n=info.get("n", 0),
        )
    if model == registry.USER:
        n = user_plant.get("n", 2)
        if not isinstance(n, int) or isinstance(n, bool) or n < 2:
            raise ConfigError("plant.n", n, "must be an integer >= 2")
        f, g = user_plant.get("f", "f"), user_plant.get("g", "g")
        names = tuple(f"x{i}" for i in range(1, n + 1))
        return rows.Context(
            params=registry.declared_params(user_plant.get("file"), f, g)[0],
            input_names=tuple(f"d{i}" for i in range(1, n + 1)),
            state_names=names,
            state_units=("1",) * n,
            input_unit="1",
            mismatched=tuple(range(n - 1)),
            user=True,
        )
    pm = registry.MODELS.get(model, registry.NUMERICAL)
    return rows.Context(
        params=pm.params if model in registry.MODELS else (),
        input_names=pm.input_names,
        state_names=pm.state_names,
        state_units=pm.state_units or ("1",) * pm.nphys,
        input_unit=pm.input_unit,
        mismatched=pm.mismatched,
        input_name=pm.input_name,
    )


def adapt_defaults(data: dict, ctx: rows.Context) -> None:
    """The base data made a scenario of the plant ``ctx``: a user plant's own keys and n-dependent defaults,
    the parameter tables (``plant.nominal``, ``plant.variance``: the declared values; ``plant.params`` empty,
    each value defaulting to the nominal one; ``plant.param_units``), the names and units of the states."""
    pl = data["plant"]
    base = {q.name: q for q in getattr(registry.MODELS.get(pl.get("model")), "params", ())}  # the base model's
    if ctx.physical:
        _adapt_physical(data, ctx)
    elif ctx.user:
        n = len(ctx.state_names)
        pl.update({"model": registry.USER, "file": "", "n": n, "f": "f", "g": "g"})
        pl["x0"] = [0.0] * n
        pl["mismatched_channels"] = list(range(1, n))
        for name in ctx.input_names:
            data["disturbance"].setdefault(name, "0")
            data["disturbance"].setdefault(f"{name}_on", 0.0)
        if n != 2:
            data["noise"]["level"] = [0.0] * n
            data["noise"]["quantum"] = [0.0] * n
        sized_defaults(data, n)
    pl["nominal"] = {q.name: pl.get("nominal", {}).get(q.name, q.value) for q in ctx.params}
    pl["params"] = {}
    # a parameter the base's model declares too (a physical EHA on the built-in eha): its variance and unit
    own = {q.name: base.get(q.name, q) for q in ctx.params}
    pl["variance"] = {k: pl.get("variance", {}).get(k, q.variance) for k, q in own.items()}
    pl["param_units"] = {k: pl.get("param_units", {}).get(k, q.unit) for k, q in own.items()}
    keys = ("variation", "variation_signs", "variation_seed", "state_names", "state_units", "input_unit", "input_name")
    for key in keys:
        if not (ctx.physical and f"plant.{key}" in rows.PHYSICAL_REFUSED):
            pl.setdefault(key, rows.default_of(f"plant.{key}", ctx))


def _adapt_physical(data: dict, ctx: rows.Context) -> None:
    """The base data made a scenario of a physical plant file: its keys (no ``plant.n``, ``f``, ``g``,
    ``state_names``, ``state_units``), its disturbance inputs (the base's others dropped), and the base's values
    that fit it kept (``plant.x0``, ``noise.level``, ``noise.quantum`` of one entry per state; the gains of ``r``
    entries), the rest sized for it."""
    pl, N = data["plant"], ctx.nphys
    for key in rows.PHYSICAL_REFUSED:
        pl.pop(key.split(".", 1)[1], None)
    pl.update({"model": registry.PHYSICAL, "file": ""})
    if not (isinstance(pl.get("x0"), list) and len(pl["x0"]) == N):
        pl["x0"] = [0.0] * N
    pl["mismatched_channels"] = [i + 1 for i in ctx.mismatched]
    dist = data["disturbance"]
    for key in list(dist):
        if key.removesuffix("_on") not in ctx.input_names:
            del dist[key]
    for name in ctx.input_names:
        dist.setdefault(name, "0")
        dist.setdefault(f"{name}_on", 0.0)
    for key in ("level", "quantum"):
        if not (isinstance(data["noise"].get(key), list) and len(data["noise"][key]) == N):
            data["noise"][key] = [0.0] * N
    sized_defaults(data, ctx.order)


def sized_defaults(data: dict, n: int) -> None:
    """The base's ``controller.c``, ``controller.alpha`` and ``observer.dob.lambda``/``mu`` (shared and per controller)
    sized for a plant of order ``n`` where their length does not fit it: ``c`` of ``(p + 1)(p + 2)..(p + n)``,
    eq. (37)'s alphas from ``alpha_n = 3/5`` (eq. 8's for ``n = 2``), the DOB's ``N = n + 1`` gains
    ``lambda = 6, 11, 6, 3, 3, ..``, ``mu = 18, 6, 2, 1, 1, ..`` (choice: the numerical example's for ``n = 2``,
    then the pattern of the third-order examples)."""
    if not isinstance(n, int) or n < 2:
        return
    import numpy as np

    from ..controllers.spec import alpha_eq37

    c = [float(v) for v in reversed(np.poly(-np.arange(1.0, n + 1.0))[1:])]
    sized = {
        "c": (n, c),
        "alpha": (n, [float(a) for a in alpha_eq37(0.6, n)]),
        "lambda": (n + 1, [6.0, 11.0, 6.0] + [3.0] * (n - 2)),
        "mu": (n + 1, [18.0, 6.0, 2.0] + [1.0] * (n - 2)),
    }
    ctl, dob = data.get("controller", {}), data.get("observer", {}).get("dob", {})
    for table, keys in ((ctl, ("c", "alpha")), (dob, ("lambda", "mu"))):
        for key in keys:
            length, value = sized[key]
            if key in table and not (isinstance(table[key], list) and len(table[key]) == length):
                table[key] = value
    for own in (v for v in ctl.values() if isinstance(v, dict)):  # a controller's own value that does not fit: dropped
        for key in ("c", "alpha"):
            if key in own and not (isinstance(own[key], list) and len(own[key]) == n):
                del own[key]


def fill_defaults(data: dict, ctx) -> None:
    """Every key of the plant's rows that ``data`` (the base) leaves out, at its row's default (a key with
    none stays out): a key added as a row is in every resolved scenario without a line in the built-ins."""
    for name in rows.expand(ctx):
        default = rows.default_of(name, ctx) if not name.startswith("plant.x0.") else rows.ABSENT
        if default is rows.ABSENT or default is rows.REQUIRED:
            continue
        *head, last = name.split(".")
        node = data
        for part in head:
            node = node.setdefault(part, {})
        node.setdefault(last, default)


# ----------------------------------------------------------------------------- merging
def _not_a_parameter(names) -> str:
    """The rule for an unknown parameter name: the plant's parameters, in their order."""
    return f"is not a parameter of this plant; its parameters: {', '.join(names) or 'none'}"


def _param_table(prefix: str) -> bool:
    return prefix in tuple(f"plant.{t}." for t in rows.PARAM_TABLES)


def merge(base: dict, over: dict, schema: dict, prefix: str = "") -> None:
    """Recursively override ``base`` with ``over``; a key that is not in ``schema`` is refused."""
    for k, v in over.items():
        key = f"{prefix}{k}"
        if k not in schema and _param_table(prefix):
            raise ConfigError(key, v, _not_a_parameter(schema))
        if k not in schema:
            allowed = ", ".join(sorted(schema)) or "none"
            raise ConfigError(key, v, f"is not a known key here{suggest(k, schema)} (allowed keys: {allowed})")
        if isinstance(schema[k], dict):
            if not isinstance(v, dict):
                raise ConfigError(key, v, "must be a table")
            base.setdefault(k, {})
            merge(base[k], v, schema[k], key + ".")
        else:
            base[k] = v


def _walk(tree: dict, key: str, value, schema: dict) -> tuple:
    """``(node, sch, last)``: the table holding ``key``'s last part in ``tree`` (made if missing) and in ``schema``."""
    parts = key.split(".")
    node, sch = tree, schema
    for i, part in enumerate(parts[:-1]):
        if not isinstance(sch, dict) or part not in sch or not isinstance(sch[part], dict):
            hint = suggest(part, [k for k, v in sch.items() if isinstance(v, dict)]) if isinstance(sch, dict) else ""
            raise ConfigError(
                key,
                value,
                f"is not a known key ('{'.'.join(parts[: i + 1])}' is not a table){hint}; "
                "see `dobtsmc show` for the keys",
            )
        node = node.setdefault(part, {}) if value is not UNSET else node.get(part, {})
        sch = sch[part]
    last = parts[-1]
    if isinstance(sch, dict) and last not in sch and _param_table(".".join(parts[:-1]) + "."):
        raise ConfigError(key, value, _not_a_parameter(sch))
    if not isinstance(sch, dict) or last not in sch:
        hint = suggest(last, sch) if isinstance(sch, dict) else ""
        if hint:
            hint = hint.replace("'", f"'{'.'.join(parts[:-1])}.", 1) if len(parts) > 1 else hint
        raise ConfigError(key, value, f"is not a known key{hint}; see `dobtsmc show` for the keys")
    return node, sch, last


def set_dotted(tree: dict, key: str, value, schema: dict, ctx=None) -> None:
    """Set (or, with :data:`UNSET`, remove) the dotted ``key`` of ``tree``, a key of ``schema``."""
    node, sch, last = _walk(tree, key, value, schema)
    if value is UNSET:
        unset(tree, key, sch[last], ctx)
        return
    if isinstance(sch[last], dict):
        raise ConfigError(key, value, "is a table, not a value")
    node[last] = value


def unset(tree: dict, key: str, sch, ctx) -> None:
    """Remove ``key`` (a value or a table of ``tree``): each key takes its row's default, an optional key with
    none is left out, a required key is refused (before anything is removed)."""
    names = [key] if not isinstance(sch, dict) else [f"{key}.{k}" for k in _leaves(sch)]
    values = {}
    for name in names:
        default = rows.default_of(name, ctx)
        if name == "base" or default is rows.REQUIRED:
            why = "the scenario's base" if name == "base" else "required: no value fits every scenario"
            raise ConfigError(name, UNSET, f"cannot be unset: it is {why}; set another value with --set {name}=...")
        values[name] = default
    for name, default in values.items():
        parent, last = _table_of(tree, name)
        if parent is None:
            continue
        if default is rows.ABSENT:
            parent.pop(last, None)
        else:
            parent[last] = default
    _prune(tree, key)


def _leaves(sch: dict, prefix: str = "") -> list:
    out = []
    for k, v in sch.items():
        out += _leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else [f"{prefix}{k}"]
    return out


def _table_of(tree: dict, name: str) -> tuple:
    """``(table, last part)`` of ``name`` in ``tree`` (``(None, _)`` if a table on the way is missing)."""
    *head, last = name.split(".")
    node = tree
    for part in head:
        node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            return None, last
    return node, last


def _prune(tree: dict, key: str) -> None:
    """Drop the ``[reference]`` table once every key of it is unset (no reference: regulation)."""
    if key.split(".")[0] == "reference" and tree.get("reference") == {}:
        del tree["reference"]


# ----------------------------------------------------------------------------- resolving
def base_scenario_for(model) -> str:
    """The built-in scenario whose keys a scenario of plant ``model`` may set: the built-in of that model that
    builds on no other (``numerical`` for a user plant, and for a value :func:`plant_model` refuses)."""
    for name in builtin_names():
        data = builtin_file(name)
        if "base" not in data and data.get("plant", {}).get("model") == model:
            return name
    return "numerical"


def override(data: dict, sets, ctx) -> dict:
    """Resolved ``data`` with the ``(key, value)`` items of ``sets`` set, each key checked against the rows of the
    plant ``ctx`` (:func:`context`): what :func:`resolve` gives for resolved data and these items, without
    resolving again (resolving resolved data gives the same data; ``base`` and :data:`UNSET` are
    :func:`resolve`'s alone)."""
    out = copy.deepcopy(data)
    schema = rows.key_tree(ctx)
    for key, value in sets:
        if key == "base" or value is UNSET:
            raise ValueError(f"override() sets values; {key!r} needs resolve()")
        set_dotted(out, key, value, schema, ctx)
    return out


def resolve(source, sets=()) -> dict:
    """Resolved scenario data (nested dict) from a built-in name or a TOML file.

    Parameters
    ----------
    source : str, path or dict
        Built-in name (:func:`~dobtsmc.scenario.builtin_names`), path to a TOML file, or a dict with
        the same content.
    sets : iterable of (key, value) or "KEY=VALUE"
        Dotted-key overrides applied last, in order; ``(key, UNSET)`` removes a key (``--unset``).
    """
    user, where = user_data(source)
    base_name = user.pop("base", None)
    if base_name is None:
        model = user.get("plant", {}).get("model", "numerical-v1")
        base_name = base_scenario_for(model)
    if not isinstance(base_name, str) or base_name not in builtin_names():
        raise ConfigError(
            "base", base_name, f"must be a built-in scenario ({', '.join(builtin_names())}) or a TOML file"
        )
    data = read_builtin(base_name)
    data["base"] = base_name
    sets = [_absolute_file(*(parse_set(item) if isinstance(item, str) else item)) for item in sets]
    plant = _plant_of(user, sets)  # a --set plant.model (and plant.file) decides the keys the scenario has
    model = plant.get("model", data["plant"]["model"])
    ctx = context(model, plant)
    if ctx.physical:
        _refuse_physical(user.get("plant", {}).items(), "plant.")
    adapt_defaults(data, ctx)
    fill_defaults(data, ctx)
    schema = rows.key_tree(ctx)
    merge(data, user, schema)
    for key, value in sets:
        if ctx.physical:
            _refuse_physical([(key, value)], "")
        if key == "base" and value not in (base_name, UNSET):  # the base was merged in already: it cannot change
            raise ConfigError(
                key, value, f"is the scenario's base ({base_name!r}); choose another in the file, not with --set"
            )
        set_dotted(data, key, value, schema, ctx)
    if where != "scenario" and "name" not in user:
        data["name"] = os.path.splitext(os.path.basename(where))[0] if os.path.isfile(where) else where
    return data


def _absolute_file(key: str, value) -> tuple:
    """A ``--set plant.file=PATH`` relative to the current folder, made absolute (as a file's is made relative to it)."""
    if key == "plant.file" and isinstance(value, str) and value and not os.path.isabs(value):
        return key, os.path.abspath(value)
    return key, value


def _plant_of(user: dict, sets: list) -> dict:
    """The user's ``[plant]`` with the ``--set plant.model`` and ``plant.file`` values applied."""
    plant = dict(user.get("plant", {})) if isinstance(user.get("plant"), dict) else {}
    for key, value in sets:
        if key in ("plant.model", "plant.file") and value is not UNSET:
            plant[key.split(".", 1)[1]] = value
    return plant


def _refuse_physical(items, prefix: str) -> None:
    """``plant.n``, ``plant.f``, ``plant.g``, ``plant.state_names``, ``plant.state_units`` refused for a physical plant file."""
    for key, value in items:
        if f"{prefix}{key}" in rows.PHYSICAL_REFUSED:
            raise ConfigError(
                f"{prefix}{key}",
                value,
                "is not a key of a physical plant (plant.model = 'physical'): STATES in plant.file names the states "
                "and their units, and the order is the chain form's derived relative degree",
            )
