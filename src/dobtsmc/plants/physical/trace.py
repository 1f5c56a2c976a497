"""Run a physical plant file with SymPy in place of ``math``: its dynamics and output as expressions.

The file is imported from its text (:func:`dobtsmc.plants.base.load_user_module`), then its
globals are rebound: ``math`` (under any name) becomes :data:`MATH`, an object whose attributes
are SymPy functions, and every name imported with ``from math import ...`` becomes the SymPy
function or constant of the same name.  Functions are looked up in the module's globals when they
run, so calling ``dynamics`` and ``output`` with SymPy symbols gives their expressions, helper
functions of the file included.  Nothing of the file is evaluated as a string.

A file that cannot be traced is refused with one line naming the file and line: a branch on a
symbolic value (``if x > 0``, ``min``, ``max``) raises SymPy's "cannot determine truth value of
Relational", a non-smooth ``math`` function (``floor``, ``fmod``) has no derivative, a numpy
function does not take a symbol.
"""

from __future__ import annotations

import ast
import hashlib
import math
import os
import types
from dataclasses import dataclass, field

import sympy
from sympy.codegen.cfunctions import expm1, log1p

from ..user import exception_text, where_in_file  # one rule for where in a user's file an error is

from ...errors import ConfigError
from ..base import Param, load_user_module
from .names import bad_name, bad_param_name

__all__ = ["KEY", "SMOOTH_HINT", "NotSmooth", "MATH", "Traced", "file_digest", "trace", "load_plain"]

KEY = "plant.file"
SMOOTH_HINT = "write it in a smooth form, such as tanh(k*x) for a sign, sqrt(x*x + eps) for an abs, or a logistic 1/(1 + exp(-k*x)) for a step"


class NotSmooth(Exception):
    """A ``math`` function the derivation cannot differentiate or export (``floor``, ``fmod``, ...)."""


def _log(x, base=None):
    return sympy.log(x) if base is None else sympy.log(x) / sympy.log(base)


class _Math(types.SimpleNamespace):
    def __getattr__(self, name):
        raise NotSmooth(f"math.{name} is not differentiable or not supported in a physical plant")


MATH = _Math(
    sin=sympy.sin,
    cos=sympy.cos,
    tan=sympy.tan,
    asin=sympy.asin,
    acos=sympy.acos,
    atan=sympy.atan,
    atan2=sympy.atan2,
    sinh=sympy.sinh,
    cosh=sympy.cosh,
    tanh=sympy.tanh,
    exp=sympy.exp,
    expm1=expm1,
    log=_log,
    log1p=log1p,
    log10=lambda x: sympy.log(x) / sympy.log(10),
    log2=lambda x: sympy.log(x) / sympy.log(2),
    sqrt=sympy.sqrt,
    fabs=sympy.Abs,
    pow=lambda a, b: sympy.Pow(a, b),
    hypot=lambda *a: sympy.sqrt(sum(v * v for v in a)),
    degrees=lambda x: x * 180 / sympy.pi,
    radians=lambda x: x * sympy.pi / 180,
    pi=sympy.pi,
    e=sympy.E,
    tau=2 * sympy.pi,
)


@dataclass(frozen=True)
class Traced:
    """A physical plant file read and traced: its declarations, symbols and expressions.

    ``x``, ``u``, ``w``, ``t``, ``p`` are the SymPy symbols of the states, the input, the
    disturbance inputs, time and the parameters (named as the file names them); ``F`` is
    ``dynamics`` (one expression per state, true parameters ``p``), ``h`` the output.
    """

    file: str
    digest: str
    states: tuple
    state_units: tuple
    input: str
    input_unit: str
    disturbances: tuple
    disturbance_units: tuple
    params: tuple  # Param, in the order of p: dynamics' keyword arguments, then output's that dynamics has not
    labels: tuple  # LABELS as declared (checked against r by the derivation); () if none
    limits: tuple  # ((state index, lo or None, hi or None), ...) from LIMITS
    scale: tuple  # STATE_SCALE, () if none
    x: tuple
    u: object
    w: tuple
    t: object
    p: tuple
    F: tuple
    h: object
    lines: dict = field(default_factory=dict)  # declaration or function name -> its line in the file

    def where(self, name: str) -> str:
        """``file:line`` of a top-level name of the file (the file alone if it has none)."""
        line = self.lines.get(name)
        return f"{self.file}:{line}" if line else self.file


