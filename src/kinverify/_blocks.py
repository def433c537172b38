"""Evaluating a pair-to-pair kernel over a large batch in cache-sized blocks.

A kernel maps two equally shaped arrays to two outputs and a validity mask. Evaluated block
by block, every temporary stays in the CPU's cache; the outputs are written straight into one
(..., 2) array, invalid elements set to NaN.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["BLOCK", "evaluate_broadcast", "evaluate_pairs", "fill_pairs"]

#: Blocks of this many points keep a kernel's temporaries in the CPU's cache.
BLOCK = 8192

PairKernel = Callable[[Any, Any], tuple[Any, Any, Any]]
#: ``fill(pairs, out, ok)``: a compiled loop writing its outputs into (n, 2) and (n,) arrays.
PairFill = Callable[[Any, Any, Any], None]


def evaluate_pairs(kernel: PairKernel, pairs: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Apply ``kernel(a, b) -> (u, v, ok)`` to ``pairs`` (..., 2): outputs (..., 2) and
    ``ok`` (...); outputs are NaN where ``ok`` is False."""
    shape = pairs.shape[:-1]
    flat = pairs.reshape(-1, 2)
    n = flat.shape[0]
    out = np.empty((n, 2))
    ok = np.empty(n, dtype=bool)
    with np.errstate(all="ignore"):
        for start in range(0, n, BLOCK):
            sl = slice(start, start + BLOCK)
            u, v, good = kernel(flat[sl, 0], flat[sl, 1])
            out[sl, 0] = u
            out[sl, 1] = v
            ok[sl] = good
    if not ok.all():
        out[~ok] = np.nan
    return out.reshape(*shape, 2), ok.reshape(shape)


def fill_pairs(fill: PairFill, pairs: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """:func:`evaluate_pairs` by a compiled loop: ``fill`` writes the outputs (..., 2) and
    ``ok`` (...) in one pass; outputs are NaN where ``ok`` is False."""
    shape = pairs.shape[:-1]
    flat = np.ascontiguousarray(pairs).reshape(-1, 2)
    out = np.empty(flat.shape)
    ok = np.empty(flat.shape[0], dtype=bool)
    fill(flat, out, ok)
    if not ok.all():
        out[~ok] = np.nan
    return out.reshape(*shape, 2), ok.reshape(shape)


def evaluate_broadcast(kernel: PairKernel, a: NDArray[np.float64], b: NDArray[np.float64]
                       ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Apply ``kernel(a, b) -> (u, v, ok)`` in one step, broadcasting its outputs (for kernels
    whose constants are arrays: a batch of parameter vectors); NaN where ``ok`` is False."""
    with np.errstate(all="ignore"):
        u, v, good = kernel(a, b)
        u, v, good = np.broadcast_arrays(u, v, good)
        out = np.stack([u, v], axis=-1)
    ok = np.array(good, dtype=bool)
    out[~ok] = np.nan
    return out, ok
