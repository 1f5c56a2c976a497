"""Translate the kernel's restricted Python into C99 (one definition of the math, two languages).

The subset: functions of scalars and 1-D float arrays; locals; ``=``, ``+=`` and friends
on names and ``a[i]``; ``if``/``elif``/``else``; ``for i in range(...)``; ``return``;
arithmetic, comparisons, ``and``/``or``/``not``, ``x if c else y``; calls of ``math``
functions (those of the expression language's table, :mod:`dobtsmc.expr.table`, by their
``math`` name, and ``math.pow``), ``abs``/``min``/``max``/``int``/``float`` and of other
translated functions; module-level numeric constants.  A power is computed as numba computes
it (:func:`dobtsmc.expr.power.plant_form`): an integer exponent is numba's product (a static
helper), ``** 2.0``, ``** -1.0`` and ``** 0.5`` are LLVM's rewrites, any other is ``pow``.  ``//`` and ``%`` are refused (C truncates toward zero
where Python floors); ``min``/``max`` keep Python's rule (the first argument unless the
second is strictly smaller/larger, so NaN as Python) and are refused on an argument that
calls a translated function (C would evaluate it twice).  Anything else is an error naming the file, the line
and the construct (:class:`TranslationError`).

Types are inferred, not declared: a parameter that is subscripted is an array (``const``
unless the function, or a function it passes it to, writes it); a scalar parameter or
local used as an index or a ``range`` bound, a loop variable, or one assigned only
integer expressions is an ``int``; everything else is the real type.  Python's ``/``
is true division, so ``int / int`` is written with a cast.  Expressions keep their
evaluation order (fully parenthesised), so with the same libm calls C computes the
same bits as the numba-compiled Python (ISO C, no FMA contraction).

Structural flags (the layout's ``OUTPUT_FB``, ``PREFILTER``) are decided when the module is built:
:func:`fold_flags` keeps only the branch they take, as numba's dead-branch pruning does,
so an exported state-feedback controller carries no output-observer code.
"""

from __future__ import annotations

import ast
import copy
from dataclasses import dataclass, field

from ..expr.power import C_IPOW, C_SQRT, MAX_INT_POWER, plant_form
from ..expr.table import CONSTANTS as MATH_CONSTANTS
from ..expr.table import by_math_name

__all__ = ["TranslationError", "Function", "fold_flags", "fold_reference", "Translator"]


class TranslationError(ValueError):
    """A construct outside the translatable subset; names the file, the line and the construct."""

    def __init__(self, file: str, line: int, what: str):
        self.file, self.line, self.what = file, line, what
        super().__init__(f"{file}:{line}: {what} cannot be exported to C (outside the supported subset)")


@dataclass
class Function:
    """One function to translate: where it is, its C name and the names its calls resolve to."""

    file: str
    node: ast.FunctionDef
    cname: str
    calls: dict = field(default_factory=dict)  # Python name -> Function
    consts: dict = field(default_factory=dict)  # Python name -> C expression of a constant
    params: list = field(default_factory=list)  # [(name, kind)] kind in real, int, arr, carr
    returns: bool = False
    forced: dict = field(default_factory=dict)  # parameter name -> kind, for a fixed protocol
    source: ast.FunctionDef | None = None  # before fold_flags: its parameters' kinds are the signature's


def fold_flags(node: ast.FunctionDef, flags: dict) -> ast.FunctionDef:
    """A copy of ``node`` with every ``if`` (and ``x if c else y``) the build-time ``flags`` decide resolved.

    ``flags`` maps names to ``True``/``False``.  A test built of them with ``not``, ``and``,
    ``or`` keeps only the branch it takes; in a test they do not decide, the operands they
    do decide are dropped (``a and not False`` is ``a``).  An operand is dropped only if it
    calls nothing, so no side effect is lost.
    """
    return _Fold(flags).visit(copy.deepcopy(node))


