"""Expressions as C99 (``<math.h>`` only), written from the checked tree, never from the text.

The export computes a reference ``r(t)`` and its derivatives ``r, r', ..., r^(n)`` inside the
controller (``w[W_REF:]`` of the kernel, :mod:`dobtsmc.controllers.core`; tracking is not in
the paper): :func:`reference_function` writes one C function that computes them all at ``t``,
node by node: the same operations in the same order as the step API's Python values
(:func:`dobtsmc.expr.value_at`) and the simulator's compiled expressions, so with the same libm
the bits are the same.

* ``+ - * /`` and unary ``-`` are written fully parenthesised (C99, no FMA contraction: each
  operation rounds once, as in Python); a function is its table row's C form (``sinf`` etc.
  for a single-precision export), or a small static helper the row defines (``sign``,
  ``min``, ``max``: Python's rules); ``%`` is Python's floored remainder (a helper).
* A power whose exponent is written as an integer is numba's product (the helper of
  :data:`dobtsmc.expr.power.C_IPOW`); any other power is ``pow(a, b)``.
* Every number (and ``pi``, ``e``) is read from a ``static const volatile`` table, as the
  simulator reads its expressions' numbers from a runtime array (``dc``): a C compiler
  may not fold a call whose arguments it knows (GCC computes constant calls such as
  ``sin(1.0)`` with its own correctly rounded arithmetic; glibc's is not always correctly
  rounded).
* A name is the C variable of its argument (``t``; a reference names nothing else).  A
  :class:`~dobtsmc.errors.ConfigError` naming the key refuses what cannot be written.

Where C and Python differ outside the expression's domain (``log(-1)``, ``1/0``, a fractional
power of a negative number: NaN or an infinity in C, an error in Python) the scenario is already
refused when it is loaded: the reference must be finite at ``t = 0`` and is sampled over the run.

Examples
--------
>>> print(reference_function(["0.5*sin(t)", "0.5*cos(t)"], "P_reference", "P").splitlines()[-2])
    w[P_W_REF + 1] = (P_refc[1] * cos(t));
"""

from __future__ import annotations

from . import table
from .names import Names, time_names
from .parse import parse
from .power import C_IPOW
from .tree import Bin, Call, Const, Neg, Num, Sym, int_exponent

__all__ = ["translate_texts", "reference_function"]


class _ToC:
    """C text of checked trees; numbers go to :attr:`numbers` (C names ``TABLE[i]``), helpers to :attr:`helpers`."""

    def __init__(self, table_name: str, single: bool, ctype: str):
        self.table, self.single, self.ctype = table_name, single, ctype
        self.numbers: list = []
        self.helpers: dict = {}  # C name -> definition

    def number(self, value: float) -> str:
        self.numbers.append(float(value))
        return f"{self.table}[{len(self.numbers) - 1}]"

    def helper(self, name: str, template: str) -> str:
        cname = f"{self.table}_{name}"
        if cname not in self.helpers:
            self.helpers[cname] = template.format(name=cname, real=self.ctype, f="f" if self.single else "")
        return cname

    def c(self, node) -> str:
        if isinstance(node, (Num, Const)):
            return self.number(node.value)
        if isinstance(node, Sym):
            sym = node.symbol
            return sym.source if sym.index is None else f"{sym.source}[{sym.index}]"
        if isinstance(node, Neg):
            return f"(-{self.c(node.arg)})"
        if isinstance(node, Bin):
            return self._binop(node)
        if isinstance(node, Call):
            return self._call(node)
        raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover

    def _binop(self, node: Bin) -> str:
        a = self.c(node.left)
        if node.op == "**":
            n = int_exponent(node.right)
            if n is not None:
                return f"{self.helper('ipow', C_IPOW)}({a}, {n})"
            return f"pow{'f' if self.single else ''}({a}, {self.c(node.right)})"
        b = self.c(node.right)
        if node.op == "%":
            return f"{self.helper('mod', table.C_MOD)}({a}, {b})"
        return f"({a} {table.OPERATORS[node.op].c} {b})"

    def _call(self, node: Call) -> str:
        fn = table.FUNCTIONS[node.name]
        name = self.helper(fn.c, fn.c_helper) if fn.c_helper else fn.c.format(f="f" if self.single else "")
        args = [self.c(a) for a in node.args]
        if fn.arity[1] is None:  # min/max of several: pairwise, as Python's
            out = args[0]
            for a in args[1:]:
                out = f"{name}({out}, {a})"
            return out
        return f"{name}({', '.join(args)})"


def translate_texts(
    texts,
    table_name: str,
    *,
    single: bool = False,
    key: str = "reference.r",
    names: Names | None = None,
    ctype: str | None = None,
) -> tuple:
    """``(C expressions, numbers, helpers)``: each text of ``texts`` (checked in ``names``, default ``t``
    alone) as a C expression whose numbers are ``table_name[i]``, the numbers of the table in order, and
    the C text of the static helpers they call (named ``<table_name>_...``, of type ``ctype``, default
    ``double``/``float``).  Raises :class:`ConfigError` naming ``key``."""
    names = time_names() if names is None else names
    out = _ToC(table_name, single, ctype or ("float" if single else "double"))
    exprs = [out.c(parse(key, text, names, fold=False)) for text in texts]
    return exprs, out.numbers, "\n".join(out.helpers.values())


def _literal(v: float, single: bool) -> str:
    text = repr(float(v))
    if "e" not in text and "." not in text:
        text += ".0"
    return text + ("f" if single else "")


def reference_function(texts, cname: str, prefix: str, *, real: str = "double", key: str = "reference.r") -> str:
    """C99 text: the number table ``PREFIX_refc``, the helpers it needs and
    ``static void CNAME(PREFIX_real_t t, PREFIX_real_t *w)`` writing ``texts[k]`` at ``t`` into
    ``w[PREFIX_W_REF + k]`` (``r, r', ..., r^(n)``)."""
    single = real == "float"
    table_name = f"{prefix}_refc"
    exprs, numbers, helpers = translate_texts(texts, table_name, single=single, key=key, ctype=f"{prefix}_real_t")
    values = ", ".join(_literal(v, single) for v in numbers) or _literal(0.0, single)
    lines = [
        "/* the reference's numbers, read at run time (volatile) as the simulator reads its expressions' (dc):",
        " * a compiler may not fold a constant call with its own arithmetic */",
        f"static const volatile {prefix}_real_t {table_name}[{max(len(numbers), 1)}] = {{{values}}};",
        "",
        *([helpers] if helpers else []),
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
