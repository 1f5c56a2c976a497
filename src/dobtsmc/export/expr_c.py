"""An expression reference ``r(t)`` and its derivatives, translated to C99 (no eval, ``<math.h>`` only).

Tracking (issue 18; not in the paper) needs ``r, r', ..., r^(n)`` at every sample
(``w[W_REF:]`` of the kernel, :mod:`dobtsmc.controllers.core`).  With ``reference.r`` the
package forms the derivatives itself (:func:`dobtsmc.expr_diff.derivatives`): ``n + 1``
texts of the expression language of :mod:`dobtsmc.expr`.  :func:`reference_function`
writes one C function that computes them all at ``t``, node by node from the checked
syntax tree (never from the text): the same operations in the same order as the step
API's interpreter (:func:`dobtsmc.expr.value_at`) and the simulator's compiled
expressions, so with the same libm the bits are the same.

* ``+ - * /`` and unary ``-``/``+`` are written fully parenthesised (C99, no FMA contraction:
  each operation rounds once, as in Python); ``a ** b`` is ``pow(a, b)``; the functions
  are ``<math.h>``'s of the same name (``sinf`` etc. for a single-precision export).
* Every number (and ``pi``, ``e``) is read from a ``static const volatile`` table, as the
  simulator reads its expressions' numbers from a runtime array (``dc``): a C compiler
  may not fold a call whose arguments it knows.  Without it GCC writes ``pow(x, 2.0)``
  as ``x*x`` (which differs from glibc's ``pow`` in about 0.09 % of ``x``) and computes
  constant calls such as ``sin(1.0)`` with its own correctly rounded arithmetic (glibc's
  is not always correctly rounded).
* Anything else (``%``, the non-smooth functions, a name other than ``t``, ``pi``,
  ``e``) is refused: a :class:`~dobtsmc.errors.ConfigError` naming ``reference.r``.

Where C and Python differ outside the expression's domain (``log(-1)``, ``1/0``, a
fractional power of a negative number: NaN or an infinity in C, an error in Python) the
scenario is already refused when it is loaded: the reference must be finite at ``t = 0``
and is sampled over the run.

Examples
--------
>>> print(reference_function(["0.5*sin(t)", "0.5*cos(t)"], "P_reference", "P").splitlines()[-2])
    w[P_W_REF + 1] = (P_refc[1] * cos(t));
"""

from __future__ import annotations

import ast

from ..errors import ConfigError
from ..expr import CONSTANTS, MAX_DEPTH, MAX_LENGTH

# the smooth functions of the expression language and their <math.h> names (double; "f" appended for float)
FUNCTIONS = {
    name: name for name in ("sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "sinh", "cosh", "atan", "asin", "acos")
}
FUNCTIONS["atan2"] = "atan2"
ARITY = {name: 2 if name == "atan2" else 1 for name in FUNCTIONS}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
ALLOWED = "arithmetic (+ - * / **) on numbers, t, pi, e and " + ", ".join(sorted(FUNCTIONS))


class _ToC:
    """C text of one checked tree; the numbers go to :attr:`numbers` (their C names ``TABLE[i]``)."""

    def __init__(self, key: str, text: str, table: str, single: bool, numbers: list):
        self.key, self.text, self.table, self.single, self.numbers = key, text, table, single, numbers

    def refuse(self, what: str) -> ConfigError:
        return ConfigError(self.key, self.text, f"{what} cannot be exported to C; allowed: {ALLOWED}")

    def number(self, value: float) -> str:
        self.numbers.append(float(value))
        return f"{self.table}[{len(self.numbers) - 1}]"

    def math(self, name: str) -> str:
        return f"{name}f" if self.single else name

    def c(self, node: ast.AST) -> str:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise self.refuse(f"the constant {node.value!r}")
            if isinstance(node.value, int) and abs(node.value) > 10**300:
                raise self.refuse("an integer too large for a float")
            return self.number(float(node.value))
        if isinstance(node, ast.Name):
            if node.id == "t":
                return "t"
            if node.id in CONSTANTS:
                return self.number(float(CONSTANTS[node.id]))
            raise self.refuse(f"the name '{node.id}' (a reference is a function of t alone)")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            return f"({'-' if isinstance(node.op, ast.USub) else '+'}{self.c(node.operand)})"
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                return f"{self.math('pow')}({self.c(node.left)}, {self.c(node.right)})"
            op = _BINOPS.get(type(node.op))
            if op is None:
                raise self.refuse(f"the operator '{type(node.op).__name__}'")
            return f"({self.c(node.left)} {op} {self.c(node.right)})"
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            name = node.func.id
            if name not in FUNCTIONS:
                raise self.refuse(f"{name}()")
            if len(node.args) != ARITY[name]:
                raise self.refuse(f"{name}() with {len(node.args)} arguments")
            return f"{self.math(FUNCTIONS[name])}({', '.join(self.c(a) for a in node.args)})"
        raise self.refuse(f"'{type(node).__name__}'")


def _tree(key: str, text: str) -> ast.AST:
    src = str(text).strip()
    if len(src) > MAX_LENGTH:
        raise ConfigError(key, text, f"is longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(src, mode="eval").body
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise ConfigError(key, text, f"is not an expression ({ALLOWED})") from None
    stack = [(tree, 0)]
    while stack:  # the C compiler's nesting, like the expression compiler's, is bounded
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ConfigError(key, text, f"is nested more than {MAX_DEPTH} deep")
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))
    return tree


def translate_texts(texts, table: str, *, single: bool = False, key: str = "reference.r") -> tuple:
    """``(C expressions, numbers)``: each text of ``texts`` as a C expression of ``t`` whose numbers are
    ``table[i]``, and the numbers of the table in order.  Raises :class:`ConfigError` naming ``key``."""
    numbers: list = []
    exprs = [_ToC(key, str(text), table, single, numbers).c(_tree(key, text)) for text in texts]
    return exprs, numbers


def _literal(v: float, single: bool) -> str:
    text = repr(float(v))
    if "e" not in text and "." not in text:
        text += ".0"
    return text + ("f" if single else "")


def reference_function(texts, cname: str, prefix: str, *, real: str = "double", key: str = "reference.r") -> str:
    """C99 text: the number table ``PREFIX_refc`` and ``static void CNAME(PREFIX_real_t t, PREFIX_real_t *w)``
    writing ``texts[k]`` at ``t`` into ``w[PREFIX_W_REF + k]`` (``r, r', ..., r^(n)``)."""
    single = real == "float"
    table = f"{prefix}_refc"
    exprs, numbers = translate_texts(texts, table, single=single, key=key)
    values = ", ".join(_literal(v, single) for v in numbers) or _literal(0.0, single)
    lines = [
        "/* the reference's numbers, read at run time (volatile) as the simulator reads its expressions' (dc):",
        " * a compiler may not fold pow(x, 2.0) into x*x or a constant call with its own arithmetic */",
        f"static const volatile {prefix}_real_t {table}[{max(len(numbers), 1)}] = {{{values}}};",
        "",
        f"static void {cname}(const {prefix}_real_t t, {prefix}_real_t *w)",
        "{",
        "    (void)t;",
    ]
    for k, (text, expr) in enumerate(zip(texts, exprs)):
        lines.append(f"    /* r^({k}) = {_comment(text)} */")
        lines.append(f"    w[{prefix}_W_REF + {k}] = {expr};")
    return "\n".join(lines + ["}", ""])


def _comment(text: str) -> str:
    """``text`` safe inside a C comment (no ``*/``), shortened if long."""
    s = str(text).replace("*/", "* /")
    return s if len(s) <= 160 else s[:157] + "..."
