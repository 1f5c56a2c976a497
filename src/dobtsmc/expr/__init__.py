"""The expression language: one parser, one tree, one function table, every form derived from them.

An expression is arithmetic (``+ - * / ** %``, unary ``+ -``, parentheses) on numbers, the
names of its name space (:mod:`.names`: ``t``, states, the held input ``u``, plant parameters,
as the caller gives them), the constants ``pi`` and ``e`` and the functions of
:data:`~dobtsmc.expr.table.FUNCTIONS`.  Text is parsed by walking Python's :mod:`ast` with a
whitelist (:mod:`.parse`); nothing is ever evaluated as text.  From the checked tree
(:mod:`.tree`) come its Python value (:mod:`.evaluate`), its compiled numba text
(:mod:`.compile`), the loop's interpreter program (:mod:`.vm`), its C text (:mod:`.c`), its
SymPy form (:mod:`.sympy_form`) and its time derivatives (:mod:`.derivative`).  An integer
power is a product in all of them (:mod:`.power`).
"""

from .compile import LoopCode, compile_expression, expression_code, loop_code, numba_source
from .derivative import derivatives
from .evaluate import on_grid, value_at
from .names import Names, Symbol, canonical_names, time_names
from .parse import parse
from .table import CONSTANTS, FUNCTIONS, MAX_DEPTH, MAX_LENGTH, Function
from .tree import text

__all__ = [
    "CONSTANTS",
    "FUNCTIONS",
    "MAX_DEPTH",
    "MAX_LENGTH",
    "Function",
    "LoopCode",
    "Names",
    "Symbol",
    "canonical_names",
    "compile_expression",
    "derivatives",
    "expression_code",
    "loop_code",
    "numba_source",
    "on_grid",
    "parse",
    "text",
    "time_names",
    "value_at",
]
