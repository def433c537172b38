"""Single-point kinematics at Python-float speed (the ``math`` module, no numpy).

For a controller loop or an interactive tool that asks one point at a time: about 0.5 us a
call. The closed-form kernels of :mod:`kinverify.joint_cutter._kernels` are written out here
inline, on local floats unpacked in one step from the geometry's constants, because a Python
function call and an attribute lookup each cost as much as several of the formula's
operations. The operations and their order are the kernels', so the results are the vectorized
functions' to the last bit (a property test holds them to it). Inputs must be finite real
numbers: Python floats and ints go straight in (a type test or two each); anything else is
checked as the seam's single-point paths check it (:func:`kinverify.mechanism.one_number`: a
bool, a text, a numpy array or a masked one, None refused; a numpy float64 or float32 taken as
the float it is, so that the formulas run on Python floats). A posture out of reach or out of
stroke raises the same errors, with the same messages, as the vectorized functions (by asking
them to explain it), and so does a ``g`` that is not a DeviceGeometry. Points are (x, z) in mm
in the device frame.
"""

from __future__ import annotations

import math

from ..mechanism import one_number
from . import kinematics
from .geometry import DeviceGeometry

__all__ = ["centre_from_counts", "counts_from_centre"]

_sqrt = math.sqrt  # raises ValueError on a negative radicand: the slow path explains


def _floats(function: str, names: tuple[str, str], a: object,
            b: object) -> tuple[float, float]:
    """``a, b`` as floats; InvalidInputError unless each is one real number (not a bool)."""
    where = f"this is the single-point path; kinverify.{function} takes arrays"
    return one_number(names[0], a, where), one_number(names[1], b, where)


def centre_from_counts(g: DeviceGeometry, e1: float, e2: float) -> tuple[float, float]:
    """Blade centre C (x, z), mm in the device frame, from encoder counts E1, E2.

    The kernels ``trig_from_lengths`` and ``centre_from_trig``, inline.

    Raises
    ------
    StrokeLimitError, UnreachableError, InvalidInputError
    """
    if (e1.__class__ is not float and e1.__class__ is not int) or (
            e2.__class__ is not float and e2.__class__ is not int):
        e1, e2 = _floats("centre_from_counts", ("e1", "e2"), e1, e2)
    try:
        (r1_zero, kappa1, r2_zero, kappa2, r1_lo, r1_hi, r2_lo, r2_hi, R, L2, K1, inv_K2, cos0,
         sin0, D0, inv2L2, L) = g.constants.scalar_forward
        r1 = r1_zero + kappa1 * e1
        r2 = r2_zero + kappa2 * e2
        if r1_lo <= r1 <= r1_hi and r2_lo <= r2 <= r2_hi:
            s = (r1 * r1 - K1) * inv_K2
            c = _sqrt(1.0 - s * s)
            Rs1 = R * (s * cos0 + c * sin0)  # R s1, used thrice: one product, the same bits
            b = R * (c * cos0 - s * sin0)    # R c1
            a = L2 - Rs1
            n2 = a * a + b * b
            d = D0 - r2 * r2 * inv2L2 - Rs1
            q = _sqrt(n2 - d * d)
            inv_n2 = 1.0 / n2
            return (Rs1 + L * ((a * d + b * q) * inv_n2),
                    b - L * ((b * d - a * q) * inv_n2))
    except (AttributeError, TypeError, ValueError, OverflowError):  # g; reach; NaN; 10**400
        pass
    kinematics.centre_from_counts(g, e1, e2)  # raises the detailed error
    raise AssertionError("unreachable")  # pragma: no cover


def counts_from_centre(g: DeviceGeometry, x: float, z: float) -> tuple[float, float]:
    """Float encoder counts (E1, E2) that put the blade centre C at (x, z), mm, device frame.

    The kernels ``elbow_from_point``, ``trig_from_centre`` and ``lengths_from_trig``, inline.

    Raises
    ------
    UnreachableError, StrokeLimitError, InvalidInputError
    """
    if (x.__class__ is not float and x.__class__ is not int) or (
            z.__class__ is not float and z.__class__ is not int):
        x, z = _floats("counts_from_centre", ("x", "z"), x, z)
    try:
        (R, R2, inv_r, L, inv_L, K1, K2, cos0, sin0, L2, r1_zero, r2_zero, inv_kappa1,
         inv_kappa2, r1_lo, r1_hi, r2_lo, r2_hi) = g.constants.scalar_inverse
        rho2 = x * x + z * z
        inv_rho2 = 1.0 / rho2
        a = (rho2 + R2 - L * L) * (0.5 * inv_rho2)
        h = _sqrt(R2 * inv_rho2 - a * a)
        px = a * x - h * z
        pz = a * z + h * x
        s1 = px * inv_r
        c1 = pz * inv_r
        r1 = _sqrt(K1 + K2 * (s1 * cos0 - c1 * sin0))
        u = R * s1 + L2 * ((x - px) * inv_L) - L2   # c2 = ux
        w = R * c1 + L2 * ((z - pz) * inv_L)        # - L2 s2 with s2 = -uz: exactly + L2 uz
        r2 = _sqrt(u * u + w * w)
        if r1_lo <= r1 <= r1_hi and r2_lo <= r2 <= r2_hi:
            return (r1 - r1_zero) * inv_kappa1, (r2 - r2_zero) * inv_kappa2
    except (AttributeError, ValueError, ZeroDivisionError, TypeError,
            OverflowError):   # g; unreachable; O; 10**400
        pass
    kinematics.counts_from_centre(g, x, z)  # raises the detailed error
    raise AssertionError("unreachable")  # pragma: no cover
