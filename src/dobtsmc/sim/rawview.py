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
from numba.np.arrayobj import populate_array
import numpy as np

__all__ = ["rawf", "rawi", "block", "local", "copy"]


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
def local(typingctx, n) -> "tuple | None":
    """A float64 array of ``n`` zeros (``n`` a compile-time constant) on the stack of the function it is lowered in.

    It lives as long as that function runs and no other code sees it, so the optimiser
    keeps its elements in registers where every access has a constant index (after
    inlining): scratch that costs no memory traffic.
    """
    if not isinstance(n, types.IntegerLiteral):
        return None
    size = n.literal_value
    aryty = types.Array(types.float64, 1, "C")

    def codegen(context, builder, signature, args):
        double = context.get_data_type(types.float64)
        ptr = cgutils.alloca_once(builder, ir.ArrayType(double, size))  # zero-filled at the function's entry
        ary = context.make_array(aryty)(context, builder)
        item = cgutils.intp_t(context.get_abi_sizeof(double))
        data = builder.bitcast(ptr, double.as_pointer())
        populate_array(ary, data=data, shape=[cgutils.intp_t(size)], strides=[item], itemsize=item, meminfo=None)
        return ary._getvalue()

    return aryty(n), codegen


@intrinsic
def copy(typingctx, dst, src, n) -> "tuple | None":
    """``dst[:n] = src[:n]`` for float64 arrays (``n`` a compile-time constant, both at least ``n`` long): one
    block copy, which the optimiser splits into the elements of a :func:`local` array."""
    if not isinstance(n, types.IntegerLiteral):
        return None
    count = n.literal_value

    def codegen(context, builder, signature, args):
        a = context.make_array(signature.args[0])(context, builder, args[0])
        b = context.make_array(signature.args[1])(context, builder, args[1])
        cgutils.raw_memcpy(builder, a.data, b.data, ir.Constant(cgutils.intp_t, count), 8)
        return context.get_dummy_value()

    return types.none(dst, src, n), codegen