def fold_reference(node: ast.FunctionDef, index: str = "W_REF") -> ast.FunctionDef:
    """A copy of ``node`` for a controller without a reference (regulation): every read of an array
    element whose index names ``index`` (the kernel's ``w[W_REF + k]``, ``r^(k)``) is ``0.0``, and
    ``a - 0.0``, ``a + 0.0``, ``0.0 + a`` are ``a``.

    So the exported regulation C is the kernel's C of a kernel without tracking, as
    :func:`fold_flags` leaves out the output observer.  ``a - 0.0`` is ``a`` exactly in IEEE
    arithmetic; ``a + 0.0`` is ``a`` except that ``-0.0 + 0.0`` is ``+0.0`` (a zero's sign, which
    compares equal).  Writes (``w[W_REF + j] = ...``) are left as they are.
    """
    return _FoldReference(index).visit(copy.deepcopy(node))


class _FoldReference(ast.NodeTransformer):
    def __init__(self, index: str):
        self.index = index

    def visit_Subscript(self, node):
        self.generic_visit(node)
        names = {n.id for n in ast.walk(node.slice) if isinstance(n, ast.Name)}
        if isinstance(node.ctx, ast.Load) and self.index in names:
            return ast.copy_location(ast.Constant(0.0), node)
        return node

    def visit_BinOp(self, node):
        self.generic_visit(node)
        zero = lambda x: isinstance(x, ast.Constant) and x.value == 0.0 and not isinstance(x.value, bool)  # noqa: E731
        if isinstance(node.op, (ast.Add, ast.Sub)) and zero(node.right):
            return node.left
        if isinstance(node.op, ast.Add) and zero(node.left):
            return node.right
        return node


class _Fold(ast.NodeTransformer):
    def __init__(self, flags: dict):
        self.flags = flags

    def test(self, node) -> tuple:
        """``(True/False if the flags decide node else None, node with the decided operands dropped)``."""
        if isinstance(node, ast.Name) and node.id in self.flags:
            return bool(self.flags[node.id]), node
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            v, x = self.test(node.operand)
            return (None if v is None else not v), ast.copy_location(ast.UnaryOp(ast.Not(), x), node)
        if isinstance(node, ast.BoolOp):
            wins = isinstance(node.op, ast.Or)  # the operand value that decides the whole
            parts = [self.test(x) for x in node.values]
            pure = all(v is not None or not any(isinstance(c, ast.Call) for c in ast.walk(x)) for v, x in parts)
            if any(v is wins for v, _ in parts):
                return (wins, node) if pure else (None, node)
            rest = [x for v, x in parts if v is None]
            if not rest:
                return not wins, node
            return None, rest[0] if len(rest) == 1 else ast.copy_location(ast.BoolOp(node.op, rest), node)
        return None, node

    def visit_If(self, node):
        self.generic_visit(node)
        v, node.test = self.test(node.test)
        return node if v is None else node.body if v else node.orelse

    def visit_IfExp(self, node):
        self.generic_visit(node)
        v, node.test = self.test(node.test)
        return node if v is None else node.body if v else node.orelse


