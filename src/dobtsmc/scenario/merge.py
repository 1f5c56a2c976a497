"""Merging: a user's data into its built-in base, then ``--set KEY=VALUE`` and ``--unset KEY``.

Every key must be a row of :mod:`dobtsmc.scenario.rows` for the scenario's plant (an unknown key is
refused with the allowed ones and the closest); the values are checked later, by
:func:`dobtsmc.scenario.load_scenario`.  ``--set`` reads VALUE as TOML, else as a plain string.
``--unset KEY`` removes a key: it takes its row's default (``noise.level``: zeros), an optional key
with none (``reference.r``, ``controller.<kind>.<key>``, ``plant.params.<param>``) is left out, and
a required key (``sim.dt``) is refused; a table is unset key by key.
"""

from __future__ import annotations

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
    """What the keys depend on for plant ``model`` (a user plant: its ``n`` and the parameters its file declares)."""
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
    if ctx.user:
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
    pl["nominal"] = {q.name: pl.get("nominal", {}).get(q.name, q.value) for q in ctx.params}
    pl["params"] = {}
    pl["variance"] = {q.name: pl.get("variance", {}).get(q.name, q.variance) for q in ctx.params}
    pl["param_units"] = {q.name: q.unit for q in ctx.params}
    for key in (
        "variation",
        "variation_signs",
        "variation_seed",
        "state_names",
        "state_units",
        "input_unit",
        "input_name",
    ):
        pl.setdefault(key, rows.default_of(f"plant.{key}", ctx))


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
    model = user.get("plant", {}).get("model", data["plant"]["model"])
    ctx = context(model, user.get("plant", {}))
    adapt_defaults(data, ctx)
    fill_defaults(data, ctx)
    schema = rows.key_tree(ctx)
    merge(data, user, schema)
    for item in sets:
        key, value = parse_set(item) if isinstance(item, str) else item
        if key == "base" and value not in (base_name, UNSET):  # the base was merged in already: it cannot change
            raise ConfigError(
                key, value, f"is the scenario's base ({base_name!r}); choose another in the file, not with --set"
            )
        set_dotted(data, key, value, schema, ctx)
    if where != "scenario" and "name" not in user:
        data["name"] = os.path.splitext(os.path.basename(where))[0] if os.path.isfile(where) else where
    return data
