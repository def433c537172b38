"""The joint cutter's joint angles from and to its actuator lengths (paper eq. 7, 9, 12, 16).

Lengths in millimetres, angles in radians (yoke angle ZOP, handle angle XPC:
``docs/conventions.md``); scalars or arrays that broadcast, evaluated as :mod:`._evaluation`
says. Both directions check the strokes; lengths to angles also that the device assembles.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels as kernels
from . import _validity as validity
from ._evaluation import (
    Array,
    OnInvalid,
    _as_arrays,
    _constants,
    _evaluate,
    _explain_lengths,
    _finish,
    _scalarize,
)
from .geometry import DeviceGeometry

__all__ = ["angles_from_lengths", "lengths_from_angles"]


# ------------------------------------------------------------------ lengths <-> angles
def angles_from_lengths(g: DeviceGeometry, r1: ArrayLike, r2: ArrayLike, *,
                        on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Joint angles from actuator lengths: paper eq. 12 and eq. 16.

    Parameters
    ----------
    g : DeviceGeometry
    r1, r2 : array_like
        Actuator lengths, mm.
    on_invalid : {"raise", "nan"}

    Returns
    -------
    theta1, theta2 : ndarray
        Yoke angle ZOP and handle angle XPC, rad (conventions: ``docs/conventions.md``).

    Raises
    ------
    StrokeLimitError, UnreachableError, InvalidInputError
    """
    k = _constants(g)
    a1, a2 = _as_arrays(r1=r1, r2=r2)

    def kernel(r1: Array, r2: Array) -> tuple[Any, ...]:
        s1, c1, s2, c2 = kernels.trig_from_lengths(k, r1, r2, np.sqrt)
        return np.arctan2(s1, c1), np.arctan2(s2, c2), kernels.in_stroke(k, r1, r2) & (s2 == s2)

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, a1, a2, validity.describe_lengths(a1, a2), raise_all,
                         {"r1": a1, "r2": a2})

    *outs, ok = _evaluate(kernel, [a1, a2])
    return _scalarize(
        _finish(tuple(outs), ok, on_invalid, explain, "angles_from_lengths"))


def lengths_from_angles(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike, *,
                        on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Actuator lengths (mm) from joint angles (rad): paper eq. 7 and eq. 9.

    Raises
    ------
    StrokeLimitError
        A length outside its stroke (with ``on_invalid="raise"``).
    InvalidInputError
        NaN or infinite angles.
    """
    k = _constants(g)
    t1, t2 = _as_arrays(theta1=theta1, theta2=theta2)

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        r1, r2 = kernels.lengths_from_trig(k, np.sin(a), np.cos(a), np.sin(b), np.cos(b), np.sqrt)
        return r1, r2, kernels.in_stroke(k, r1, r2)

    r1, r2, ok = _evaluate(kernel, [t1, t2])

    def explain(raise_all: bool) -> None:
        _explain_lengths(g, r1, r2, validity.describe_angles(t1, t2), raise_all,
                         {"theta1": t1, "theta2": t2})

    return _scalarize(
        _finish((r1, r2), ok, on_invalid, explain, "lengths_from_angles"))
