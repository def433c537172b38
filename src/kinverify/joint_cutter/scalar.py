"""Single-point kinematics at Python-float speed (the ``math`` module, no numpy).

For a controller loop or an interactive tool that asks one point at a time: the
same closed-form kernels as :mod:`kinverify.joint_cutter.kinematics` (one source of truth),
evaluated on floats, a few hundred nanoseconds a call. Inputs must be finite
floats; a posture out of reach or out of stroke raises the same errors, with the
same messages, as the vectorized functions (by asking them to explain it).
Points are (x, z) in mm in the device frame.
"""

from __future__ import annotations

import math
import numbers

from ..errors import InvalidInputError
from . import _kernels as kernels
from . import kinematics
from .geometry import DeviceGeometry

__all__ = ["centre_from_counts", "counts_from_centre"]

_sqrt = math.sqrt  # raises ValueError on a negative radicand: the slow path explains
_trig_from_lengths = kernels.trig_from_lengths
_trig_from_centre = kernels.trig_from_centre
_lengths_from_trig = kernels.lengths_from_trig


def _refuse_non_scalar(function: str, **values: object) -> None:
    """InvalidInputError unless every value is one real number (the slow path then explains
    a point out of stroke or reach)."""
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise InvalidInputError(f"{name} must be one number (this is the single-point "
                                    f"path; kinverify.{function} takes arrays), got {v!r}",
                                    name=name)


def centre_from_counts(g: DeviceGeometry, e1: float, e2: float) -> tuple[float, float]:
    """Blade centre C (x, z), mm in the device frame, from encoder counts E1, E2.

    Raises
    ------
    StrokeLimitError, UnreachableError, InvalidInputError
    """
    k = g.constants
    try:
        r1 = k.r1_zero + k.kappa1 * e1
        r2 = k.r2_zero + k.kappa2 * e2
        if k.r1_lo <= r1 <= k.r1_hi and k.r2_lo <= r2 <= k.r2_hi:
            try:
                s1, c1, s2, c2 = _trig_from_lengths(k, r1, r2, _sqrt)
            except ValueError:  # negative radicand (cannot be assembled) or NaN input
                pass
            else:
                return k.R * s1 + k.L * c2, k.R * c1 - k.L * s2
    except (TypeError, ValueError):   # not one number each (a list, an array, a text)
        _refuse_non_scalar("centre_from_counts", e1=e1, e2=e2)
    _refuse_non_scalar("centre_from_counts", e1=e1, e2=e2)
    kinematics.centre_from_counts(g, e1, e2)  # raises the detailed error
    raise AssertionError("unreachable")  # pragma: no cover


def counts_from_centre(g: DeviceGeometry, x: float, z: float) -> tuple[float, float]:
    """Float encoder counts (E1, E2) that put the blade centre C at (x, z), mm, device frame.

    Raises
    ------
    UnreachableError, StrokeLimitError, InvalidInputError
    """
    k = g.constants
    try:
        s1, c1, s2, c2 = _trig_from_centre(k, x, z, _sqrt)
        r1, r2 = _lengths_from_trig(k, s1, c1, s2, c2, _sqrt)
        if k.r1_lo <= r1 <= k.r1_hi and k.r2_lo <= r2 <= k.r2_hi:
            return (r1 - k.r1_zero) / k.kappa1, (r2 - k.r2_zero) / k.kappa2
    except (ValueError, ZeroDivisionError, TypeError):  # out of reach, O itself, not numbers
        pass
    _refuse_non_scalar("counts_from_centre", x=x, z=z)
    kinematics.counts_from_centre(g, x, z)  # raises the detailed error
    raise AssertionError("unreachable")  # pragma: no cover
