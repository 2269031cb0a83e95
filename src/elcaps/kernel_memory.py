"""How compiled kernels get their memory: work arrays on the stack, and no reference counting.

Stack arrays. ``np.empty((4, 3))`` in a numba kernel is a heap allocation with a reference-counted
owner: about 26 ns each (measured in a loop, 2-core sandbox), and GJK needs four per call. A stack
array (:func:`stack_empty_2d`, :func:`stack_empty_1d`, :func:`stack_zeros_1d`) is an ``alloca`` in
the calling function's frame: no allocation and no owner (its ``meminfo`` is null, which numba's
reference counting skips). The sizes are compile-time constants (literal ints). The array lives as
long as the frame of the compiled function that calls these, *after inlining*: it must never be
returned, stored, or outlive that call. Its contents start undefined (:func:`stack_zeros_1d` zeroes
them).

No reference counting. ``@nb.njit(**NO_REFCOUNT)`` compiles a kernel with numba's reference counting
off (numba's ``_nrt=False``), for kernels that allocate nothing and keep no array; callees inherit it
unless they say ``**REFCOUNT`` (why and where: :mod:`elcaps.check.kernels`). A kernel without it that
allocated would not compile, so the option cannot hide a leak.
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.core.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

NO_REFCOUNT: dict[str, Any] = {"_nrt": False}  # @nb.njit(**NO_REFCOUNT): see the module notes
REFCOUNT: dict[str, Any] = {"_nrt": True}  # on again, for a kernel that allocates, called from one of those


def _size(t: types.Type) -> int:
    if not isinstance(t, types.IntegerLiteral) or t.literal_value < 1:
        raise TypingError(f"a stack array's size must be a positive constant int, got {t}")
    return int(t.literal_value)


def _stack_array(context, builder, rtype, shape: tuple[int, ...], zero: bool):
    """Codegen: an ``alloca`` of ``prod(shape)`` float64 in the function's entry block, as a C array."""
    dtype = context.get_data_type(types.float64)
    n = 1
    for s in shape:
        n *= s
    ptr = cgutils.alloca_once(builder, dtype, size=n)
    if zero:
        cgutils.memset(builder, ptr, context.get_constant(types.intp, 8 * n), 0)
    intp = context.get_value_type(types.intp)
    strides = [8 * shape[1], 8] if len(shape) == 2 else [8]
    ary = make_array(rtype)(context, builder)
    populate_array(ary, data=ptr, shape=cgutils.pack_array(builder, [intp(s) for s in shape]),
                   strides=cgutils.pack_array(builder, [intp(s) for s in strides]), itemsize=intp(8), meminfo=None)
    return ary._getvalue()


@intrinsic(prefer_literal=True)
def _stack_empty_2d(typingctx, n0, n1):
    """``(n0, n1)`` float64 C array on the stack, contents undefined (``n0``, ``n1``: constant ints)."""
    shape = (_size(n0), _size(n1))
    rtype = types.Array(types.float64, 2, "C")

    def codegen(context, builder, sig, args):
        return _stack_array(context, builder, rtype, shape, False)

    return rtype(n0, n1), codegen


def _vector(zero: bool) -> Any:
    """An intrinsic ``(n,)`` float64 array on the stack (``n``: a constant int), zeroed if ``zero``."""

    @intrinsic(prefer_literal=True)
    def vector(typingctx, n):
        shape = (_size(n),)
        rtype = types.Array(types.float64, 1, "C")

        def codegen(context, builder, sig, args):
            return _stack_array(context, builder, rtype, shape, zero)

        return rtype(n), codegen

    return vector


# (typed Any: the intrinsics' Python signatures include numba's typing context)
stack_empty_2d: Any = _stack_empty_2d
stack_empty_1d: Any = _vector(False)  # (n,) float64, contents undefined
stack_zeros_1d: Any = _vector(True)  # (n,) float64, zeroed

__all__ = ["NO_REFCOUNT", "REFCOUNT", "stack_empty_1d", "stack_empty_2d", "stack_zeros_1d"]
