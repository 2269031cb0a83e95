"""Stack work arrays and kernels without reference counting (elcaps.kernel_memory)."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from elcaps.kernel_memory import NO_REFCOUNT, stack_empty_1d, stack_empty_2d, stack_zeros_1d


@nb.njit(**NO_REFCOUNT)
def _fill_and_sum(x):
    """Two stack arrays per call, written from ``x`` (4,) and read back; one zeroed array per loop turn."""
    W = stack_empty_2d(4, 3)
    v = stack_empty_1d(4)
    for i in range(4):
        v[i] = x[i]
        for j in range(3):
            W[i, j] = x[i] * (j + 1)
    total = 0.0
    for turn in range(3):
        z = stack_zeros_1d(4)  # zeroed on every turn, whatever the last turn left
        for i in range(4):
            total += z[i]
            z[i] = turn + 1.0
    return W.sum() + v.sum() + total, W.shape[0], W.shape[1], W.strides[0], W.strides[1]


def test_stack_arrays_hold_what_is_written_and_zeroes_start_zero() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = rng.normal(size=4)
        value, n0, n1, s0, s1 = _fill_and_sum(x)
        assert value == pytest.approx(7.0 * x.sum(), rel=1e-14, abs=1e-14)  # 6 sum(x) from W, sum(x) from v, zeros
        assert (n0, n1, s0, s1) == (4, 3, 24, 8)


def test_stack_array_size_must_be_a_constant() -> None:
    @nb.njit
    def sized(n):
        return stack_empty_1d(n).shape[0]

    with pytest.raises(nb.core.errors.TypingError, match="positive constant int"):
        sized(3)


def test_a_kernel_without_reference_counting_cannot_allocate() -> None:
    """The safety of ``NO_REFCOUNT``: an allocation there is a compile error, never a leak."""

    @nb.njit(**NO_REFCOUNT)
    def allocates(n):
        return np.zeros(n).sum()

    with pytest.raises(nb.core.errors.TypingError):
        allocates(3)