def file_digest(text: bytes) -> str:
    """The sha256 of a file's bytes (the derivation's cache key starts from it)."""
    return hashlib.sha256(text).hexdigest()


def trace(file: str) -> Traced:
    """Import ``file``, check its declarations and trace ``dynamics`` and ``output`` with SymPy."""
    path = os.path.abspath(os.fspath(file))
    if not os.path.isfile(path):
        raise ConfigError(
            KEY, str(file), "must be an existing Python file defining STATES, INPUT, DISTURBANCES, dynamics and output"
        )
    with open(path, "rb") as fh:
        raw = fh.read()
    digest = file_digest(raw)
    lines = _top_level_lines(path, raw)
    mod = _import(path, digest)
    decl = _declarations(mod, path, lines)
    dyn, out = (_function(mod, path, lines, name) for name in ("dynamics", "output"))
    params = _params(path, lines, [("dynamics", dyn, 4), ("output", out, 2)], decl)
    _check_unpacking(path, raw, decl)
    sym = _symbols(decl, params)
    _symbolic_namespace(mod)
    kw = {q.name: s for q, s in zip(params, sym["p"])}
    F = _call(dyn, (list(sym["x"]), sym["u"], list(sym["w"]), sym["t"]), kw, path, "dynamics")
    h = _call(out, (list(sym["x"]), sym["t"]), {k: kw[k] for k in _own(out, 2)}, path, "output")
    F = _expressions(F, len(decl["states"]), path, lines, "dynamics", sym)
    (h,) = _expressions([h], 1, path, lines, "output", sym)
    return Traced(
        file=path,
        digest=digest,
        params=params,
        lines=lines,
        F=tuple(F),
        h=h,
        **decl,
        **sym,
    )


def _top_level_lines(path, raw) -> dict:
    try:
        tree = ast.parse(raw, filename=path)
    except SyntaxError as exc:
        raise ConfigError(KEY, f"{path}:{exc.lineno}", f"is not valid Python ({exc.msg})") from None
    except (RecursionError, MemoryError, ValueError) as exc:  # a sum of 20000 terms is too deep for Python's parser
        raise ConfigError(KEY, path, f"could not be parsed ({exception_text(exc)}): split a huge expression") from None
    lines = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            lines[node.name] = node.lineno
        elif isinstance(node, ast.Assign):
            for tgt in node.targets:
                if isinstance(tgt, ast.Name):
                    lines[tgt.id] = node.lineno
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            lines[node.target.id] = node.lineno
    return lines


def _import(path, digest):
    try:
        return load_user_module(f"dobtsmc_physical_{digest[:16]}", path, register=False)
    except BaseException as exc:  # the user's own code: report, do not crash
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise ConfigError(KEY, where_in_file(path, exc), f"could not be imported ({exception_text(exc)})") from None


def load_plain(file: str) -> types.ModuleType:
    """The file imported as it is (real ``math``): for evaluating it numerically beside the trace."""
    path = os.path.abspath(os.fspath(file))
    with open(path, "rb") as fh:
        digest = file_digest(fh.read())
    mod = _import(path, digest)
    for name, value in list(mod.__dict__.items()):
        if isinstance(getattr(value, "py_func", None), types.FunctionType):
            mod.__dict__[name] = value.py_func  # plain Python: no numba compile for a check
    return mod


def _names(mod, path, lines, name, single=False) -> tuple:
    """``(names, units)`` of the dict ``name`` (STATES, INPUT, DISTURBANCES)."""
    value = getattr(mod, name, None)
    where = f"{path}:{lines[name]}" if name in lines else path
    what = {"STATES": "the states, in the order of dynamics' x", "INPUT": "the one control input",
            "DISTURBANCES": "the physical disturbance inputs, in the order of dynamics' w ({} for none)"}[name]  # fmt: skip
    if not isinstance(value, dict):
        raise ConfigError(KEY, where, f"must define {name} = {{name: unit, ...}} ({what})")
    for k, unit in value.items():
        why = bad_name(k) if not (single and k == "u") else ""  # the input may be called u: it is the record's u
        if why:
            raise ConfigError(f"{name} in {where}", k, why)
        if not isinstance(unit, str):
            raise ConfigError(f"{name}[{k!r}] in {where}", unit, "must be a unit text such as 'm/s' ('1' for none)")
    if single and len(value) != 1:
        raise ConfigError(f"{name} in {where}", list(value), "must name exactly one input, e.g. {'V': 'V'}")
    if name == "STATES" and not value:
        raise ConfigError(f"{name} in {where}", value, "must name at least two states")
    return tuple(value), tuple(value.values())