class _Types(ast.NodeVisitor):
    """Infers the kinds of a function's parameters and locals (of ``node``, default ``fn.node``)."""

    def __init__(self, fn: Function, node: ast.FunctionDef | None = None):
        self.fn = fn
        self.args = [a.arg for a in (node or fn.node).args.args]
        self.arrays, self.written, self.ints = set(), set(), set()
        self.assigned: dict = {}

    def visit_Subscript(self, node):
        if isinstance(node.value, ast.Name):
            self.arrays.add(node.value.id)
            if isinstance(node.ctx, ast.Store):
                self.written.add(node.value.id)
        self._mark_int(node.slice)
        self.generic_visit(node)

    def _mark_int(self, node):
        """Names whose value is used as an integer (an index or a range bound)."""
        skip = set()
        for sub in ast.walk(node):
            if isinstance(sub, ast.Call):
                skip.add(id(sub.func))
                if not (isinstance(sub.func, ast.Name) and sub.func.id == "int"):
                    skip.update(id(a) for a in ast.walk(sub) if a is not sub)  # a call's arguments: its own types
            elif isinstance(sub, ast.Subscript):
                skip.add(id(sub.value))
                skip.update(id(a) for a in ast.walk(sub.slice))  # the inner index: marked by its own visit
        for sub in ast.walk(node):
            if isinstance(sub, ast.Name) and id(sub) not in skip:
                self.ints.add(sub.id)

    def visit_For(self, node):
        if isinstance(node.target, ast.Name):
            self.ints.add(node.target.id)
        if isinstance(node.iter, ast.Call):
            for a in node.iter.args:
                self._mark_int(a)
        self.generic_visit(node)

    def visit_Assign(self, node):
        for t in node.targets:
            if isinstance(t, ast.Name):
                self.assigned.setdefault(t.id, []).append(node.value)
        self.generic_visit(node)

    def visit_AugAssign(self, node):
        if isinstance(node.target, ast.Name):
            self.assigned.setdefault(node.target.id, []).append(node.value)
        self.generic_visit(node)

    def visit_Call(self, node):
        if isinstance(node.func, ast.Name) and node.func.id in self.fn.calls:
            callee = self.fn.calls[node.func.id]
            for a, (_, kind) in zip(node.args, callee.params):
                if isinstance(a, ast.Name):
                    if kind in ("arr", "carr"):
                        self.arrays.add(a.id)
                    if kind == "arr":
                        self.written.add(a.id)
                    if kind == "int":
                        self.ints.add(a.id)
        self.generic_visit(node)

    def visit_Return(self, node):
        if node.value is not None:
            self.fn.returns = True
        self.generic_visit(node)


