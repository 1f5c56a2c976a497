"""The names a physical plant file may not give its states, input, disturbances or parameters.

A physical plant's states are named in the record (``plant_<name>``), in sensor lists and in the
disturbance expressions, which also name ``t``, the chain states ``x1..xn`` and the parameters.
A name that is also a column of the record (:mod:`dobtsmc.controllers.signals`: the loop's own
columns, the estimates, the controller states) or a name of those expressions would be
ambiguous there, so it is refused.  The list is checked against the rows of ``signals.py`` by a
test (every column of every controller's record matches one of these).
"""

from __future__ import annotations

import keyword
import re

from ...expr import CONSTANTS as EXPR_CONSTANTS
from ...expr import FUNCTIONS as EXPR_FUNCTIONS

__all__ = ["RESERVED", "RESERVED_PATTERNS", "FUNCTIONS", "reserved", "reserved_text", "bad_name", "bad_param_name"]

# columns of the record (controllers/signals.py: the loop's own, the controller's memory, the observers)
RESERVED = (
    "t",
    "u",
    "un",
    "v",
    "r",
    "sigma",
    "sgn_used",
    "sigma_est",
    "sgn",
    "sigest",
    "hidx",
    "h_integral",
    "Dhat",
    "Dhat_d1",
    "kf_u",
    "kf_started",
)
# families of columns: x1..xn, d1..dn and their estimates, e1, the observers' and estimators' states
RESERVED_PATTERNS = (
    r"x\d+",
    r"d\d+",
    r"d\d+_hat",
    r"e\d+",
    r"z\d+_ch\d+",
    r"Z\d+_ch\d+",
    r"yhat_d\d+",
    r"kf_x\d+",
    r"kf_d\d+",
    r"kf_d\d+_rate",
    r"h_buffer\d+",
    r"s\d+_unused",
)
_PATTERN = re.compile("|".join(f"(?:{p})" for p in RESERVED_PATTERNS))
# what the expression language (disturbances, references) calls by name, and the generated code's module
FUNCTIONS = (*EXPR_FUNCTIONS, *EXPR_CONSTANTS, "math")


def reserved(name: str) -> bool:
    """Whether ``name`` is a record column (or a family of them) or a name the expressions use."""
    return name in RESERVED or name in FUNCTIONS or _PATTERN.fullmatch(name) is not None


def reserved_text() -> str:
    """The reserved names, for a message."""
    families = ("x1..xn", "d1..dn", "d<i>_hat", "e1", "z<j>_ch<i>", "Z<j>_ch<i>", "yhat_d<j>", "kf_x<i>", "kf_d<i>")
    return ", ".join(RESERVED + families + FUNCTIONS)


def bad_name(name) -> str:
    """Why ``name`` cannot name a state, input, disturbance or parameter ("" when it can)."""
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        return "must be a Python identifier (letters, digits, underscore; not a keyword)"
    if reserved(name):
        return f"collides with a record column or an expression name (reserved: {reserved_text()})"
    return ""


def bad_param_name(name) -> str:
    """Why ``name`` cannot name a parameter ("" when it can): the expressions' names, ``t`` and the chain's ``x1..xn``."""
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        return "must be a Python identifier (letters, digits, underscore; not a keyword)"
    if name == "t" or name in FUNCTIONS or re.fullmatch(r"x\d+", name):
        return f"collides with a name of the expressions or the chain state (t, x1..xn, {', '.join(FUNCTIONS)})"
    return ""