def _declarations(mod, path, lines) -> dict:
    states, state_units = _names(mod, path, lines, "STATES")
    (inp,), (inp_unit,) = _names(mod, path, lines, "INPUT", single=True)
    dist, dist_units = _names(mod, path, lines, "DISTURBANCES")
    everything = list(states) + [inp] + list(dist)
    for n in everything:
        if everything.count(n) > 1:
            raise ConfigError(KEY, path, f"the name {n!r} is used twice among STATES, INPUT and DISTURBANCES")
    decl = dict(states=states, state_units=state_units, input=inp, input_unit=inp_unit)
    decl.update(disturbances=dist, disturbance_units=dist_units)
    decl["labels"] = _labels(mod, path, lines, everything)
    decl["limits"] = _limits(mod, path, lines, states)
    decl["scale"] = _scale(mod, path, lines, len(states))
    return decl


def _labels(mod, path, lines, taken) -> tuple:
    value = getattr(mod, "LABELS", None)
    if value is None:
        return ()
    where = f"LABELS in {path}:{lines.get('LABELS', 0)}"
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(where, value, "must be a list of names, one per chain channel (e.g. ('d_x1', 'd1', 'd2'))")
    for lab in value:
        if not isinstance(lab, str) or not lab.isidentifier() or lab in taken or list(value).count(lab) > 1:
            raise ConfigError(where, lab, "must be distinct identifiers that name no state, input or disturbance")
    return tuple(value)


def _limits(mod, path, lines, states) -> tuple:
    value = getattr(mod, "LIMITS", None)
    if value is None:
        return ()
    where = f"LIMITS in {path}:{lines.get('LIMITS', 0)}"
    if not isinstance(value, dict):
        raise ConfigError(where, value, "must be a dict state name -> (lo, hi) (None for no bound on a side)")
    out = []
    for name, bounds in value.items():
        if name not in states:
            raise ConfigError(where, name, f"is not a state; the states: {', '.join(states)}")
        ok = isinstance(bounds, (list, tuple)) and len(bounds) == 2
        vals = [None if b is None else _finite(b) for b in bounds] if ok else []
        if not ok or any(v is False for v in vals) or (None not in vals and not vals[0] < vals[1]):
            raise ConfigError(
                f"{where}: {name}", bounds, "must be (lo, hi) with finite numbers lo < hi (None: no bound)"
            )
        out.append((states.index(name), vals[0], vals[1]))
    return tuple(sorted(out))


