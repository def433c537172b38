"""The joint cutter's blade points from and to its joint angles: the blade centre C and the
blade edge E (paper eq. 1-4, corrected), pure two-link geometry.

Points ``(x, z)`` in millimetres in the device frame O-XZ, angles in radians; scalars or arrays
that broadcast, evaluated as :mod:`._evaluation` says. Points to angles check reach only, not
the strokes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels as kernels
from . import _validity as validity
from ._evaluation import (
    Array,
    OnInvalid,
    _as_arrays,
    _check_point,
    _constants,
    _evaluate,
    _explain_target,
    _finish,
    _scalarize,
)
from .geometry import DeviceGeometry

__all__ = ["angles_from_centre", "angles_from_edge", "centre_from_angles", "edge_from_angles"]


# ------------------------------------------------------------------ angles <-> points
def _point_from_angles(g: DeviceGeometry, theta1: ArrayLike, theta2: ArrayLike,
                       point_from_trig: Callable[..., tuple[Array, Array]]) -> tuple[Array, Array]:
    k = _constants(g)
    t1, t2 = _as_arrays(theta1=theta1, theta2=theta2)

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        x, z = point_from_trig(k, np.sin(a), np.cos(a), np.sin(b), np.cos(b))
        return x, z, np.isfinite(x)

    def explain(raise_all: bool) -> None:
        validity.require_finite(theta1=t1, theta2=t2)

    x, z, ok = _evaluate(kernel, [t1, t2])
    return _scalarize(_finish((x, z), ok, "raise", explain, "point_from_angles"))


def centre_from_angles(g: DeviceGeometry, theta1: ArrayLike,
                       theta2: ArrayLike) -> tuple[Array, Array]:
    """Blade centre C (x, z), mm in the device frame, from joint angles (rad): paper eq. 1.

    Raises
    ------
    InvalidInputError
        NaN or infinite angles.
    """
    return _point_from_angles(g, theta1, theta2, kernels.centre_from_trig)


def edge_from_angles(g: DeviceGeometry, theta1: ArrayLike,
                     theta2: ArrayLike) -> tuple[Array, Array]:
    """Blade edge E (x, z), mm in the device frame, from joint angles (rad): paper eq. 2.

    Raises
    ------
    InvalidInputError
        NaN or infinite angles.
    """
    return _point_from_angles(g, theta1, theta2, kernels.edge_from_trig)


def _angles_from_point(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, point: str,
                       on_invalid: OnInvalid) -> tuple[Array, Array]:
    _check_point(point)
    k = _constants(g)
    ax, az = _as_arrays(x=x, z=z)
    trig_from_point = kernels.trig_from_centre if point == "C" else kernels.trig_from_edge

    def kernel(a: Array, b: Array) -> tuple[Any, ...]:
        s1, c1, s2, c2 = trig_from_point(k, a, b, np.sqrt)
        return np.arctan2(s1, c1), np.arctan2(s2, c2), s1 == s1

    def explain(raise_all: bool) -> None:
        _explain_target(g, ax, az, point, "device", raise_all, stroke=False)

    *outs, ok = _evaluate(kernel, [ax, az])
    return _scalarize(
        _finish(tuple(outs), ok, on_invalid, explain, f"angles_from_{point}"))


def angles_from_centre(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, *,
                       on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Joint angles (rad) that put the blade centre C at (x, z), mm in the device frame.

    Solves |OP| = R, |PC| = L on the elbow branch of the home posture (the corrected
    paper eq. 3-4 with Lc -> L, theta3 -> 0). Checks reach only, not the strokes.

    Raises
    ------
    UnreachableError
        A target outside the annulus |R - L| <= |OC| <= R + L.
    InvalidInputError
        NaN or infinite coordinates.
    """
    return _angles_from_point(g, x, z, "C", on_invalid)


def angles_from_edge(g: DeviceGeometry, x: ArrayLike, z: ArrayLike, *,
                     on_invalid: OnInvalid = "raise") -> tuple[Array, Array]:
    """Joint angles (rad) that put the blade edge E at (x, z), mm in the device frame.

    The corrected paper eq. 3-4: |OP| = R, |PE| = Lc, then theta2 = angle(E - P) + theta3.
    Checks reach only, not the strokes.

    Raises
    ------
    UnreachableError
        A target outside the annulus |R - Lc| <= |OE| <= R + Lc.
    InvalidInputError
        NaN or infinite coordinates.
    """
    return _angles_from_point(g, x, z, "E", on_invalid)
