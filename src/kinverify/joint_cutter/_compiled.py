"""The joint cutter's closed-form kernels compiled by numba: one loop over the points.

Imported by :func:`kinverify.backend.compiled` only when a batch takes the compiled backend
(importing this module imports numba). The loops call the very kernels of
:mod:`~kinverify.joint_cutter._kernels`, made jitable, with a compiled square root; numba
compiles them without fast-math and with numpy's error model (a negative radicand gives NaN,
a division by zero inf), so every point gets the numpy backend's operations in its order and
the same bits. Each loop releases the GIL, so :func:`kinverify.backend.split_over_threads`
runs it on every core.

Machine code is cached under :func:`kinverify.backend.cache_folder`, in a subfolder named for
the hash of this file, ``_kernels.py`` and ``geometry.py`` (numba's own cache checks only the
file of the function it caches, not the kernels that function calls).
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

from .. import backend
from . import _kernels as kernels
from .geometry import _Constants, derive_constants

__all__ = ["evaluate", "evaluate_each", "evaluate_pairs"]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

for _kernel in (kernels.trig_from_lengths, kernels.lengths_from_trig, kernels.elbow_from_point,
                kernels.trig_from_centre, kernels.centre_from_trig, kernels.in_stroke,
                kernels.centre_from_counts, kernels.counts_from_centre, derive_constants):
    register_jitable(_kernel)


def _source_hash() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for name in ("_kernels.py", "_compiled.py", "geometry.py"):
        digest.update((Path(__file__).parent / name).read_bytes())
    return digest.hexdigest()[:16]


_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy",
                            "fastmath": False}
#: Pairs (n, 2) are copied through buffers of this many points, so that the kernel's loop runs
#: on contiguous arrays (which the compiler vectorizes; a stride-2 loop runs at half speed).
_PAIR_BLOCK = 512

_saved_cache_dir = numba.config.CACHE_DIR
numba.config.CACHE_DIR = str(backend.cache_folder() / _source_hash())
try:
    @numba.njit(**_OPTIONS)
    def _sqrt(x: float) -> float:  # pragma: no cover - compiled
        return math.sqrt(x)

    @numba.njit(**_OPTIONS)
    def _centre_from_counts(k: _Constants, e1: Array, e2: Array, x: Array, z: Array,
                            ok: Mask) -> None:  # pragma: no cover - compiled
        for i in range(e1.shape[0]):
            x[i], z[i], ok[i] = kernels.centre_from_counts(k, e1[i], e2[i], _sqrt)

    @numba.njit(**_OPTIONS)
    def _counts_from_centre(k: _Constants, x: Array, z: Array, e1: Array, e2: Array,
                            ok: Mask) -> None:  # pragma: no cover - compiled
        for i in range(x.shape[0]):
            e1[i], e2[i], ok[i] = kernels.counts_from_centre(k, x[i], z[i], _sqrt)

    @numba.njit(**_OPTIONS)
    def _buffers() -> tuple[Array, Array, Array, Array]:  # pragma: no cover - compiled
        return (np.empty(_PAIR_BLOCK), np.empty(_PAIR_BLOCK), np.empty(_PAIR_BLOCK),
                np.empty(_PAIR_BLOCK))

    @numba.njit(**_OPTIONS)
    def _gather(pairs: Array, start: int, stop: int, a: Array,
                b: Array) -> None:  # pragma: no cover - compiled
        for j in range(stop - start):
            a[j] = pairs[start + j, 0]
            b[j] = pairs[start + j, 1]

    @numba.njit(**_OPTIONS)
    def _scatter(u: Array, v: Array, start: int, stop: int,
                 out: Array) -> None:  # pragma: no cover - compiled
        for j in range(stop - start):
            out[start + j, 0] = u[j]
            out[start + j, 1] = v[j]

    @numba.njit(**_OPTIONS)
    def _pairs(forward: bool, k: _Constants, pairs: Array, out: Array,
               ok: Mask) -> None:  # pragma: no cover - compiled
        a, b, u, v = _buffers()
        for start in range(0, pairs.shape[0], _PAIR_BLOCK):
            stop = min(start + _PAIR_BLOCK, pairs.shape[0])
            _gather(pairs, start, stop, a, b)
            m = stop - start
            if forward:
                _centre_from_counts(k, a[:m], b[:m], u[:m], v[:m], ok[start:stop])
            else:
                _counts_from_centre(k, a[:m], b[:m], u[:m], v[:m], ok[start:stop])
            _scatter(u, v, start, stop, out)

    @numba.njit(**_OPTIONS)
    def _each_vector(forward: bool, values: Array, pairs: Array, stroke: Array, out: Array,
                     ok: Mask) -> None:  # pragma: no cover - compiled
        a0, a1, b0, b1 = stroke[0], stroke[1], stroke[2], stroke[3]
        for i in range(pairs.shape[0]):
            v = values[i]
            k = derive_constants(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9],
                                 a0, a1, b0, b1, _sqrt)
            if forward:
                out[i, 0], out[i, 1], ok[i] = kernels.centre_from_counts(k, pairs[i, 0],
                                                                         pairs[i, 1], _sqrt)
            else:
                out[i, 0], out[i, 1], ok[i] = kernels.counts_from_centre(k, pairs[i, 0],
                                                                         pairs[i, 1], _sqrt)
finally:
    numba.config.CACHE_DIR = _saved_cache_dir

_SPLIT = {"centre_from_counts": _centre_from_counts, "counts_from_centre": _counts_from_centre}


def evaluate(name: str, k: _Constants, a: Array, b: Array, u: Array, v: Array,
             ok: Mask) -> None:
    """Kernel ``name`` (``centre_from_counts`` or ``counts_from_centre`` of
    :mod:`._kernels`) on contiguous 1-d ``a, b`` into ``u, v, ok``, on every thread."""
    loop = _SPLIT[name]
    backend.split_over_threads(lambda *chunks: loop(k, *chunks), a.shape[0], a, b, u, v, ok)


def evaluate_pairs(name: str, k: _Constants, pairs: Array, out: Array, ok: Mask) -> None:
    """Kernel ``name`` on C-contiguous ``pairs`` (n, 2) into ``out`` (n, 2) and ``ok`` (n,)."""
    forward = name == "centre_from_counts"
    backend.split_over_threads(lambda *chunks: _pairs(forward, k, *chunks), pairs.shape[0],
                               pairs, out, ok)


def evaluate_each(name: str, values: Array, stroke: tuple[tuple[float, float], ...],
                  pairs: Array, out: Array, ok: Mask) -> None:
    """Kernel ``name`` on ``pairs`` (n, 2), point i with its own parameter vector
    ``values[i]`` (n, 10), into ``out`` (n, 2) and ``ok`` (n,): the Monte Carlo's case, each
    trial's constants derived in the loop by :func:`~.geometry.derive_constants`."""
    forward = name == "centre_from_counts"
    bounds = np.array([stroke[0][0], stroke[0][1], stroke[1][0], stroke[1][1]])
    backend.split_over_threads(lambda v, p, o, g: _each_vector(forward, v, p, bounds, o, g),
                               pairs.shape[0], values, pairs, out, ok)