def _finite(v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return False
    return float(v)


def _scale(mod, path, lines, n) -> tuple:
    value = getattr(mod, "STATE_SCALE", None)
    if value is None:
        return ()
    vals = [_finite(v) for v in value] if isinstance(value, (list, tuple)) else []
    if len(vals) != n or not all(v is not False and v > 0 for v in vals):
        where = f"STATE_SCALE in {path}:{lines.get('STATE_SCALE', 0)}"
        raise ConfigError(where, value, f"must be a list of {n} positive numbers (one per state)")
    return tuple(vals)


def _function(mod, path, lines, name):
    fn = getattr(mod, name, None)
    fn = getattr(fn, "py_func", fn)  # a numba-decorated function: its Python source
    if not isinstance(fn, types.FunctionType):
        shape = "dynamics(x, u, w, t, **params)" if name == "dynamics" else "output(x, t)"
        raise ConfigError(KEY, path, f"must define a function {shape}")
    return fn


def _own(fn, lead) -> tuple:
    return fn.__code__.co_varnames[lead : fn.__code__.co_argcount]


def _params(path, lines, fns, decl) -> tuple:
    """The declared parameters: keyword arguments with finite numeric defaults, one default per name."""
    import inspect

    values = {}
    for name, fn, lead in fns:
        where = f"{path}:{fn.__code__.co_firstlineno}"
        sig = inspect.signature(fn)
        args = list(sig.parameters.values())
        shape = f"{name}{sig}"
        lead_names = "(x, u, w, t)" if lead == 4 else "(x, t)"
        if len(args) < lead or any(a.kind != a.POSITIONAL_OR_KEYWORD or a.default is not a.empty for a in args[:lead]):
            raise ConfigError(
                KEY, where, f"{shape} must take {lead_names} (no defaults) and then the plant's parameters"
            )
        for a in args[lead:]:
            d = a.default
            if a.kind != a.POSITIONAL_OR_KEYWORD or d is a.empty:
                raise ConfigError(
                    KEY,
                    where,
                    f"{shape}: parameter '{a.name}' must be a keyword argument with its nominal value as default",
                )
            if _finite(d) is False:
                raise ConfigError(KEY, where, f"{shape}: the default of '{a.name}' must be a finite number")
            why = bad_param_name(a.name)
            if not why and a.name in decl["states"] + decl["disturbances"] + (decl["input"],):
                why = "is also a state, input or disturbance name"
            if why:
                raise ConfigError(f"{KEY} parameter in {where}", a.name, why)
            if a.name in values and values[a.name] != float(d):
                raise ConfigError(
                    KEY,
                    where,
                    f"{shape}: '{a.name}' = {d!r} conflicts with its default {values[a.name]!r} in dynamics (a parameter has one nominal value)",
                )
            values[a.name] = float(d)
    return tuple(Param(q, v) for q, v in values.items())


def _check_unpacking(path, raw, decl) -> None:
    """``a, b, c = x`` (and ``= w``) in dynamics or output must list the declared names in order (``_`` skips one)."""
    tree = ast.parse(raw, filename=path)
    for node in tree.body:
        if not isinstance(node, ast.FunctionDef) or node.name not in ("dynamics", "output"):
            continue
        args = [a.arg for a in node.args.args]
        targets = {args[0]: ("STATES", decl["states"])}
        if node.name == "dynamics" and len(args) > 2:
            targets[args[2]] = ("DISTURBANCES", decl["disturbances"])
        for sub in ast.walk(node):
            if not (isinstance(sub, ast.Assign) and isinstance(sub.value, ast.Name) and sub.value.id in targets):
                continue
            tgt = sub.targets[0]
            if len(sub.targets) != 1 or not isinstance(tgt, (ast.Tuple, ast.List)):
                continue
            got = [e.id if isinstance(e, ast.Name) else None for e in tgt.elts]
            what, want = targets[sub.value.id]
            if len(got) != len(want) or any(g not in (n, "_") for g, n in zip(got, want)):
                shown = ", ".join(g or "?" for g in got)
                raise ConfigError(
                    KEY,
                    f"{path}:{sub.lineno}",
                    f"{node.name} unpacks {sub.value.id} as ({shown}) but {what} declares ({', '.join(want)}) in this order",
                )


def _symbols(decl, params) -> dict:
    real = {"real": True}
    return dict(
        x=tuple(sympy.Symbol(n, **real) for n in decl["states"]),
        u=sympy.Symbol(decl["input"], **real),
        w=tuple(sympy.Symbol(n, **real) for n in decl["disturbances"]),
        t=sympy.Symbol("t", **real),
        p=tuple(sympy.Symbol(q.name, **real) for q in params),
    )


def _symbolic_namespace(mod) -> None:
    """Rebind ``math`` and the names imported from it to SymPy; numba-compiled helpers to their Python."""
    ns = mod.__dict__
    from_math = {id(getattr(math, a)): a for a in dir(math) if not a.startswith("_")}
    for name, value in list(ns.items()):
        if name.startswith("__"):
            continue
        if value is math:
            ns[name] = MATH
        elif isinstance(value, (types.BuiltinFunctionType, float)) and id(value) in from_math:
            attr = from_math[id(value)]
            ns[name] = getattr(MATH, attr) if attr in vars(MATH) else _unsupported(attr)
        elif isinstance(getattr(value, "py_func", None), types.FunctionType):
            ns[name] = value.py_func


def _unsupported(attr):
    def fail(*_a, **_k):
        raise NotSmooth(f"math.{attr} is not differentiable or not supported in a physical plant")

    return fail


def _call(fn, args, kwargs, path, what):
    try:
        return fn(*args, **kwargs)
    except Exception as exc:  # the user's own code: one line naming its line
        raise _trace_error(exc, path, what) from None


def _trace_error(exc, path, what) -> ConfigError:
    where = where_in_file(path, exc)
    line = _source_line(path, where)
    text = str(exc)
    if isinstance(exc, TypeError) and "truth value" in text:
        why = f"{what} branches on a symbolic value ({line}): the chain form cannot be derived through a branch; {SMOOTH_HINT}"
    elif isinstance(exc, NotSmooth):
        why = f"{what}: {text} ({line}); {SMOOTH_HINT}"
    elif isinstance(exc, ValueError) and "unpack" in text:
        why = f"{what} unpacks a different number of values than declared ({line}: {text})"
    elif isinstance(exc, IndexError):
        why = f"{what} reads an entry beyond the declared states or disturbances ({line})"
    elif isinstance(exc, TypeError) and ("float" in text or "ufunc" in text):
        why = f"{what} turns a symbolic value into a number ({line}: {text}): use math functions and plain arithmetic"
    else:
        why = f"{what} could not be traced symbolically ({line}: {exception_text(exc)})"
    return ConfigError(KEY, where, why)


def _expressions(values, n, path, lines, what, sym) -> list:
    where = f"{path}:{lines.get(what, 0)}"
    if what == "dynamics" and type(values).__name__ == "ndarray":
        values = list(values)
    if what == "dynamics" and (not isinstance(values, (list, tuple)) or len(values) != n):
        got = len(values) if isinstance(values, (list, tuple)) else type(values).__name__
        raise ConfigError(
            KEY, where, f"dynamics must return a list of {n} derivatives (one per STATES entry), got {got}"
        )
    allowed = set(sym["x"]) | {sym["u"], sym["t"]} | set(sym["w"]) | set(sym["p"])
    if what == "output":
        allowed -= {sym["u"], *sym["w"]}
    out = []
    for k, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float, sympy.Basic)):
            raise ConfigError(
                KEY, where, f"{what} returned {type(v).__name__} (entry {k}): must be a number or an expression"
            )
        e = v if isinstance(v, sympy.Basic) else sympy.Float(v) if isinstance(v, float) else sympy.Integer(v)
        e = _integral_exponents(e)
        if not isinstance(e, sympy.Expr) or e.has(sympy.Piecewise, sympy.zoo, sympy.nan, sympy.oo, -sympy.oo, sympy.I):
            raise ConfigError(KEY, where, f"{what} entry {k} is not a smooth real expression ({str(e)[:80]})")
        extra = e.free_symbols - allowed
        if extra:
            names = ", ".join(sorted(map(str, extra)))
            raise ConfigError(
                KEY, where, f"{what} depends on {names}, which it may not (output: states, t, parameters)"
            )
        out.append(e)
    return out


def _integral_exponents(e):
    """``x**2.0`` as ``x**2``, ``x**0.5`` as ``sqrt(x)`` (a float exponent that is a whole or half number), and
    a float that is a whole number as an integer (``1.0 / (1.0 + e)`` as ``1 / (1 + e)``: the same values)."""

    def fix(p):
        v = float(p.exp)
        return sympy.Pow(p.base, sympy.Rational(round(2 * v), 2))

    e = e.replace(lambda s: s.is_Pow and s.exp.is_Float and float(s.exp) * 2 == round(float(s.exp) * 2), fix)
    whole = {f: sympy.Integer(int(f)) for f in e.atoms(sympy.Float) if float(f) == int(f) and abs(f) < 2**53}
    return e.xreplace(whole) if whole else e  # 1.0 * a is a: the same number, one multiplication less


def _source_line(path, where) -> str:
    try:
        line = int(where.rsplit(":", 1)[1])
        with open(path, encoding="utf-8") as fh:
            return "`" + fh.read().splitlines()[line - 1].strip() + "`"
    except (ValueError, IndexError, OSError):
        return "its code"
