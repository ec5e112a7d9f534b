"""Work arrays a kernel compiled without reference counting can make: on its own stack.

Numba makes an array (``np.empty``) through its runtime's reference
counting, which the hot kernels are compiled without (``_nrt=False``, see
:mod:`rockslide._jit`).  :func:`empty` is ``np.empty`` in a kernel with
reference counting, and in a kernel without it an array on that kernel's
stack, which lives until the kernel returns: what the work arrays of one
call of the hybrid loop need.  So the compiled loop makes its own work
arrays and is one kernel.  An allocating wrapper around it would be a
second kernel that Numba optimises and emits again with all the loop's
code, some 2-3 s of a first compilation, after everything else.

The rules that keep a stack array valid (``tests/test_alloc.py`` checks the
package's sources for them): the constructors that call :func:`empty` are
inlined where they are called (``inline="always"``, never ``_nrt=False`` of
their own), so that the stack is the caller's, and a kernel without
reference counting calls them once at its start, not in a loop (each call
takes more of the stack until the kernel returns).  Called from Python a
constructor is compiled as a kernel with reference counting, and inlined
into one it takes that kernel's: its arrays are then on the heap.  Nothing
keeps or returns a stack array beyond the call that made it.
"""

from typing import Any

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import _empty_nd_impl, make_array, populate_array

from ._jit import njit

#: the element types of the work arrays
F8 = np.float64
I8 = np.int64
B1 = np.bool_


def _ndim(shape: Any) -> int | None:
    """The number of dimensions of a shape argument (an integer or a tuple of integers), None if it is neither."""
    if isinstance(shape, types.Integer):
        return 1
    dims: list[Any] = list(getattr(shape, "types", ())) if isinstance(shape, types.BaseTuple) else []
    if dims and all(isinstance(d, types.Integer) for d in dims):
        return len(dims)
    return None


@intrinsic
def empty(typingctx: Any, shape: Any, dtype: Any) -> Any:
    """``np.empty(shape, dtype)``, C-contiguous; on the calling kernel's stack if it has no reference counting."""
    nd = _ndim(shape)
    if nd is None or not isinstance(dtype, (types.DType, types.NumberClass)):
        return None
    arrty = types.Array(dtype.dtype, nd, "C")

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        kinds = [sig.args[0]] if nd == 1 else list(sig.args[0])
        parts = [args[0]] if nd == 1 else cgutils.unpack_tuple(builder, args[0], nd)
        dims = [context.cast(builder, v, k, types.intp) for v, k in zip(parts, kinds, strict=True)]
        if context.enable_nrt:
            return _empty_nd_impl(context, builder, arrty, dims)._getvalue()
        intp = context.get_value_type(types.intp)
        elt = context.get_data_type(arrty.dtype)
        itemsize = context.get_abi_sizeof(elt)
        n = intp(1)
        for d in dims:
            n = builder.mul(n, d)
        data = builder.alloca(elt, size=n)
        strides: list[Any] = []
        step = intp(itemsize)
        for d in reversed(dims):
            strides.insert(0, step)
            step = builder.mul(step, d)
        ary = make_array(arrty)(context, builder)
        populate_array(
            ary,
            data=data,
            shape=cgutils.pack_array(builder, dims),
            strides=cgutils.pack_array(builder, strides),
            itemsize=intp(itemsize),
            meminfo=None,
        )
        return ary._getvalue()

    return arrty(shape, dtype), codegen


@njit(inline="always")
def full(shape, value, dtype):
    """``np.full(shape, value, dtype)`` made by :func:`empty`."""
    a = empty(shape, dtype)
    a[:] = value
    return a


@njit(inline="always")
def zeros(shape, dtype):
    """``np.zeros(shape, dtype)`` made by :func:`empty`."""
    return full(shape, 0, dtype)


@njit(inline="always")
def ones(shape, dtype):
    """``np.ones(shape, dtype)`` made by :func:`empty`."""
    return full(shape, 1, dtype)
