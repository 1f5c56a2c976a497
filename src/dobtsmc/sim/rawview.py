"""Array views without a reference-counted owner, for the engine's hot loop.

Numba reference-counts every array it passes around; in a loop of tiny calls the
atomic increments dominated the run time (measured: about 45 % of a run went to
``lock incq``/``lock decq``).  A view made with :func:`numba.carray` from the raw data
pointer has no owner, so those operations become a null test.  The views are used
only inside :func:`run` while the owning arrays (its arguments and locals) are alive.
"""

from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic
import numpy as np


@intrinsic
def _voidptr(typingctx, addr):
    sig = types.voidptr(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@njit(cache=True, inline="always")
def rawf(a) -> np.ndarray:
    """Unowned view of a C-contiguous float64 array (1-D or 2-D)."""
    return carray(_voidptr(a.ctypes.data), a.shape, np.float64)


@njit(cache=True, inline="always")
def rawi(a) -> np.ndarray:
    """Unowned view of a C-contiguous int64 1-D array."""
    return carray(_voidptr(a.ctypes.data), a.shape, np.int64)
