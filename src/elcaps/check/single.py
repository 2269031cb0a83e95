"""How a checker answers one configuration per call: which compiled kernel, bound on first use.

- :func:`single_kernel`: the packed single-call kernels (:mod:`elcaps.check.packed`), each compiled
  for its one signature on its first request and closed to other types; on models of at least
  :data:`LARGE_PAIRS` shape pairs, distances (and the paper's ``in_collision``) run the batch kernel on
  the one configuration instead (its scratch is an allocation of its own, which halves a full scan
  there; the packed ``in_collision`` does the same after its lead pair).
- :func:`hulls_collide`: ``in_collision(q)`` with ``exact="hulls"``, the fused pass on the calling
  thread (:func:`elcaps.check.overlap.hulls_single`).
- :func:`general_path`: the slot of a checker whose single calls take the general path (the
  ``"meshes"`` tier, and distances with an exact tier).

Every function here has the single-call contract: a float64 C-contiguous ``(nq,)`` ``q``, else
``TypeError`` (the caller then takes the full validation); a return code of
:mod:`~elcaps.check.packed` (0 free, 1 hit, ≥ 2 ``q`` needs the full validation).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numba as nb
import numpy as np

from . import overlap
from . import packed as P

if TYPE_CHECKING:
    from .checker import Checker


_SIG_COLLIDE = nb.int64(nb.float64[::1], nb.float64[::1])
_SIG_DISTANCES = nb.int64(nb.float64[::1], nb.float64[::1], nb.float64[::1])


LARGE_PAIRS = P.LARGE_PAIRS  # shape pairs from which a single call scans on a fresh scratch


def is_large(blob: np.ndarray) -> bool:
    """Whether the packed plan has at least :data:`LARGE_PAIRS` shape pairs."""
    ints = blob.view(np.int64)
    meta = int(ints[2 * P.I_META]) // 8
    return int(ints[meta + P.META_N_SHAPE_PAIRS]) >= LARGE_PAIRS


def single_kernel(paper: bool, which: str, large: bool = False) -> Any:
    """The single-call kernel ``which`` (``"in_collision"`` or ``"distances"``), compiled (or loaded from
    the cache) for its one signature, float64 C-contiguous arrays, and then closed to other types: a
    call with anything else (a list, another dtype or layout, a 2-D array) raises ``TypeError`` at
    dispatch, before any work, which the callers turn into the full validation. That keeps every type
    check out of the Python side of the hot path. Each kernel is compiled on its first request only,
    so a process that only asks for distances never compiles the overlap tree, and the reverse.

    ``large`` (:func:`is_large`): a function of the same contract that runs the batch kernel on the one
    configuration, with its fresh scratch (:func:`elcaps.check.packed._fresh_scratch`): about 1 µs
    more per call, and on a model of thousands of shape pairs a configuration free on the shapes costs
    half (Talos's shipped model, 6,702 pairs)."""
    if large and (paper or which == "distances"):  # (the packed in_collision handles large models itself)
        return _large_collide(paper) if which == "in_collision" else _large_distances()
    kernel: Any
    if which == "in_collision":
        kernel, sig = (P.single_in_collision_paper if paper else P.single_in_collision), _SIG_COLLIDE
    else:
        kernel, sig = P.single_distances, _SIG_DISTANCES
    if kernel not in _CLOSED:
        kernel.compile(sig)
        kernel.disable_compile()
        _CLOSED.add(kernel)
    return kernel


def _one_configuration(q: Any) -> np.ndarray:
    """``q`` as a (1, nq) view if it is a float64 1-D ``carray`` (C-contiguous, aligned, writable: numba types
    the others apart and would compile the kernel again), else ``TypeError``."""
    if type(q) is not np.ndarray or q.ndim != 1 or q.dtype != np.float64 or not q.flags.carray:
        raise TypeError("one configuration: a writable float64 C-contiguous (nq,) array")
    return q.reshape(1, -1)


def _large_collide(paper: bool) -> Any:
    many = P.packed_in_collision_paper if paper else P.packed_in_collision
    hit = np.empty(1, dtype=np.bool_)

    def collide(q: np.ndarray, blob: np.ndarray) -> int:
        code = many(_one_configuration(q), blob, True, hit)
        return int(code) if code else (P.HIT if hit[0] else P.FREE)

    return collide


def _large_distances() -> Any:
    def distances_into(q: np.ndarray, blob: np.ndarray, out: np.ndarray) -> int:
        return int(P.packed_distances(_one_configuration(q), blob, 0.0, False, True, out.reshape(1, -1)))

    return distances_into


def single_kernels(paper: bool) -> tuple[Any, Any]:
    """``(in_collision, distances)``: both :func:`single_kernel` s."""
    return single_kernel(paper, "in_collision"), single_kernel(paper, "distances")


_CLOSED: set = set()  # the single-call kernels compiled for their one signature and closed


def general_path(*_args: object) -> int:
    """The single-call slot of a checker with an exact tier: "take the general path"."""
    return P.BAD_SHAPE

def hulls_collide(checker: Checker, q: np.ndarray, _blob: np.ndarray) -> int:
    """``in_collision(q)`` of one configuration with ``exact="hulls"``: :func:`overlap.hulls_single` on the
    checker's blobs (:func:`overlap.single_args`), ``q`` validated inside."""
    found = checker.__dict__.get("_hulls_call")
    if found is None:  # the arguments, and the verdict's buffer, of this checker's calls
        found = checker.__dict__["_hulls_call"] = (*overlap.single_args(checker), 0.0, np.empty(1, dtype=np.bool_),
                                                   overlap._NO_NEAR[:1])
    kernel: Any = overlap.hulls_single
    code = kernel(_one_configuration(q), *found)
    return int(code) if code else (P.HIT if found[-2][0] else P.FREE)


__all__ = ["LARGE_PAIRS", "general_path", "hulls_collide", "is_large", "single_kernel", "single_kernels"]
