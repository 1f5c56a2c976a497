"""Physical plants: the chain form of eq. (33) derived from a file of physics with SymPy.

Importing this package imports SymPy: it is loaded only for a physical plant (``import dobtsmc``
and ``import dobtsmc.cli`` do not load it).

* :func:`derive` (``derive.py``): file -> :class:`ChainForm` (cached by the file's text);
* :func:`choose_branch` (``inverse.py``): which branch of the map's inverse gives ``x0`` back;
* :func:`zero_dynamics`, :func:`check_singular` (``zero.py``): the internal dynamics' verdict and
  the refusal of a singular ``x0``;
* :func:`emit_module` (``emit.py``): the plant module (numba, and C through ``export/cgen.py``);
* :func:`describe` (``describe.py``): the chain form as formulas.
"""

from .chain import ChainForm, InChain
from .derive import derive
from .describe import describe
from .emit import emit_module
from .inverse import choose_branch
from .zero import ZeroDynamics, check_singular, zero_dynamics

__all__ = [
    "ChainForm",
    "InChain",
    "ZeroDynamics",
    "check_singular",
    "choose_branch",
    "derive",
    "describe",
    "emit_module",
    "zero_dynamics",
]
