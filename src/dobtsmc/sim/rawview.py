"""Array views without a reference-counted owner, for the engine's hot loop.

Numba reference-counts every array it passes around; in a loop of tiny calls the
atomic increments dominated the run time (measured: about 45 % of a run went to
``lock incq``/``lock decq``).  A view made with :func:`numba.carray` from the raw data
pointer has no owner, so those operations become a null test.  The views are used
only inside :func:`run` while the owning arrays (its arguments and locals) are alive.
"""

from llvmlite import ir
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


@intrinsic
def _element(typingctx, a, off):
    sig = types.voidptr(a, off)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.bitcast(cgutils.gep_inbounds(builder, ary.data, args[1]), cgutils.voidptr_t)

    return sig, codegen


@njit(cache=True, inline="always")
def block(a, off, size) -> np.ndarray:
    """Unowned view of ``a[off:off + size]`` of a C-contiguous float64 array ``a``.

    The view's data is ``a``'s pointer plus ``off`` (an address computation the optimiser
    sees), so with constant offsets it knows which element two accesses touch: views of
    one array at constant offsets are known not to overlap, and values stored through
    one stay in registers across stores through the others.
    """
    return carray(_element(a, off), (size,), np.float64)


@intrinsic
def _stack(typingctx, n):
    if not isinstance(n, types.IntegerLiteral):
        return None
    size = n.literal_value

    def codegen(context, builder, signature, args):
        ptr = cgutils.alloca_once(builder, ir.ArrayType(ir.DoubleType(), size))  # zero-filled at the entry
        return builder.bitcast(ptr, cgutils.voidptr_t)

    return types.voidptr(n), codegen


@intrinsic
def _memcpy(typingctx, dst, src, n):
    if not isinstance(n, types.IntegerLiteral):
        return None
    count = n.literal_value

    def codegen(context, builder, signature, args):
        a = context.make_array(signature.args[0])(context, builder, args[0])
        b = context.make_array(signature.args[1])(context, builder, args[1])
        cgutils.raw_memcpy(builder, a.data, b.data, ir.Constant(cgutils.intp_t, count), 8)
        return context.get_dummy_value()

    return types.none(dst, src, n), codegen


@njit(cache=True, inline="always")
def copy(dst, src, n) -> None:
    """``dst[:n] = src[:n]`` (float64, ``n`` a compile-time constant): one block copy, which the optimiser
    splits into the elements of a :func:`local` array."""
    if dst.size < n or src.size < n:
        raise ValueError("copy: an array is shorter than the block")
    _memcpy(dst, src, n)


@njit(cache=True, inline="always")
def local_row(n) -> np.ndarray:
    """:func:`local`, as a ``(1, n)`` array."""
    return carray(_stack(n), (1, n), np.float64)


@njit(cache=True, inline="always")
def local(n) -> np.ndarray:
    """A float64 array of ``n`` zeros (``n`` a compile-time constant) on the stack of the function that calls this.

    It lives as long as that function runs and no other code sees it, so the optimiser
    keeps its elements in registers where every access has a constant index (after
    inlining and unrolling): scratch that costs no memory traffic at all.
    """
    return carray(_stack(n), (n,), np.float64)