class Translator:
    """Writes C for :class:`Function` objects, callees first."""

    def __init__(self, prefix: str, real: str = "double"):
        self.prefix, self.real = prefix, real
        self.single = real == "float"
        self.helpers: dict = {}  # C name -> definition of the static helpers the translated code calls

    def helper_functions(self) -> list:
        """The C text of the helpers the functions translated so far call (to be written before them)."""
        return list(self.helpers.values())

    def _helper(self, name: str, template: str) -> str:
        cname = f"{self.prefix}_k_{name}"
        if cname not in self.helpers:
            self.helpers[cname] = template.format(name=cname, real=self.real, f="f" if self.single else "")
        return cname

    # ---------------------------------------------------------------- typing
    def infer(self, fn: Function) -> dict:
        """Kinds of the parameters (stored on ``fn``; from :attr:`Function.source`, so a branch
        :func:`fold_flags` dropped still types the signature) and of the locals (returned)."""
        tv = _Types(fn)
        for stmt in fn.node.body:
            tv.visit(stmt)
        sv = tv
        if fn.source is not None:
            sv = _Types(fn, fn.source)
            for stmt in fn.source.body:
                sv.visit(stmt)
        local_ints = {n for n in tv.ints if n not in tv.args}
        kinds = {}
        for a in sv.args:
            if a in fn.forced:
                kinds[a] = fn.forced[a]
            elif a in sv.arrays:
                kinds[a] = "arr" if a in sv.written else "carr"
            else:
                kinds[a] = "int" if a in sv.ints else "real"
        fn.params = [(a, kinds[a]) for a in tv.args]
        locals_ = {}
        for name, values in tv.assigned.items():
            if name in kinds:
                continue
            locals_[name] = (
                "int" if (name in local_ints or all(self._is_int(v, kinds, locals_, fn) for v in values)) else "real"
            )
        for name in tv.ints:  # loop variables not otherwise assigned
            if name not in kinds and name not in locals_ and name not in fn.consts:
                locals_[name] = "int"
        return locals_

    def _is_int(self, node, kinds, locals_, fn) -> bool:
        if isinstance(node, ast.Constant):
            return isinstance(node.value, int) and not isinstance(node.value, bool)
        if isinstance(node, ast.Name):
            if node.id in fn.consts:
                return fn.consts[node.id][1] == "int"
            return kinds.get(node.id) == "int" or locals_.get(node.id) == "int"
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub, ast.Mult, ast.FloorDiv, ast.Mod)):
            return self._is_int(node.left, kinds, locals_, fn) and self._is_int(node.right, kinds, locals_, fn)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return self._is_int(node.operand, kinds, locals_, fn)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "int":
            return True
        return False

    # ---------------------------------------------------------------- functions
    def function(self, fn: Function) -> str:
        """C text of one function (``static``; the callees must be translated before it)."""
        self.fn = fn
        self.locals = self.infer(fn)
        self.kinds = dict(fn.params) | self.locals
        ret = self.real if fn.returns else "void"
        ctype = {"real": self.real, "int": "int", "arr": f"{self.real} *", "carr": f"const {self.real} *"}
        args = ", ".join(f"{ctype[k]}{'' if k in ('arr', 'carr') else ' '}{self._id(a)}" for a, k in fn.params)
        lines = [f"static {ret} {fn.cname}({args or 'void'})", "{"]
        for name, kind in sorted(self.locals.items()):
            lines.append(f"    {ctype[kind]} {self._id(name)};")
        used = {n.id for n in ast.walk(fn.node) if isinstance(n, ast.Name)}
        for a, _ in fn.params:
            if a not in used:
                lines.append(f"    (void){self._id(a)};")
        body = fn.node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]  # docstring
        for stmt in body:
            lines += self.stmt(stmt, 1)
        lines.append("}")
        return "\n".join(lines) + "\n"

    def _id(self, name: str) -> str:
        return "it_" if name == "_" else f"{name}_" if name in _C_RESERVED else name

    def _err(self, node, what: str):
        raise TranslationError(self.fn.file, getattr(node, "lineno", self.fn.node.lineno), what)

    # ---------------------------------------------------------------- statements
    def stmt(self, node, depth: int) -> list:
        pad = "    " * depth
        if isinstance(node, ast.Assign):
            if len(node.targets) != 1 or isinstance(node.targets[0], (ast.Tuple, ast.List)):
                self._err(node, "an assignment to several targets")
            return [f"{pad}{self.target(node.targets[0])} = {self.expr(node.value)};"]
        if isinstance(node, ast.AugAssign):
            op = _BINOPS.get(type(node.op))
            if op is None or isinstance(node.op, ast.Pow):  # //= and %= too (C truncates, Python floors)
                self._err(node, f"the operator {type(node.op).__name__}=")
            return [f"{pad}{self.target(node.target)} {op}= {self.expr(node.value)};"]
        if isinstance(node, ast.If):
            out = [f"{pad}if ({self.expr(node.test)}) {{"]
            for s in node.body:
                out += self.stmt(s, depth + 1)
            if node.orelse:
                out.append(f"{pad}}} else {{")
                for s in node.orelse:
                    out += self.stmt(s, depth + 1)
            return out + [f"{pad}}}"]
        if isinstance(node, ast.For):
            return self._for(node, depth)
        if isinstance(node, ast.Return):
            return [f"{pad}return{'' if node.value is None else ' ' + self.expr(node.value)};"]
        if isinstance(node, ast.Expr):
            if isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
                return []
            if not isinstance(node.value, ast.Call):
                self._err(node, "an expression statement that is not a call")
            return [f"{pad}{self.expr(node.value)};"]
        if isinstance(node, ast.Pass):
            return []
        if isinstance(node, (ast.Break, ast.Continue)):
            return [f"{pad}{'break' if isinstance(node, ast.Break) else 'continue'};"]
        self._err(node, f"the statement '{type(node).__name__}'")

    def _for(self, node, depth: int) -> list:
        pad = "    " * depth
        it = node.iter
        if (
            node.orelse
            or not isinstance(node.target, ast.Name)
            or not isinstance(it, ast.Call)
            or not isinstance(it.func, ast.Name)
            or it.func.id != "range"
            or not 1 <= len(it.args) <= 2
            or it.keywords
        ):
            self._err(node, "a loop other than 'for NAME in range(stop)' or 'range(start, stop)'")
        v = self._id(node.target.id)
        lo, hi = ("0", self.expr(it.args[0])) if len(it.args) == 1 else (self.expr(it.args[0]), self.expr(it.args[1]))
        out = [f"{pad}for ({v} = {lo}; {v} < {hi}; ++{v}) {{"]
        for s in node.body:
            out += self.stmt(s, depth + 1)
        return out + [f"{pad}}}"]

    def target(self, node) -> str:
        if isinstance(node, ast.Name):
            if node.id in self.fn.consts:
                self._err(node, f"an assignment to the constant '{node.id}'")
            return self._id(node.id)
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
            return f"{self._id(node.value.id)}[{self.expr(node.slice)}]"
        self._err(node, f"an assignment to '{ast.unparse(node)}'")

    # ---------------------------------------------------------------- expressions
    def expr(self, node) -> str:
        if isinstance(node, ast.Constant):
            return self._const(node)
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.BinOp):
            return self._binop(node)
        if isinstance(node, ast.UnaryOp):
            op = {ast.USub: "-", ast.UAdd: "+", ast.Not: "!"}.get(type(node.op))
            if op is None:
                self._err(node, f"the operator {type(node.op).__name__}")
            return f"({op}{self.expr(node.operand)})"
        if isinstance(node, ast.Compare):
            parts = []
            left = node.left
            for op, right in zip(node.ops, node.comparators):
                cop = _CMPOPS.get(type(op))
                if cop is None:
                    self._err(node, f"the comparison {type(op).__name__}")
                parts.append(f"({self.expr(left)} {cop} {self.expr(right)})")
                left = right
            return parts[0] if len(parts) == 1 else "(" + " && ".join(parts) + ")"
        if isinstance(node, ast.BoolOp):
            op = " && " if isinstance(node.op, ast.And) else " || "
            return "(" + op.join(self.expr(v) for v in node.values) + ")"
        if isinstance(node, ast.IfExp):
            return f"({self.expr(node.test)} ? {self.expr(node.body)} : {self.expr(node.orelse)})"
        if isinstance(node, ast.Call):
            return self._call(node)
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
            if isinstance(node.slice, ast.Slice):
                self._err(node, "a slice")
            return f"{self._name(node.value)}[{self.expr(node.slice)}]"
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "math"
            and node.attr in MATH_CONSTANTS
        ):
            return self.float_literal(MATH_CONSTANTS[node.attr])
        self._err(node, f"the expression '{ast.unparse(node)[:60]}'")

    def float_literal(self, v: float) -> str:
        text = repr(float(v))
        if "e" not in text and "." not in text and "inf" not in text and "nan" not in text:
            text += ".0"
        return f"{text}f" if self.single else text

    def _const(self, node) -> str:
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self._err(node, f"the constant {v!r}")
        return str(v) if isinstance(v, int) else self.float_literal(v)

    def _name(self, node) -> str:
        if node.id in self.kinds:
            return self._id(node.id)
        if node.id in self.fn.consts:
            return self.fn.consts[node.id][0]
        self._err(node, f"the name '{node.id}' (not a parameter, local or numeric constant)")

    def _is_int_expr(self, node) -> bool:
        return self._is_int(node, dict(self.fn.params), self.locals, self.fn)

    def _binop(self, node) -> str:
        if type(node.op) in _FLOOR_OPS:
            self._err(
                node,
                f"the operator '{_FLOOR_OPS[type(node.op)]}' (C truncates toward zero where Python floors: "
                "write it with math.floor)",
            )
        if isinstance(node.op, ast.Pow):
            return self._power(node.left, node.right, fold=True)
        a, b = self.expr(node.left), self.expr(node.right)
        if isinstance(node.op, ast.Div) and self._is_int_expr(node.left) and self._is_int_expr(node.right):
            return f"(({self.real})({a}) / ({self.real})({b}))"  # Python's / is true division
        op = _BINOPS.get(type(node.op))
        if op is None:
            self._err(node, f"the operator {type(node.op).__name__}")
        return f"({a} {op} {b})"

    def _power(self, base, exponent, fold: bool) -> str:
        """``base ** exponent`` (or ``math.pow``) as numba computes it (:func:`~dobtsmc.expr.power.plant_form`)."""
        b, e = _number(base), _number(exponent)
        if fold and b is not None and e is not None:  # CPython folds a power of constants before numba sees it
            v = b**e
            if isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) < 2**31:
                return str(v) if isinstance(v, int) else self.float_literal(v)
        a = self.expr(base)
        form = plant_form(e, self._is_int_expr(exponent))
        if form[0] == "ipow" and (form[1] is None or abs(form[1]) <= MAX_INT_POWER):
            n = self.expr(exponent) if form[1] is None else str(form[1])
            return f"{self._helper('ipow', C_IPOW)}({a}, {n})"
        if form[0] == "sqrt":
            return f"{self._helper('sqrtpow', C_SQRT)}({a})"
        return f"{self._math('pow')}({a}, {self.float_literal(e) if e is not None else self.expr(exponent)})"

    def _has_effects(self, node) -> bool:
        """Whether an expression calls a translated function (which may write its arrays)."""
        return any(
            isinstance(c, ast.Call) and isinstance(c.func, ast.Name) and c.func.id in self.fn.calls
            for c in ast.walk(node)
        )

    def _math(self, name: str) -> str:
        return f"{name}f" if self.single else name

    def _call(self, node) -> str:
        if node.keywords:
            self._err(node, "a call with keyword arguments")
        f = node.func
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "math":
            if f.attr == "pow" and len(node.args) == 2:
                return self._power(node.args[0], node.args[1], fold=False)
            row = by_math_name().get(f.attr)
            if row is not None and len(node.args) == row.arity[0] == row.arity[1]:
                name = self._helper(row.c, row.c_helper) if row.c_helper else row.c.format(f="f" if self.single else "")
                return f"{name}({', '.join(self.expr(a) for a in node.args)})"
        if not isinstance(f, ast.Name):
            self._err(node, f"the call of '{ast.unparse(f)[:60]}'")
        builtin = {"abs": 1, "min": 2, "max": 2, "int": 1, "float": 1}
        callee = self.fn.calls.get(f.id)
        if callee is None and builtin.get(f.id) != len(node.args):
            self._err(node, f"the call of '{f.id}' (not a math function or a translated function)")
        args = [self.expr(a) for a in node.args]
        if callee is not None:
            if len(args) != len(callee.params):
                self._err(node, f"the call of '{f.id}' with {len(args)} arguments ({len(callee.params)} expected)")
            return f"{callee.cname}({', '.join(args)})"
        if f.id == "abs":
            return f"{self._math('fabs')}({args[0]})"
        if f.id in ("min", "max"):  # Python semantics: the first unless the second wins (NaN as Python)
            if any(self._has_effects(a) for a in node.args):  # C evaluates each argument twice
                self._err(node, f"'{f.id}' of a call of a translated function (assign the call to a local first)")
            op = "<" if f.id == "min" else ">"
            return f"(({args[1]}) {op} ({args[0]}) ? ({args[1]}) : ({args[0]}))"
        if f.id == "int":
            return f"((int)({args[0]}))"
        return f"(({self.real})({args[0]}))"


# no FloorDiv, Mod: C's / and % truncate toward zero where Python's // and % floor (-7 // 2 is -4 in
# Python, -3 in C), so they are refused (the message says how to write them) rather than mistranslated
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_FLOOR_OPS = {ast.FloorDiv: "//", ast.Mod: "%"}


def _number(node) -> "int | float | None":
    """The value of a numeric literal, maybe signed (as CPython folds ``-3`` into a constant), else ``None``."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _number(node.operand)
        return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
    return None


_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
_C_RESERVED = {
    "switch",
    "case",
    "default",
    "int",
    "float",
    "double",
    "char",
    "long",
    "short",
    "unsigned",
    "signed",
    "static",
    "const",
    "struct",
    "union",
    "enum",
    "void",
    "goto",
    "do",
    "while",
    "register",
    "auto",
    "extern",
    "volatile",
    "sizeof",
    "typedef",
    "inline",
    "restrict",
    "main",
    "pow",
} | {row.c.format(f="") for row in by_math_name().values() if not row.c_helper}  # <math.h>'s names of the table
