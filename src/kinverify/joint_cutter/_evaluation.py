"""How the joint cutter's vectorized maps are evaluated: the inputs broadcast to float arrays,
a kernel applied in cache-sized blocks (or by the compiled backend), scalars given back as
scalars, and the invalid elements either explained (the first offending one raises, naming the
point, the limit and the excess) or set to NaN.

The maps themselves live in :mod:`.encoders` (counts <-> lengths), :mod:`.joint_angles`
(lengths <-> angles), :mod:`.blade_points` (angles <-> C, E) and :mod:`.kinematics` (the whole
chain); validity is described in :mod:`kinverify.joint_cutter.kinematics`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import backend
from .._arrays import real_arrays
from ..errors import InvalidInputError
from . import _kernels as kernels
from . import _validity as validity
from .geometry import DeviceGeometry, _Constants, require_geometry

__all__ = ["OnInvalid"]

OnInvalid = Literal["raise", "nan"]
Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

# Blocks of this many points keep a kernel's temporaries in the CPU's cache.
_BLOCK = 8192


# ------------------------------------------------------------------ evaluation machinery
def _constants(g: DeviceGeometry) -> _Constants:
    """The kernels' constants of ``g``, refusing anything but a DeviceGeometry by name."""
    return require_geometry(g).constants


def _as_arrays(**named: ArrayLike) -> list[Array]:
    """Float arrays broadcast to one shape (finiteness is checked later, on the slow path):
    texts, bools, masked arrays, objects and None refused (:func:`kinverify._arrays.real_array`).
    """
    return real_arrays(**named)


def _evaluate(kernel: Callable[..., tuple[Any, ...]], arrays: list[Array]) -> tuple[Any, ...]:
    """Apply a kernel to equally shaped arrays, in cache-sized blocks for large ones."""
    shape, n = arrays[0].shape, arrays[0].size
    with np.errstate(all="ignore"):
        if n <= _BLOCK:
            return tuple(np.asarray(r) for r in kernel(*arrays))
        flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
        first = kernel(*(a[:_BLOCK] for a in flat))
        outs = [np.empty(n, dtype=np.asarray(r).dtype) for r in first]
        for o, r in zip(outs, first, strict=True):
            o[:_BLOCK] = r
        for start in range(_BLOCK, n, _BLOCK):
            sl = slice(start, start + _BLOCK)
            for o, r in zip(outs, kernel(*(a[sl] for a in flat)), strict=True):
                o[sl] = r
    return tuple(o.reshape(shape) for o in outs)


def _scalarize(arrays: tuple[Array, ...]) -> tuple[Any, ...]:
    """0-d arrays to numpy scalars, so scalar inputs give scalars back."""
    return tuple(a[()] if a.ndim == 0 else a for a in arrays)


def _finish(outs: tuple[Array, ...], ok: Mask, on_invalid: OnInvalid,
            explain: Callable[[bool], None], what: str) -> tuple[Array, ...]:
    """Outputs as they are when every element is valid; else explain, or NaN the invalid ones.

    ``explain(raise_all)`` always raises for non-finite input; with ``raise_all`` it raises
    for the first element out of stroke, out of reach or not assemblable.
    """
    if on_invalid not in ("raise", "nan"):
        raise InvalidInputError(f"on_invalid must be 'raise' or 'nan', got {on_invalid!r}",
                                name="on_invalid")
    if ok.all():
        return outs
    explain(on_invalid == "raise")
    if on_invalid == "raise":
        validity.raise_unexplained(what, ok)
    return tuple(np.where(ok, o, np.nan) for o in outs)


def _evaluate_compiled(name: str, k: _Constants, arrays: list[Array]) -> tuple[Any, ...] | None:
    """The compiled backend's (u, v, ok) of kernel ``name`` on two equally shaped arrays, or
    None when the backend's settings choose numpy for a batch of this size."""
    compiled = backend.compiled("kinverify.joint_cutter._compiled", arrays[0].size)
    if compiled is None:
        return None
    shape = arrays[0].shape
    a, b = (np.ascontiguousarray(x).reshape(-1) for x in arrays)
    u, v, ok = np.empty(a.size), np.empty(a.size), np.empty(a.size, dtype=bool)
    compiled.evaluate(name, k, a, b, u, v, ok)
    return u.reshape(shape), v.reshape(shape), ok.reshape(shape)


def _explain_lengths(g: DeviceGeometry, r1: Array, r2: Array, describe: validity.Describe,
                     raise_all: bool, inputs: dict[str, Array]) -> None:
    validity.require_finite(**inputs)
    if raise_all:
        validity.raise_stroke(g, r1, r2, describe)
        with np.errstate(all="ignore"):
            s2 = kernels.trig_from_lengths(g.constants, r1, r2, np.sqrt)[2]
        validity.raise_assembly(g, r1, r2, ~np.isfinite(s2))


def _explain_target(g: DeviceGeometry, x: Array, z: Array, point: str, frame: str,
                    raise_all: bool, stroke: bool) -> None:
    validity.require_finite(x=x, z=z)
    if raise_all:
        k = g.constants
        with np.errstate(all="ignore"):
            trig_from_point = kernels.trig_from_centre if point == "C" else kernels.trig_from_edge
            trig = trig_from_point(k, x, z, np.sqrt)
        describe = validity.describe_target(g, point, x, z, frame)
        validity.raise_reach(g, x, z, point, ~np.isfinite(trig[0]), describe)
        if stroke:
            validity.raise_stroke(g, *kernels.lengths_from_trig(k, *trig, np.sqrt), describe)


def _check_point(point: str) -> None:
    if point not in ("C", "E"):
        raise InvalidInputError(f"point must be 'C' (blade centre) or 'E' (blade edge), "
                                f"got {point!r}", name="point")
